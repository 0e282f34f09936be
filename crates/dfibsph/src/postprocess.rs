//! Post-processing of a finished run: read its force series back, phase-average it over
//! limit cycles, and draw C_d over one cycle against a reference curve.

use crate::plot::{write_png, Figure, LineSeries, PlotError, SeriesStyle};
use std::path::Path;

/// A force series of one body read from `forces.csv`.
#[derive(Debug, Clone, Default)]
pub struct ForceSeries {
    pub t: Vec<f64>,
    pub cd: Vec<f64>,
    pub cl: Vec<f64>,
    pub cd_ib: Vec<f64>,
}

/// Why post-processing failed.
#[derive(Debug, thiserror::Error)]
pub enum PostError {
    /// The file could not be read at all (missing, no permission).
    #[error("{path}: cannot read: {reason}")]
    Io { path: String, reason: String },
    /// The file was read but its contents are not what a run writes.
    #[error("{path}: {reason}")]
    Read { path: String, reason: String },
    #[error("{0}")]
    Plot(#[from] PlotError),
    /// A run has no snapshots to draw.
    #[error("no snapshots to draw")]
    NoSnapshots,
    /// A requested phase has no snapshot of its own in the last cycle.
    #[error(
        "phase {want}°: the nearest snapshot of the last cycle is at {nearest:.1}°, more \
         than half the snapshot spacing ({half_spacing:.1}°) away"
    )]
    PhaseNotInLastCycle {
        want: f64,
        nearest: f64,
        half_spacing: f64,
    },
}

impl PostError {
    /// Whether a file could not be read or written (an I/O error, where every other
    /// failure is bad input).
    pub fn is_io(&self) -> bool {
        matches!(
            self,
            PostError::Io { .. } | PostError::Plot(PlotError::Io { .. })
        )
    }
}

/// An I/O error reading `path`: [`PostError::Io`], except for the kinds that report
/// malformed contents (invalid data, unexpected end of file), which are [`PostError::Read`].
pub(crate) fn io_err(path: &Path, e: std::io::Error) -> PostError {
    use std::io::ErrorKind::{InvalidData, InvalidInput, UnexpectedEof};
    match e.kind() {
        InvalidData | InvalidInput | UnexpectedEof => read_err(path, e),
        _ => PostError::Io {
            path: path.display().to_string(),
            reason: e.to_string(),
        },
    }
}

/// An error of the series readers (`records`): [`PostError::Io`] for a file that could
/// not be read, [`PostError::Read`] for one read and found malformed.
pub(crate) fn series_err(e: crate::records::SeriesError) -> PostError {
    match e.unreadable {
        true => PostError::Io {
            path: e.path,
            reason: e.reason,
        },
        false => PostError::Read {
            path: e.path,
            reason: e.reason,
        },
    }
}

/// A read error naming the file.
pub(crate) fn read_err(path: &Path, reason: impl std::fmt::Display) -> PostError {
    PostError::Read {
        path: path.display().to_string(),
        reason: reason.to_string(),
    }
}

/// Read the rows of one body (by name, or the first body when `body` is None), as the
/// typed rows that wrote them (`records::ForceRow`).
pub fn read_forces(path: &Path, body: Option<&str>) -> Result<ForceSeries, PostError> {
    use crate::records::{read_rows, ForceRow, FORCE_HEADER};
    let rows: Vec<ForceRow> = read_rows(path, FORCE_HEADER).map_err(series_err)?;
    let Some(name) = body.or(rows.first().map(|r| r.body.as_str())) else {
        return Err(read_err(path, "no force samples"));
    };
    let mut s = ForceSeries::default();
    for r in rows.iter().filter(|r| r.body == name) {
        s.t.push(r.t);
        s.cd.push(r.cd);
        s.cl.push(r.cl);
        // C from F_ib with the same normalisation as cd (cd / fx = 1 / (0.5 D))
        s.cd_ib.push(if r.fx != 0.0 {
            r.cd / r.fx * r.fx_ib
        } else {
            2.0 * r.fx_ib
        });
    }
    if s.t.is_empty() {
        return Err(read_err(path, "no force samples for that body"));
    }
    Ok(s)
}

/// Read a reference curve: two numeric columns, lines starting with '#' and a header
/// line skipped.
pub fn read_curve(path: &Path) -> Result<(Vec<f64>, Vec<f64>), PostError> {
    let text = std::fs::read_to_string(path).map_err(|e| io_err(path, e))?;
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for line in text.lines().filter(|l| !l.trim_start().starts_with('#')) {
        let mut it = line.split(',').map(|v| v.trim().parse::<f64>());
        if let (Some(Ok(a)), Some(Ok(b))) = (it.next(), it.next()) {
            x.push(a);
            y.push(b);
        }
    }
    if x.is_empty() {
        return Err(read_err(path, "no numeric rows"));
    }
    Ok((x, y))
}

/// Average of y over `bins` equal phase bins of the cycles in [t0, t1] (phase = t/T mod 1).
/// Returns bin centres (t/T in [0, 1)) and means; empty bins are NaN.
pub fn phase_average(
    t: &[f64],
    y: &[f64],
    period: f64,
    t0: f64,
    t1: f64,
    bins: usize,
) -> (Vec<f64>, Vec<f64>) {
    let mut sum = vec![0.0; bins];
    let mut n = vec![0usize; bins];
    for (&ti, &yi) in t.iter().zip(y) {
        if ti < t0 || ti > t1 {
            continue;
        }
        let ph = (ti / period).rem_euclid(1.0);
        let k = ((ph * bins as f64) as usize).min(bins - 1);
        sum[k] += yi;
        n[k] += 1;
    }
    let centres = (0..bins).map(|k| (k as f64 + 0.5) / bins as f64).collect();
    let means = sum
        .iter()
        .zip(&n)
        .map(|(s, &c)| if c > 0 { s / c as f64 } else { f64::NAN })
        .collect();
    (centres, means)
}

/// C_d over one limit cycle: the raw samples of the last `cycles` periods folded onto one
/// period, their phase average, and an optional reference curve given as
/// (t/T, F/(rho U^2 D)) (so C = 2 x the second column).
pub fn plot_cycle(
    forces: &ForceSeries,
    period: f64,
    cycles: f64,
    reference: Option<(&[f64], &[f64], &str)>,
    title: &str,
    out: &Path,
) -> Result<(), PostError> {
    let t1 = *forces.t.last().unwrap();
    let t0 = t1 - cycles * period;
    let (mut fx, mut fy) = (Vec::new(), Vec::new());
    for (&t, &c) in forces.t.iter().zip(&forces.cd) {
        if t >= t0 {
            fx.push((t / period).rem_euclid(1.0));
            fy.push(c);
        }
    }
    let (pc, pm) = phase_average(&forces.t, &forces.cd, period, t0, t1, 40);
    let mut series = vec![
        LineSeries {
            label: format!(
                "DFIB-SPH raw samples, last {cycles} {}",
                if cycles == 1.0 { "cycle" } else { "cycles" }
            ),
            x: fx,
            y: fy,
            style: SeriesStyle::Markers,
        },
        LineSeries {
            label: "DFIB-SPH phase average (40 bins)".into(),
            x: pc,
            y: pm,
            style: SeriesStyle::LineAndMarkers,
        },
    ];
    if let Some((rx, ry, label)) = reference {
        series.push(LineSeries {
            label: label.to_string(),
            x: rx.to_vec(),
            y: ry.iter().map(|v| 2.0 * v).collect(),
            style: SeriesStyle::LineAndMarkers,
        });
    }
    let fig = Figure {
        title: title.to_string(),
        x_label: "t/T".into(),
        y_label: "C_d = F_x / (0.5 rho U^2 D)".into(),
        series,
        x_range: Some((0.0, 1.0)),
        y_range: Some((-6.0, 6.0)),
        h_lines: vec![0.0],
        ..Default::default()
    };
    write_png(&fig, out, 1000, 650)?;
    Ok(())
}

/// A run's limit cycle against a reference curve, at the reference's own phases.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleComparison {
    /// Distinct phases compared (a point at t/T = 1 repeats the one at 0 and is dropped).
    pub phases: usize,
    /// Root-mean-square and largest difference of C = F_x / (0.5 rho U^2 D).
    pub rms: f64,
    pub max_abs: f64,
    /// Largest |C| of the reference.
    pub reference_peak: f64,
    /// Morison coefficients of the run and of the reference from the same phases.
    pub run: crate::analysis::Morison,
    pub reference: crate::analysis::Morison,
}

/// Half-width, in t/T, of the phase window whose samples give the run's value at a
/// reference phase.
const PHASE_WINDOW: f64 = 0.01;

/// Compare the last `cycles` periods of `forces` with a reference curve
/// (t/T, F/(rho U^2 D)), so C_ref = 2 x the second column. At each reference phase the
/// run's value is the mean of its samples within +-0.01 T of that phase. The Morison
/// coefficients of both come from the same phases by the periodic trapezoid rule (on
/// equally spaced phases the discrete Fourier transform, exact for the harmonics that
/// the points resolve), with KC = the period (U = D = 1).
pub fn compare_cycle(
    forces: &ForceSeries,
    period: f64,
    cycles: f64,
    ref_phase: &[f64],
    ref_half_c: &[f64],
) -> Result<CycleComparison, String> {
    let t1 = *forces.t.last().ok_or("no force samples")?;
    let t0 = t1 - cycles * period;
    let mut points: Vec<(f64, f64)> = ref_phase
        .iter()
        .zip(ref_half_c)
        .map(|(&p, &c)| (p.rem_euclid(1.0), 2.0 * c))
        .collect();
    points.sort_by(|a, b| a.0.total_cmp(&b.0));
    points.dedup_by(|a, b| (a.0 - b.0).abs() < 1e-9);
    if points.len() < 3 {
        return Err("the reference curve needs at least 3 distinct phases".into());
    }
    let mut run = Vec::with_capacity(points.len());
    for &(ph, _) in &points {
        let (mut sum, mut n) = (0.0, 0usize);
        for (&t, &c) in forces.t.iter().zip(&forces.cd) {
            let d = ((t / period).rem_euclid(1.0) - ph).abs();
            if t >= t0 && d.min(1.0 - d) <= PHASE_WINDOW {
                sum += c;
                n += 1;
            }
        }
        if n == 0 {
            return Err(format!(
                "no sample of the run within 0.01 T of phase {ph:.4}"
            ));
        }
        run.push(sum / n as f64);
    }
    let diffs: Vec<f64> = run.iter().zip(&points).map(|(r, p)| r - p.1).collect();
    let phases: Vec<f64> = points.iter().map(|p| p.0).collect();
    let reference: Vec<f64> = points.iter().map(|p| p.1).collect();
    Ok(CycleComparison {
        phases: points.len(),
        rms: (diffs.iter().map(|d| d * d).sum::<f64>() / diffs.len() as f64).sqrt(),
        max_abs: diffs.iter().fold(0.0, |m: f64, d| m.max(d.abs())),
        reference_peak: reference.iter().fold(0.0, |m: f64, c| m.max(c.abs())),
        run: morison_of_cycle(&phases, &run, period),
        reference: morison_of_cycle(&phases, &reference, period),
    })
}

/// Morison coefficients of one cycle given at sorted phases in [0, 1), by the periodic
/// trapezoid rule (C = cd cos|cos| - ci (pi^2/KC) sin, phi = 2 pi t/T).
fn morison_of_cycle(phase: &[f64], c: &[f64], kc: f64) -> crate::analysis::Morison {
    use std::f64::consts::PI;
    let n = phase.len();
    let (mut a1, mut b1) = (0.0, 0.0);
    for k in 0..n {
        let next = if k + 1 < n {
            phase[k + 1]
        } else {
            phase[0] + 1.0
        };
        let prev = if k > 0 {
            phase[k - 1]
        } else {
            phase[n - 1] - 1.0
        };
        let w = 0.5 * (next - prev);
        let (s, co) = (2.0 * PI * phase[k]).sin_cos();
        a1 += 2.0 * w * c[k] * co;
        b1 += 2.0 * w * c[k] * s;
    }
    crate::analysis::Morison::from_first_harmonic(a1, b1, kc)
}

/// The three Morison fits of the in-line force over the last `cycles` periods of the
/// series (KC = the period, U = D = 1): first harmonics, least squares and Morison's
/// own method at the instants (`analysis`), as `summary.json` gives them at the end
/// of a run.
pub fn morison_fits(
    forces: &ForceSeries,
    period: f64,
    cycles: f64,
) -> [crate::analysis::Morison; 3] {
    let w = last_cycles(forces, period, cycles);
    crate::analysis::morison_fits(&forces.t[w.clone()], &forces.cd[w], period)
}

/// The samples of the last `cycles` periods of the series.
fn last_cycles(forces: &ForceSeries, period: f64, cycles: f64) -> std::ops::Range<usize> {
    let t1 = forces.t.last().copied().unwrap_or(0.0);
    crate::analysis::window(&forces.t, t1 - cycles * period, t1)
}

/// The three Morison fits of each of the last `cycles` whole periods of the series
/// (`analysis::morison_fits_per_period`), for the period-to-period scatter.
pub fn morison_fits_per_period(
    forces: &ForceSeries,
    period: f64,
    cycles: f64,
) -> Vec<crate::analysis::PeriodFits> {
    let w = last_cycles(forces, period, cycles);
    crate::analysis::morison_fits_per_period(&forces.t[w.clone()], &forces.cd[w], period)
}

/// The oscillation period, case name and analysis periods of a finished run, from its
/// `case.resolved.toml`.
pub fn run_info(run_dir: &Path) -> Result<(f64, String, f64), PostError> {
    let path = run_dir.join("case.resolved.toml");
    let case = crate::case::read_resolved(&path).map_err(|e| match e {
        crate::case::CaseError::Io { file, reason } => PostError::Io { path: file, reason },
        e => read_err(&path, e),
    })?;
    Ok((
        case.derived.period,
        case.case.name,
        case.run.analysis_periods,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// The Morison curve C = cd cos|cos| - ci (pi^2/KC) sin at phase p.
    fn morison_curve(cd: f64, ci: f64, kc: f64, p: f64) -> f64 {
        let (s, c) = (2.0 * PI * p).sin_cos();
        cd * c * c.abs() - ci * PI * PI / kc * s
    }

    /// A run that is the reference curve compares with zero difference, and the Morison
    /// fit at 10 equally spaced phases (the Dütsch file's sampling) recovers the
    /// coefficients of a pure Morison curve to the aliasing of its 9th and 11th
    /// harmonics (under 1 %); an offset of 0.1 shows as rms and largest difference 0.1.
    #[test]
    fn cycle_comparison_against_a_reference() {
        let (kc, cd, ci) = (5.0, 2.1, 1.45);
        let mut f = ForceSeries::default();
        for k in 0..30000 {
            let t = k as f64 * 0.001;
            f.t.push(t);
            f.cd.push(morison_curve(cd, ci, kc, t / kc));
        }
        let ph: Vec<f64> = (0..=10).map(|k| k as f64 / 10.0).collect();
        let half: Vec<f64> = ph
            .iter()
            .map(|&p| 0.5 * morison_curve(cd, ci, kc, p))
            .collect();
        let c = compare_cycle(&f, kc, 3.0, &ph, &half).unwrap();
        assert_eq!(c.phases, 10);
        assert!(c.rms < 0.01 && c.max_abs < 0.02, "{c:?}");
        assert!((c.reference.cd - cd).abs() < 0.01 * cd, "{c:?}");
        assert!((c.reference.ci - ci).abs() < 0.01 * ci, "{c:?}");
        assert!((c.run.cd - c.reference.cd).abs() < 0.01, "{c:?}");
        let shifted: Vec<f64> = half.iter().map(|h| h - 0.05).collect();
        let c = compare_cycle(&f, kc, 3.0, &ph, &shifted).unwrap();
        assert!(
            (c.rms - 0.1).abs() < 0.01 && (c.max_abs - 0.1).abs() < 0.02,
            "{c:?}"
        );
    }

    #[test]
    fn phase_average_of_a_periodic_signal() {
        let period = 2.0;
        let t: Vec<f64> = (0..8000)
            .map(|k| k as f64 * 0.001 + 0.0003 * ((k % 7) as f64))
            .collect();
        let y: Vec<f64> = t
            .iter()
            .map(|t| (2.0 * std::f64::consts::PI * t / period).cos())
            .collect();
        let (c, m) = phase_average(&t, &y, period, 2.0, 8.0, 20);
        for (ph, v) in c.iter().zip(&m) {
            let want = (2.0 * std::f64::consts::PI * ph).cos();
            assert!((v - want).abs() < 0.02, "{ph}: {v} vs {want}");
        }
    }
}

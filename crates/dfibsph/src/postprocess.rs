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
    #[error("{path}: {reason}")]
    Read { path: String, reason: String },
    #[error("{0}")]
    Plot(#[from] PlotError),
}

/// A read error naming the file.
pub(crate) fn read_err(path: &Path, reason: impl std::fmt::Display) -> PostError {
    PostError::Read {
        path: path.display().to_string(),
        reason: reason.to_string(),
    }
}

/// Read the rows of one body (by name, or the first body when `body` is None).
pub fn read_forces(path: &Path, body: Option<&str>) -> Result<ForceSeries, PostError> {
    let mut rdr = csv::Reader::from_path(path).map_err(|e| read_err(path, e))?;
    let headers = rdr.headers().map_err(|e| read_err(path, e))?.clone();
    let col = |name: &str| {
        headers
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| read_err(path, format!("no column {name:?}")))
    };
    let (cb, ct, ccd, ccl, cfx, cfx_ib) = (
        col("body")?,
        col("t")?,
        col("cd")?,
        col("cl")?,
        col("fx")?,
        col("fx_ib")?,
    );
    let mut s = ForceSeries::default();
    let mut first: Option<String> = None;
    for (n, rec) in rdr.records().enumerate() {
        let rec = rec.map_err(|e| read_err(path, e))?;
        let name = &rec[cb];
        let wanted = match body {
            Some(b) => name == b,
            None => first.get_or_insert_with(|| name.to_string()) == name,
        };
        if !wanted {
            continue;
        }
        let num = |c: usize| -> Result<f64, PostError> {
            rec[c]
                .parse::<f64>()
                .map_err(|e| read_err(path, format!("row {}: {e}", n + 2)))
        };
        let (cd, fx, fx_ib) = (num(ccd)?, num(cfx)?, num(cfx_ib)?);
        s.t.push(num(ct)?);
        s.cd.push(cd);
        s.cl.push(num(ccl)?);
        // C from F_ib with the same normalisation as cd (cd / fx = 1 / (0.5 D))
        s.cd_ib.push(if fx != 0.0 {
            cd / fx * fx_ib
        } else {
            2.0 * fx_ib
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
    let text = std::fs::read_to_string(path).map_err(|e| read_err(path, e))?;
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
            label: format!("DFIB-SPH raw samples, last {cycles} cycles"),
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
        log_y: false,
    };
    write_png(&fig, out, 1000, 650)?;
    Ok(())
}

/// The oscillation period, case name and analysis periods of a finished run, from its
/// `case.resolved.toml`.
pub fn run_info(run_dir: &Path) -> Result<(f64, String, f64), PostError> {
    let path = run_dir.join("case.resolved.toml");
    let text = std::fs::read_to_string(&path).map_err(|e| read_err(&path, e))?;
    let table: toml::Table = toml::from_str(&text).map_err(|e| read_err(&path, e.message()))?;
    let get = |sec: &str, key: &str| table.get(sec).and_then(|s| s.get(key)).cloned();
    let period = get("derived", "period")
        .and_then(|v| v.as_float())
        .ok_or_else(|| read_err(&path, "no derived.period"))?;
    let name = get("case", "name")
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default();
    let cycles = get("run", "analysis_periods")
        .and_then(|v| v.as_float())
        .unwrap_or(1.0);
    Ok((period, name, cycles))
}

#[cfg(test)]
mod tests {
    use super::*;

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

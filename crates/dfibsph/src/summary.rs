//! `summary.json`: run statistics and, over the analysis window (the last
//! `run.analysis_periods` periods), the reduced quantities per body and gauge.

use crate::analysis::{
    morison_coefficients, morison_fits, morison_fits_per_period, peak_f_over_f0, spectrum,
    standard_error_by_period, standard_error_over_periods, time_mean, time_rms, window, Morison,
};
use crate::case::Case;
use crate::equations::eos::quarter_wave_sound_frequency;
use crate::records::Records;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Summary {
    pub version: String,
    pub case: String,
    pub particles: ParticleCounts,
    pub steps: u64,
    #[serde(deserialize_with = "nan_if_null")]
    pub simulated_time: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub wall_seconds: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub particle_steps_per_second: f64,
    pub left_domain: usize,
    pub captured_by_bodies: usize,
    pub analysis_window: [f64; 2],
    pub bodies: Vec<BodySummary>,
    pub gauges: Vec<GaugeSummary>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ParticleCounts {
    pub fluid: usize,
    pub wall: usize,
    pub body: usize,
    pub total: usize,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MorisonFit {
    #[serde(deserialize_with = "nan_if_null")]
    pub c_d: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub c_i: f64,
}

impl From<Morison> for MorisonFit {
    fn from(m: Morison) -> Self {
        MorisonFit {
            c_d: m.cd,
            c_i: m.ci,
        }
    }
}

/// The three Morison fits of one record: first harmonics, least squares, at the
/// instants (`analysis::morison_fits`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MorisonFits {
    pub first_harmonics: MorisonFit,
    pub least_squares: MorisonFit,
    pub at_instants: MorisonFit,
}

impl From<[Morison; 3]> for MorisonFits {
    fn from([h, l, i]: [Morison; 3]) -> Self {
        MorisonFits {
            first_harmonics: h.into(),
            least_squares: l.into(),
            at_instants: i.into(),
        }
    }
}

/// The three fits over one whole period of the analysis window.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PeriodSummary {
    /// Start time of the period.
    #[serde(deserialize_with = "nan_if_null")]
    pub start: f64,
    #[serde(flatten)]
    pub fits: MorisonFits,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct BodySummary {
    pub name: String,
    #[serde(deserialize_with = "nan_if_null")]
    pub cd_rms: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub cl_rms: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub cl_mean: f64,
    /// Standard errors of cd_rms, cl_rms and cl_mean from their period-to-period scatter
    /// (`analysis::standard_error_by_period`): how far each may move by that noise alone;
    /// null (not available) with fewer than two analysed periods.
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub cd_rms_standard_error: f64,
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub cl_rms_standard_error: f64,
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub cl_mean_standard_error: f64,
    /// Morison c_d, c_i from F = F_ib + M_in a_s (the force on the body).
    pub morison: MorisonFit,
    /// The same from F_ib alone (without the inertia of the fluid inside the body).
    pub morison_ib: MorisonFit,
    /// Morison c_d, c_i of F by least squares in time (`analysis::morison_least_squares`),
    /// for comparison with studies that fit that way.
    pub morison_least_squares: MorisonFit,
    /// Morison c_d, c_i of F by Morison's own method, from the force at the instants of
    /// peak velocity and of peak acceleration (`analysis::morison_at_instants`).
    pub morison_at_instants: MorisonFit,
    /// The three fits of F over each whole period of the analysis window
    /// (`analysis::morison_fits_per_period`).
    pub morison_per_period: Vec<PeriodSummary>,
    /// Standard error of the mean of the per-period values: how far the coefficients
    /// above may move by the noise from period to period alone; null (not available)
    /// with fewer than two analysed periods.
    pub morison_standard_error: Option<MorisonFits>,
    pub cd_peak_f_over_f0: Option<f64>,
    pub cl_peak_f_over_f0: Option<f64>,
    #[serde(deserialize_with = "nan_if_null")]
    pub inside_mass: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct GaugeSummary {
    pub name: String,
    #[serde(deserialize_with = "nan_if_null")]
    pub x: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub eta_rms: f64,
    /// Standard error of eta_rms from its period-to-period scatter, as for the forces.
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub eta_rms_standard_error: f64,
    pub peak_f_over_f0: Option<f64>,
}

/// A field that a file of an earlier version does not have.
pub(crate) fn nan() -> f64 {
    f64::NAN
}

/// serde_json writes a NaN as null; read null back as NaN.
pub(crate) fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Option::<f64>::deserialize(d).map(|v| v.unwrap_or(f64::NAN))
}

/// Write `summary` to `path` as pretty JSON, atomically (never a half-written file).
pub fn write(path: &std::path::Path, summary: &Summary) -> std::io::Result<()> {
    let json = serde_json::to_string_pretty(summary).expect("summary serialises");
    crate::output::atomic::write_bytes_atomic(path, json.as_bytes())
}

/// Read a `summary.json` back.
pub fn read(path: &std::path::Path) -> Result<Summary, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// The summary of the finished run in `run_dir`, computed again from its records
/// (`case.resolved.toml`, forces.csv, gauges.csv) by this version's analysis. The run's
/// own statistics (particles, steps, simulated and wall time, speed, particles removed
/// and captured, M_in) are kept from its `summary.json`, which the run wrote last.
pub fn resummarise(run_dir: &std::path::Path) -> Result<Summary, String> {
    let case = crate::case::read_resolved(&run_dir.join("case.resolved.toml"))
        .map_err(|e| e.to_string())?;
    let old = read(&run_dir.join("summary.json"))?;
    if old.bodies.len() != case.bodies.len() {
        return Err(format!(
            "{}: {} bodies, the case has {}",
            run_dir.join("summary.json").display(),
            old.bodies.len(),
            case.bodies.len()
        ));
    }
    let rec = Records::read(run_dir, &case).map_err(|e| e.to_string())?;
    let p = &old.particles;
    let totals = RunTotals {
        counts: [p.fluid, p.wall, p.body],
        steps: old.steps,
        time: old.simulated_time,
        left_domain: old.left_domain,
        captured_by_bodies: old.captured_by_bodies,
        inside_mass: old.bodies.iter().map(|b| b.inside_mass).collect(),
        wall_seconds: old.wall_seconds,
        particle_steps: old.particle_steps_per_second * old.wall_seconds,
    };
    // the speed as written, not its quotient again (which may differ in the last bit)
    Ok(Summary {
        particle_steps_per_second: old.particle_steps_per_second,
        ..summarise(&case, &rec, &totals)
    })
}

/// Frequencies below this (in f/f0) are not taken as spectral peaks (slow drift).
const MIN_PEAK_F: f64 = 0.25;

/// With a free surface, spectral peaks are read below this share of the water column's
/// quarter-wave sound frequency (`eos::quarter_wave_sound_frequency`). The model's sound
/// rings at 0.89-0.93 of it (a fixed cylinder in a still column 7 D deep,
/// `tests/suite/sound_in_the_column.rs`, and the study's tanks at dx = 0.2 D), and in the
/// lift it can outgrow the flow's own harmonics (docs/method-notes.md, "Sound in
/// the water column").
const SOUND_SHARE: f64 = 2.0 / 3.0;

/// The band of f/f0 in which a run's spectral peaks are read: from [`MIN_PEAK_F`] up to
/// two thirds of the water column's quarter-wave sound frequency with a free surface,
/// without an upper end otherwise.
pub fn peak_band(case: &Case) -> [f64; 2] {
    let top = column_sound_frequency(case)
        .map_or(f64::INFINITY, |f| SOUND_SHARE * f * case.derived.period);
    [MIN_PEAK_F, top]
}

/// The quarter-wave sound frequency of a case's water column (per unit time), with a
/// free surface; None without one.
pub fn column_sound_frequency(case: &Case) -> Option<f64> {
    case.derived
        .free_surface
        .then(|| quarter_wave_sound_frequency(case.derived.c0, case.tank.water_depth))
}

/// What a summary needs of a run besides its records.
#[derive(Debug, Clone, Default)]
pub struct RunTotals {
    /// Fluid, wall and body particles at the end.
    pub counts: [usize; 3],
    pub steps: u64,
    pub time: f64,
    pub left_domain: usize,
    pub captured_by_bodies: usize,
    /// M_in of each body at the end.
    pub inside_mass: Vec<f64>,
    pub wall_seconds: f64,
    pub particle_steps: f64,
}

/// The summary of a run from its records (the analysis window is the last
/// `run.analysis_periods` periods before `totals.time`).
pub fn summarise(case: &Case, rec: &Records, totals: &RunTotals) -> Summary {
    let end = totals.time;
    let period = case.derived.period;
    let t0 = (end - case.run.analysis_periods * period).max(0.0);
    let f0 = 1.0 / period;
    let band = peak_band(case);
    // KC = U T / D (U = 1)
    let kc = period / case.derived.reference_length;
    let q = 0.5 * case.derived.reference_length;
    let bodies = case
        .bodies
        .iter()
        .enumerate()
        .map(|(b, spec)| {
            let rows: Vec<_> = rec.forces.iter().filter(|r| r.body == spec.name).collect();
            let t: Vec<f64> = rows.iter().map(|r| r.t).collect();
            let w = window(&t, t0, end);
            let t = &t[w.clone()];
            let rows = &rows[w];
            let cd: Vec<f64> = rows.iter().map(|r| r.cd).collect();
            let cl: Vec<f64> = rows.iter().map(|r| r.cl).collect();
            let cd_ib: Vec<f64> = rows.iter().map(|r| r.fx_ib / q).collect();
            let [harmonic, least_squares, at_instants] = morison_fits(t, &cd, kc);
            let per_period = morison_fits_per_period(t, &cd, kc);
            BodySummary {
                name: spec.name.clone(),
                cd_rms: time_rms(t, &cd),
                cl_rms: time_rms(t, &cl),
                cl_mean: time_mean(t, &cl),
                cd_rms_standard_error: standard_error_by_period(t, &cd, period, time_rms),
                cl_rms_standard_error: standard_error_by_period(t, &cl, period, time_rms),
                cl_mean_standard_error: standard_error_by_period(t, &cl, period, time_mean),
                morison: harmonic.into(),
                morison_ib: morison_coefficients(t, &cd_ib, kc).into(),
                morison_least_squares: least_squares.into(),
                morison_at_instants: at_instants.into(),
                morison_standard_error: standard_error_over_periods(&per_period).map(Into::into),
                morison_per_period: per_period
                    .iter()
                    .map(|p| PeriodSummary {
                        start: p.start,
                        fits: p.fits.into(),
                    })
                    .collect(),
                cd_peak_f_over_f0: peak_f_over_f0(&spectrum(t, &cd, f0), band),
                cl_peak_f_over_f0: peak_f_over_f0(&spectrum(t, &cl, f0), band),
                inside_mass: totals.inside_mass.get(b).copied().unwrap_or(0.0),
            }
        })
        .collect();
    let gauges = case
        .gauges
        .iter()
        .enumerate()
        .map(|(g, spec)| {
            let w = window(&rec.gauge_t, t0, end);
            // drop samples where no surface was found
            let (t, y): (Vec<f64>, Vec<f64>) = rec.gauge_t[w.clone()]
                .iter()
                .zip(&rec.gauge_eta[g][w])
                .filter(|(_, y)| y.is_finite())
                .map(|(t, y)| (*t, *y))
                .unzip();
            GaugeSummary {
                name: spec.name.clone(),
                x: spec.x,
                eta_rms: time_rms(&t, &y),
                eta_rms_standard_error: standard_error_by_period(&t, &y, period, time_rms),
                peak_f_over_f0: peak_f_over_f0(&spectrum(&t, &y, f0), band),
            }
        })
        .collect();
    let [fluid, wall, body] = totals.counts;
    let wall_seconds = totals.wall_seconds;
    Summary {
        version: env!("CARGO_PKG_VERSION").to_string(),
        case: case.case.name.clone(),
        particles: ParticleCounts {
            fluid,
            wall,
            body,
            total: fluid + wall + body,
        },
        steps: totals.steps,
        simulated_time: totals.time,
        wall_seconds,
        particle_steps_per_second: if wall_seconds > 0.0 {
            totals.particle_steps / wall_seconds
        } else {
            0.0
        },
        left_domain: totals.left_domain,
        captured_by_bodies: totals.captured_by_bodies,
        analysis_window: [t0, end],
        bodies,
        gauges,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::records::ForceRow;
    use std::f64::consts::TAU;

    const CYLINDER_IN_A_TANK: &str = r#"
[case]
name = "band"
[flow]
reynolds = 100
keulegan_carpenter = 7
froude = 0.35
[numerics]
dx = 0.2
[tank]
length = 20
height = 10
water_depth = 7
[[bodies]]
name = "cylinder"
shape = "circle"
diameter = 1
center_x = 10
submergence = 1
[run]
periods = 6
analysis_periods = 5
"#;

    /// The band ends at two thirds of c0 / (4 L): at Fr = 0.35, depth 7 D and KC = 7,
    /// c0 = 10 sqrt(7) / 0.35 and the band's top is (2/3) 18.898 f0; without a free
    /// surface it has no top.
    #[test]
    fn the_peak_band_ends_below_the_sound_of_the_water_column() {
        let case = crate::case::parse(CYLINDER_IN_A_TANK, "band").unwrap();
        let c0 = 10.0 * 7f64.sqrt() / 0.35;
        let [lo, hi] = peak_band(&case);
        assert_eq!(lo, MIN_PEAK_F);
        assert!((hi - 2.0 / 3.0 * c0 / 28.0 * 7.0).abs() < 1e-12, "{hi}");
        let closed = r#"
[flow]
reynolds = 100
keulegan_carpenter = 5
[numerics]
dx = 0.2
[tank]
length = 6
height = 6
periodic_x = true
periodic_y = true
[[bodies]]
name = "cylinder"
shape = "circle"
diameter = 1
center = [3, 3]
"#;
        let case = crate::case::parse(closed, "closed").unwrap();
        assert!(!case.derived.free_surface);
        assert_eq!(peak_band(&case)[1], f64::INFINITY);
    }

    /// A lift of a tone at 2 f0 and a larger one at 0.9 c0 / (4 L), where the water
    /// column's sound rings: the summary's lift peak is the tone at 2 f0.
    #[test]
    fn the_lift_peak_leaves_the_sound_of_the_water_column_out() {
        let case = crate::case::parse(CYLINDER_IN_A_TANK, "band").unwrap();
        let period = case.derived.period;
        let sound = 0.9 * case.derived.c0 / 28.0;
        let end = 6.0 * period;
        let forces = (0..=60_000)
            .map(|i| {
                let t = end * i as f64 / 60_000.0;
                ForceRow {
                    body: "cylinder".into(),
                    t,
                    x: 0.0,
                    y: 0.0,
                    u: 0.0,
                    v: 0.0,
                    ax: 0.0,
                    ay: 0.0,
                    fx_ib: 0.0,
                    fy_ib: 0.0,
                    fx: 0.0,
                    fy: 0.0,
                    cd: (TAU * t / period).sin(),
                    cl: 0.3 * (2.0 * TAU * t / period).sin() + 0.6 * (TAU * sound * t).sin(),
                }
            })
            .collect();
        let rec = Records {
            forces,
            ..Records::for_case(&case)
        };
        let totals = RunTotals {
            time: end,
            inside_mass: vec![0.0],
            ..Default::default()
        };
        let s = summarise(&case, &rec, &totals);
        let b = &s.bodies[0];
        assert!(
            (b.cl_peak_f_over_f0.unwrap() - 2.0).abs() < 0.05,
            "{:?}",
            b.cl_peak_f_over_f0
        );
        assert!((b.cd_peak_f_over_f0.unwrap() - 1.0).abs() < 0.05);
        // the same records without a top to the band: the sound's tone
        let all = peak_f_over_f0(
            &spectrum(
                &rec.forces.iter().map(|r| r.t).collect::<Vec<_>>(),
                &rec.forces.iter().map(|r| r.cl).collect::<Vec<_>>(),
                1.0 / period,
            ),
            [MIN_PEAK_F, f64::INFINITY],
        )
        .unwrap();
        assert!(
            (all - sound * period).abs() < 0.1,
            "{all} vs {}",
            sound * period
        );
    }

    /// A summary written before the standard errors existed still reads, with them NaN.
    #[test]
    fn a_gauge_summary_without_its_standard_error_reads_as_nan() {
        let old = r#"{"name": "g", "x": 1.5, "eta_rms": 0.07, "peak_f_over_f0": 1.0}"#;
        let g: GaugeSummary = serde_json::from_str(old).unwrap();
        assert_eq!(g.eta_rms, 0.07);
        assert!(g.eta_rms_standard_error.is_nan());
        let new = r#"{"name": "g", "x": 1.5, "eta_rms": 0.07, "eta_rms_standard_error": 0.004,
                      "peak_f_over_f0": null}"#;
        let g: GaugeSummary = serde_json::from_str(new).unwrap();
        assert_eq!(g.eta_rms_standard_error, 0.004);
    }
}

//! The reflection coefficient of each side of a finished case, from the gauges a study's
//! `[layout]` places ([`REFLECTION_GAUGES`]) and `gauges.csv`, by the two-gauge method
//! or, with a middle gauge or a row, the least squares with the wavenumber fitted
//! ([`crate::analysis::reflection`]), over the case's analysis window.

use super::spec::{row_gauge_name, REFLECTION_GAUGES};
use crate::analysis::gauge_row::{fit_row, RowFits, RowGauge};
use crate::analysis::reflection::{complex_amplitude, separate, Component};
use crate::analysis::scatter::CorrelatedError;
use crate::analysis::waves::{LaminarDecay, LinearWave};
use crate::analysis::window;
use crate::case::Case;
use crate::records::{read_gauges, GAUGES_FILE};
use std::path::Path;

/// The target: K_r at most this on each side.
pub const TARGET_KR: f64 = 0.05;

/// K_r on one side of the body, over the analysis window.
#[derive(Debug, Clone, PartialEq)]
pub struct SideReflection {
    /// `left` or `right`.
    pub side: String,
    /// x of the gauges, from the one nearest the body outwards (two, three with the
    /// middle one, or a row's).
    pub gauges_x: Vec<f64>,
    /// From the inner to the outer gauge over the wavelength at the forcing frequency.
    pub spacing_over_wavelength: f64,
    /// Height (twice the amplitude) of the incident wave at the forcing frequency.
    pub incident_height: f64,
    /// K_r at the forcing frequency (NaN where not measured), and its standard error
    /// from the gauges' scatter about the fit (NaN with two or three gauges).
    pub kr_forcing: f64,
    pub kr_forcing_se: f64,
    /// That error with the scatter's correlation from gauge to gauge along a row taken
    /// in, and the correlation read ([`crate::analysis::scatter`]; the independent error
    /// and NaN for fewer than six gauges).
    pub kr_forcing_correlated: CorrelatedError,
    /// With four gauges or more: the decay rate in space of the waves at f0 and K_r at
    /// the inner gauge of waves decaying along their directions of travel, with its
    /// standard error ([`Component::kr_decaying`]; NaN otherwise).
    pub decay: f64,
    pub kr_decaying: f64,
    pub kr_decaying_se: f64,
    pub kr_decaying_correlated: CorrelatedError,
    /// Height of the incident wave and K_r at twice the forcing frequency, where lift
    /// and elevation peak in some cases (NaN where not measured).
    pub incident_height_second: f64,
    pub kr_second: f64,
    /// Whether the component at twice the forcing frequency is the forcing wave's bound
    /// harmonic ([`Component::bound`]): its height is then that of the bound wave, and
    /// `kr_second` is not a reflection coefficient.
    pub second_bound: bool,
    /// The wavenumber at f0 over the linear one: with two gauges, the one the phase lag
    /// between them implies (1 for a lone incident wave as linear theory has it); with
    /// three or more, the fitted one that the separation used.
    pub k_over_linear: f64,
    /// Energy-weighted K_r over the valid components up to
    /// [`crate::analysis::reflection::BAND_MAX_F_OVER_F0`] f0.
    pub kr_band: f64,
    /// Earliest time a wave at the forcing frequency, leaving the body at t = 0 at the
    /// group speed, can be back at the inner gauge after reflection at the inner edge
    /// of the damping layer.
    pub return_time: f64,
    /// End of the analysis window (the end of the run) and the whole periods in it.
    pub window_end: f64,
    pub window_periods: usize,
}

impl SideReflection {
    /// Whether the window can measure the reflection at all: a reflected wave can be
    /// back at the gauges before the window ends.
    pub fn resolved(&self) -> bool {
        self.return_time < self.window_end && self.kr_forcing.is_finite()
    }

    /// K_r at f0 and its standard error as judged against the target: the decaying
    /// waves' where there are four gauges or more, since waves of constant amplitude
    /// read a wave that decays with distance as a reflection; else the two waves'. The
    /// error is the one with the scatter's correlation along the row taken in, which
    /// is the independent one where a row is too short to read it.
    pub fn judged_kr(&self) -> (f64, f64) {
        self.judged()
            .map_or((self.kr_forcing, f64::NAN), |(kr, e)| (kr, e.se))
    }

    /// The judged K_r ([`Self::judged_kr`]) with its correlated error and the
    /// correlation read; None where neither fit was made.
    pub fn judged(&self) -> Option<(f64, CorrelatedError)> {
        if self.kr_decaying.is_finite() {
            Some((self.kr_decaying, self.kr_decaying_correlated))
        } else {
            self.kr_forcing
                .is_finite()
                .then_some((self.kr_forcing, self.kr_forcing_correlated))
        }
    }

    /// [`Self::judged_kr`] against [`TARGET_KR`], with its standard error where there is
    /// one.
    pub fn against_target(&self) -> Target {
        if !self.resolved() {
            return Target::NotResolved;
        }
        let (kr, se) = self.judged_kr();
        judge(kr, se)
    }
}

/// `kr` against [`TARGET_KR`] by twice its standard error `se`; by `kr` alone where
/// there is no error.
fn judge(kr: f64, se: f64) -> Target {
    if !se.is_finite() {
        if kr <= TARGET_KR {
            Target::Met
        } else {
            Target::Missed
        }
    } else if kr + 2.0 * se <= TARGET_KR {
        Target::Met
    } else if kr - 2.0 * se > TARGET_KR {
        Target::Missed
    } else {
        Target::WithinError
    }
}

/// One tank's K_r at f0 read from many sides at once: every resolved side, with its
/// error, of the finished cases of one KC.
///
/// A damping layer's reflection is a property of the layer and of the wave's frequency,
/// not of the body's submergence, and a tank's two layers are mirror images: every side
/// of every case at one KC measures the same K_r, each within its own error. Their
/// inverse-variance weighted mean is its best estimate, with the error 1 / sqrt(sum of
/// the weights). chi^2 of the sides about the mean over its n - 1 degrees of freedom
/// says whether they agree within their errors; where it exceeds 1 the error is scaled
/// by its square root (the Birge ratio), so that a scatter between the sides beyond
/// their errors widens the pooled one instead of being averaged away.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PooledReflection {
    /// How many sides were pooled.
    pub sides: usize,
    /// The weighted mean K_r.
    pub kr: f64,
    /// Its standard error from the sides' errors alone.
    pub se: f64,
    /// chi^2 about the mean over n - 1 (NaN for a single side).
    pub chi2_per_dof: f64,
    /// `se` times sqrt(`chi2_per_dof`) where that exceeds 1, else `se`: the error the
    /// verdict judges with.
    pub se_scaled: f64,
}

impl PooledReflection {
    /// The pooled K_r of `sides`, each a K_r and its standard error; sides without a
    /// finite positive error are left out. None where none is left.
    pub fn of(sides: &[(f64, f64)]) -> Option<PooledReflection> {
        let kept: Vec<(f64, f64)> = sides
            .iter()
            .filter(|(kr, se)| kr.is_finite() && se.is_finite() && *se > 0.0)
            .map(|&(kr, se)| (kr, 1.0 / (se * se)))
            .collect();
        if kept.is_empty() {
            return None;
        }
        let weight: f64 = kept.iter().map(|(_, w)| w).sum();
        let kr = kept.iter().map(|(k, w)| k * w).sum::<f64>() / weight;
        let se = weight.sqrt().recip();
        let chi2_per_dof = if kept.len() > 1 {
            let chi2: f64 = kept.iter().map(|(k, w)| w * (k - kr) * (k - kr)).sum();
            chi2 / (kept.len() - 1) as f64
        } else {
            f64::NAN
        };
        Some(PooledReflection {
            sides: kept.len(),
            kr,
            se,
            chi2_per_dof,
            se_scaled: se * chi2_per_dof.max(1.0).sqrt(),
        })
    }

    /// The pooled K_r of the resolved sides of `sides` ([`SideReflection::judged_kr`]).
    pub fn of_sides<'a>(sides: impl IntoIterator<Item = &'a SideReflection>) -> Option<Self> {
        let judged: Vec<(f64, f64)> = sides
            .into_iter()
            .filter(|x| x.resolved())
            .map(SideReflection::judged_kr)
            .collect();
        PooledReflection::of(&judged)
    }

    /// The pooled K_r against [`TARGET_KR`] by twice its scaled error.
    pub fn against_target(&self) -> Target {
        judge(self.kr, self.se_scaled)
    }
}

/// Where K_r stands against the target.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// K_r + 2 se at most the target (K_r itself with two or three gauges, which give no
    /// se).
    Met,
    /// K_r - 2 se above the target (K_r itself with two or three gauges).
    Missed,
    /// K_r +- 2 se spans the target: the gauges cannot tell.
    WithinError,
    /// The window cannot hold a reflected wave, or K_r was not measured.
    NotResolved,
}

/// The reflection on each side of a finished case in `run_dir` (its
/// `case.resolved.toml` and `gauges.csv`); empty when the case has no gauge pair or no
/// free surface, an error when the files cannot be read.
pub fn read_case(run_dir: &Path) -> Result<Vec<SideReflection>, String> {
    let case = crate::case::read_resolved(&run_dir.join("case.resolved.toml"))
        .map_err(|e| e.to_string())?;
    let index = |name: &str| case.gauges.iter().position(|g| g.name == name);
    let sides: Vec<_> = REFLECTION_GAUGES
        .iter()
        .filter_map(|&(side, inner, middle, outer)| {
            let (a, b) = (index(inner)?, index(outer)?);
            let row = (1..).map_while(|j| index(&row_gauge_name(side, j)));
            let gauges: Vec<usize> = std::iter::once(a)
                .chain(index(middle))
                .chain(row)
                .chain(std::iter::once(b))
                .collect();
            Some((side, gauges))
        })
        .collect();
    let g = -case.derived.gravity[1];
    if sides.is_empty() || !case.derived.free_surface || g <= 0.0 {
        return Ok(Vec::new());
    }
    let rec = read_gauges(&run_dir.join(GAUGES_FILE), &case).map_err(|e| e.to_string())?;
    Ok(sides
        .into_iter()
        .map(|(side, gauges)| side_reflection(&case, side, &gauges, &rec.gauge_t, &rec.gauge_eta))
        .collect())
}

/// The incident wave height and K_r of a component (NaN where there is none).
fn height_and_kr(c: Option<&Component>) -> (f64, f64) {
    c.map_or((f64::NAN, f64::NAN), |c| {
        (2.0 * c.incident, c.coefficient())
    })
}

/// The reflection on one side from `gauges` of `case`, the one nearest the body first
/// and the outermost last (two or more).
pub fn side_reflection(
    case: &Case,
    side: &str,
    gauges: &[usize],
    t: &[f64],
    eta: &[Vec<f64>],
) -> SideReflection {
    assert!(
        gauges.len() >= 2,
        "a side's reflection needs two gauges or more"
    );
    let (d, run, tank) = (&case.derived, &case.run, &case.tank);
    let g = -d.gravity[1];
    let gauges_x: Vec<f64> = gauges.iter().map(|&m| case.gauges[m].x).collect();
    let (xa, xb) = (gauges_x[0], gauges_x[gauges_x.len() - 1]);
    // distances from the inner gauge, in the direction the outgoing wave travels
    let along: Vec<f64> = gauges_x.iter().map(|x| (x - xa).abs()).collect();
    let body_x = case.bodies.first().map_or(f64::NAN, |b| b.center[0]);
    let wave = LinearWave::of_period(d.period, g, tank.water_depth);
    let (wavelength, cg) = wave.map_or((f64::NAN, f64::NAN), |w| (w.wavelength, w.group_speed));
    // the layer's inner edge on this side, from the body
    let edge = if xb < body_x {
        body_x - tank.damping_length
    } else {
        tank.length - tank.damping_length - body_x
    };
    let return_time = (2.0 * edge - (xa - body_x).abs()) / cg;
    let end = run.end_time;
    let w = window(t, end - run.analysis_periods * d.period, end);
    let records: Vec<&[f64]> = gauges.iter().map(|&m| &eta[m][w.clone()]).collect();
    let sep = separate(
        &t[w.clone()],
        &records,
        &along,
        d.period,
        g,
        tank.water_depth,
    );
    let at = sep.as_ref().and_then(|s| s.at_forcing());
    let (incident_height, kr_forcing) = height_and_kr(at);
    let second = sep.as_ref().and_then(|s| s.at_harmonic(2));
    let (incident_height_second, kr_second) = height_and_kr(second);
    let k_over_linear = |c: &Component| {
        if gauges.len() > 2 {
            c.k_over_linear
        } else {
            c.apparent_k_over_linear
        }
    };
    SideReflection {
        side: side.to_string(),
        spacing_over_wavelength: along[along.len() - 1] / wavelength,
        gauges_x,
        incident_height,
        kr_forcing,
        kr_forcing_se: at.map_or(f64::NAN, |c| c.kr_standard_error),
        kr_forcing_correlated: at.map_or(CorrelatedError::UNREAD, |c| c.kr_correlated),
        decay: at.map_or(f64::NAN, |c| c.decay),
        kr_decaying: at.map_or(f64::NAN, |c| c.kr_decaying),
        kr_decaying_se: at.map_or(f64::NAN, |c| c.kr_decaying_se),
        kr_decaying_correlated: at.map_or(CorrelatedError::UNREAD, |c| c.kr_decaying_correlated),
        incident_height_second,
        kr_second,
        second_bound: second.is_some_and(|c| c.bound),
        k_over_linear: at.map_or(f64::NAN, k_over_linear),
        kr_band: sep.as_ref().map_or(f64::NAN, |s| s.kr_band()),
        return_time,
        window_end: end,
        window_periods: sep.as_ref().map_or(0, |s| s.periods),
    }
}

/// The rows of gauges on each side of the body of a finished run
/// ([`crate::analysis::gauge_row`]), at one harmonic of the forcing.
#[derive(Debug, Clone, PartialEq)]
pub struct GaugeRows {
    /// The harmonic n: the fits are at n f0.
    pub harmonic: usize,
    /// The analysed window: its first and last sample times, and its length in periods.
    pub window: (f64, f64),
    pub periods: f64,
    /// Linear theory's wavelength at n f0.
    pub wavelength: f64,
    /// Linear theory's laminar decay of that wave along its way, in the case's viscosity
    /// over a no-slip bed: what viscosity alone would take out of it.
    pub laminar_decay: LaminarDecay,
    /// At n >= 2, the bound harmonic's wavenumber n k_1 over linear theory's at n f0.
    pub k_bound_over_linear: Option<f64>,
    /// `left` and `right`, each with the fits of its gauges.
    pub sides: Vec<(&'static str, RowFits)>,
}

impl GaugeRows {
    /// Every number `dfibsph gauges` prints, as JSON for scripts: the window, the
    /// wavelength, the laminar decay and, per side, the gauges' amplitudes and each fit
    /// by its nearest distance d_min. A value a fit could not give (NaN) is `null`.
    pub fn to_json(&self) -> serde_json::Value {
        use serde_json::json;
        let correlated = |c: &CorrelatedError| json!({"correlation": c.correlation, "se": c.se});
        let side = |fits: &RowFits| {
            json!({
                "gauges": fits.gauges.iter().map(|g| json!({
                    "distance": g.distance,
                    "amplitude": g.amplitude.norm(),
                    "phase_deg": g.amplitude.arg().to_degrees(),
                })).collect::<Vec<_>>(),
                "free": fits.free.iter().map(|f| json!({
                    "d_min": f.d_min,
                    "gauges": f.gauges,
                    "kr_linear": f.kr_linear,
                    "residual_linear": f.residual_linear,
                    "kr_fitted": f.kr_fitted,
                    "kr_fitted_se": f.kr_fitted_se,
                    "k_over_linear": f.k_over_linear,
                    "residual_fitted": f.residual_fitted,
                    "kr_fitted_correlated": correlated(&f.kr_fitted_correlated),
                })).collect::<Vec<_>>(),
                "decaying": fits.damped.iter().map(|f| json!({
                    "d_min": f.d_min,
                    "gauges": f.gauges,
                    "k_over_linear": f.k_over_linear,
                    "decay": f.decay,
                    "decay_se": f.decay_se,
                    "decay_se_correlated": f.decay_correlated.se,
                    "incident": f.incident,
                    "kr_nearest": f.kr_nearest,
                    "kr_nearest_se": f.kr_nearest_se,
                    "kr_farthest": f.kr_farthest,
                    "residual": f.residual,
                    "kr_nearest_correlated": correlated(&f.kr_nearest_correlated),
                })).collect::<Vec<_>>(),
                "with_bound": fits.with_bound.iter().map(|b| json!({
                    "d_min": b.d_min,
                    "gauges": b.gauges,
                    "k_over_linear": b.k_over_linear,
                    "incident": b.incident,
                    "reflected": b.reflected,
                    "bound": b.bound,
                    "residual": b.residual,
                    "bound_alone": b.bound_alone,
                    "residual_alone": b.residual_alone,
                })).collect::<Vec<_>>(),
            })
        };
        let sides: serde_json::Map<String, serde_json::Value> = self
            .sides
            .iter()
            .map(|(name, fits)| (name.to_string(), side(fits)))
            .collect();
        json!({
            "harmonic": self.harmonic,
            "window": [self.window.0, self.window.1],
            "periods": self.periods,
            "wavelength": self.wavelength,
            "laminar_decay": {
                "total": self.laminar_decay.total(),
                "bed": self.laminar_decay.bed,
                "interior": self.laminar_decay.interior,
            },
            "k_bound_over_linear": self.k_bound_over_linear,
            "sides": sides,
        })
    }
}

/// Which samples and gauges [`read_gauge_rows`] fits.
#[derive(Debug, Clone, Copy, Default)]
pub struct RowWindow {
    /// The last `periods` periods (default: the case's analysis periods) ...
    pub periods: Option<f64>,
    /// ... ending at this time (default: the end of the records), so that a window can
    /// close before anything reflected at the layers is back at the gauges.
    pub until: Option<f64>,
    /// Only the gauges at most this far from the body (default: all of them).
    pub within: Option<f64>,
}

/// The gauges on each side of the body of the finished run in `run_dir` (every gauge of
/// its `case.resolved.toml` but one at the first body's x, at its distance from that
/// x), fitted at `harmonic` times the forcing frequency over the window of `gauges.csv`
/// that `span` picks. An error names what is missing (a body, a free surface, three
/// gauges on a side) or the option that is out of range.
pub fn read_gauge_rows(
    run_dir: &Path,
    harmonic: usize,
    span: RowWindow,
) -> Result<GaugeRows, String> {
    let file = run_dir.join("case.resolved.toml");
    let case = crate::case::read_resolved(&file).map_err(|e| e.to_string())?;
    let file = file.display();
    if harmonic == 0 {
        return Err("harmonic: must be at least 1".into());
    }
    let periods = span.periods.unwrap_or(case.run.analysis_periods);
    if !(periods.is_finite() && periods > 0.0) {
        return Err(format!("periods: must be positive, not {periods}"));
    }
    let within = span.within.unwrap_or(f64::INFINITY);
    if within.is_nan() || within <= 0.0 {
        return Err(format!("within: must be a positive distance, not {within}"));
    }
    let body_x = case
        .bodies
        .first()
        .ok_or(format!("{file}: the case has no body"))?
        .center[0];
    let (d, depth) = (&case.derived, case.tank.water_depth);
    let g = -d.gravity[1];
    let wave = |f: f64| LinearWave::of_period(d.period / f, g, depth);
    let (Some(wave), Some(first)) = (wave(harmonic as f64), wave(1.0)) else {
        return Err(format!(
            "{file}: no free surface with gravity for linear waves"
        ));
    };
    let rec = read_gauges(&run_dir.join(GAUGES_FILE), &case).map_err(|e| e.to_string())?;
    let last = rec.gauge_t.last().copied().unwrap_or(f64::NAN);
    let t_end = span.until.unwrap_or(last);
    if t_end.is_nan() || t_end > last + 1e-9 {
        return Err(format!(
            "until: {t_end} is not within the records, which end at t = {last}"
        ));
    }
    let w = window(
        &rec.gauge_t,
        t_end - (periods + 1e-9) * d.period,
        t_end + 1e-9,
    );
    let t = &rec.gauge_t[w.clone()];
    if t.len() < 2 {
        return Err(format!(
            "{}: no samples in the {periods} periods up to t = {t_end}",
            GAUGES_FILE
        ));
    }
    let k_bound = (harmonic >= 2).then_some(harmonic as f64 * first.k);
    let mut sides = Vec::new();
    for (side, sign) in [("left", -1.0), ("right", 1.0)] {
        let gauges: Vec<RowGauge> = case
            .gauges
            .iter()
            .zip(&rec.gauge_eta)
            .filter(|(gauge, _)| {
                let distance = sign * (gauge.x - body_x);
                distance > 1e-9 && distance <= within + 1e-9
            })
            .map(|(gauge, eta)| RowGauge {
                distance: sign * (gauge.x - body_x),
                amplitude: complex_amplitude(t, &eta[w.clone()], wave.omega),
            })
            .collect();
        if gauges.len() < 3 {
            return Err(format!(
                "{file}: fewer than three gauges on the {side} of the body{}",
                span.within
                    .map(|d| format!(" within {d} of it"))
                    .unwrap_or_default()
            ));
        }
        sides.push((side, fit_row(gauges, wave.k, k_bound)));
    }
    Ok(GaugeRows {
        harmonic,
        window: (t[0], t[t.len() - 1]),
        periods,
        wavelength: wave.wavelength,
        laminar_decay: wave.laminar_decay(d.nu),
        k_bound_over_linear: k_bound.map(|k| k / wave.k),
        sides,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn side(kr: f64, se: f64, return_time: f64) -> SideReflection {
        SideReflection {
            side: "left".into(),
            gauges_x: vec![0.0, 1.0],
            spacing_over_wavelength: 0.25,
            incident_height: 0.04,
            kr_forcing: kr,
            kr_forcing_se: se,
            kr_forcing_correlated: CorrelatedError {
                correlation: f64::NAN,
                se,
            },
            decay: f64::NAN,
            kr_decaying: f64::NAN,
            kr_decaying_se: f64::NAN,
            kr_decaying_correlated: CorrelatedError::UNREAD,
            incident_height_second: f64::NAN,
            kr_second: f64::NAN,
            second_bound: false,
            k_over_linear: 1.0,
            kr_band: kr,
            return_time,
            window_end: 100.0,
            window_periods: 5,
        }
    }

    /// Three sides of K_r 0.02, 0.05 and 0.08 with errors 0.01, 0.02 and 0.02 (weights
    /// 10000, 2500, 2500): the mean is (200 + 125 + 200) / 15000 = 0.035, its error
    /// 1 / sqrt(15000), and chi^2 = 10000 * 0.015^2 + 2500 * 0.015^2 + 2500 * 0.045^2 =
    /// 7.875 over 2. Sides that agree better than their errors keep the plain error.
    #[test]
    fn pooled_kr_is_the_weighted_mean_with_its_error_scaled_by_the_scatter() {
        let p = PooledReflection::of(&[(0.02, 0.01), (0.05, 0.02), (0.08, 0.02)]).unwrap();
        assert_eq!(p.sides, 3);
        assert!((p.kr - 0.035).abs() < 1e-15, "{p:?}");
        assert!((p.se - 15000f64.sqrt().recip()).abs() < 1e-15);
        assert!((p.chi2_per_dof - 7.875 / 2.0).abs() < 1e-12);
        assert!((p.se_scaled - p.se * (7.875f64 / 2.0).sqrt()).abs() < 1e-15);
        // 0.035 + 2 * 0.0161 > 0.05 > 0.035 - 2 * 0.0161
        assert_eq!(p.against_target(), Target::WithinError);
        let close = PooledReflection::of(&[(0.02, 0.01), (0.021, 0.01), (f64::NAN, 0.01)]).unwrap();
        assert_eq!(close.sides, 2);
        assert!(close.chi2_per_dof < 1.0 && close.se_scaled == close.se);
        assert!((close.se - 0.5f64.sqrt() * 0.01).abs() < 1e-15);
        assert_eq!(close.against_target(), Target::Met);
        let one = PooledReflection::of(&[(0.2, 0.01), (0.3, f64::NAN)]).unwrap();
        assert!(one.chi2_per_dof.is_nan() && one.se_scaled == 0.01);
        assert_eq!(one.against_target(), Target::Missed);
        assert!(PooledReflection::of(&[(0.03, f64::NAN)]).is_none());
    }

    /// Only resolved sides are pooled, each by the K_r and error its verdict judges.
    #[test]
    fn pooled_sides_are_the_resolved_ones_as_judged() {
        let mut decaying = side(0.09, 0.02, 14.0);
        decaying.kr_decaying = 0.04;
        decaying.kr_decaying_correlated = CorrelatedError {
            correlation: 0.3,
            se: 0.01,
        };
        let sides = [decaying, side(0.04, 0.01, 14.0), side(0.5, 0.01, 200.0)];
        let p = PooledReflection::of_sides(&sides).unwrap();
        assert_eq!(p.sides, 2);
        assert!((p.kr - 0.04).abs() < 1e-15 && p.chi2_per_dof == 0.0);
    }

    /// Met only where K_r + 2 se is within 5 %, missed only where K_r - 2 se is above
    /// it; without an error (two or three gauges) K_r alone decides.
    #[test]
    fn kr_meets_the_target_only_beyond_twice_its_error() {
        assert_eq!(side(0.02, 0.01, 14.0).against_target(), Target::Met);
        assert_eq!(
            side(0.03, 0.011, 14.0).against_target(),
            Target::WithinError
        );
        assert_eq!(side(0.11, 0.023, 14.0).against_target(), Target::Missed);
        assert_eq!(
            side(0.09, 0.021, 14.0).against_target(),
            Target::WithinError
        );
        assert_eq!(side(0.049, f64::NAN, 14.0).against_target(), Target::Met);
        assert_eq!(side(0.051, f64::NAN, 14.0).against_target(), Target::Missed);
        // nothing reflected can be back before the window ends
        assert_eq!(
            side(0.02, 0.001, 120.0).against_target(),
            Target::NotResolved
        );
        assert_eq!(
            side(f64::NAN, 0.001, 14.0).against_target(),
            Target::NotResolved
        );
    }

    /// With the decaying waves fitted (four gauges or more) their K_r is judged, not the
    /// constant-amplitude waves'.
    #[test]
    fn the_decaying_waves_kr_is_judged_where_it_was_fitted() {
        let mut x = side(0.047, 0.018, 14.0);
        assert_eq!(x.against_target(), Target::WithinError);
        x.decay = 0.008;
        x.kr_decaying = 0.004;
        x.kr_decaying_se = 0.009;
        x.kr_decaying_correlated = CorrelatedError {
            correlation: 0.0,
            se: 0.009,
        };
        assert_eq!(x.judged_kr(), (0.004, 0.009));
        assert_eq!(x.against_target(), Target::Met);
        x.kr_decaying = 0.11;
        assert_eq!(x.against_target(), Target::Missed);
    }

    /// The error judged is the one with the scatter's correlation along the row taken
    /// in: a K_r below the target by two independent errors but not by two correlated
    /// ones is within the error.
    #[test]
    fn the_correlated_error_is_judged() {
        let mut x = side(0.03, 0.009, 14.0);
        x.kr_decaying = 0.03;
        x.kr_decaying_se = 0.009;
        x.kr_decaying_correlated = CorrelatedError {
            correlation: 0.0,
            se: 0.009,
        };
        assert_eq!(x.against_target(), Target::Met);
        x.kr_decaying_correlated = CorrelatedError {
            correlation: 0.5,
            se: 0.015,
        };
        assert_eq!(x.judged_kr(), (0.03, 0.015));
        assert_eq!(x.against_target(), Target::WithinError);
    }
}

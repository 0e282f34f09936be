//! The wave field along a row of gauges on one side of a body, and the reflection read
//! from the gauges beyond each distance from it.
//!
//! Near the body the elevation holds more than the two free waves that
//! [`super::reflection`] separates: the evanescent modes of the radiation problem and
//! the wake decay with distance, and a harmonic n f0 of the forcing also holds the
//! forcing wave's bound harmonic. A row of gauges shows where these have died out: the
//! least squares of Mansard & Funke (1980) over the gauges at d >= d_min, for each
//! d_min in turn, gives a K_r that falls as d_min grows while a local disturbance is in
//! the fit, and settles where only the two free waves remain. At a harmonic n >= 2 a
//! third wave, the bound harmonic e^{-i n k_1 x} (k_1 linear theory's at f0, travelling
//! away from the body with the forcing wave), can be fitted beside the free pair.
//!
//! Far from the body a wave that loses energy as it travels (in the bottom boundary
//! layer, or to the scheme's dissipation at a coarse spacing) falls off with distance,
//! which two waves of constant amplitude cannot follow: the damped fit gives both waves
//! a decay rate alpha in space, I e^{-(alpha + ik) x} + R e^{(alpha + ik) x}, so that
//! each decays along its own direction of travel, and K_r = |R/I| e^{2 alpha x} then
//! depends on where it is read.
//!
//! Distances are from the body; in each fit x runs from the first gauge used, away
//! from the body, so the "incident" wave is the one the body radiates.

use super::reflection::{
    fit_decaying_waves, fit_wavenumber, fit_wavenumber_beside, fit_waves, least_squares,
    waves_kr_errors, DecayingFit,
};
use super::scatter::CorrelatedError;
use realfft::num_complex::Complex64 as C;

/// One gauge of a row: its distance from the body and its complex amplitude a - i b at
/// the analysed frequency ([`super::reflection::complex_amplitude`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RowGauge {
    pub distance: f64,
    pub amplitude: C,
}

/// The two free waves fitted to the gauges at d >= `d_min`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FreeFit {
    pub d_min: f64,
    pub gauges: usize,
    /// K_r = |R| / |I| and the residual over sum |Z|^2, at linear theory's k.
    pub kr_linear: f64,
    pub residual_linear: f64,
    /// The same at the k of least residual ([`fit_wavenumber`]), and that k over the
    /// linear one (NaN where no k of the range is well conditioned).
    pub kr_fitted: f64,
    pub k_over_linear: f64,
    pub residual_fitted: f64,
    /// The standard error of `kr_fitted` from the scatter about that fit
    /// ([`kr_standard_error`]; NaN with three gauges, or where k is not fitted).
    pub kr_fitted_se: f64,
    /// That error with the scatter's correlation along the row taken in
    /// ([`super::scatter`]), and the correlation read.
    pub kr_fitted_correlated: CorrelatedError,
}

/// The free pair at the fitted k with the bound harmonic beside it, fitted to the
/// gauges at d >= `d_min`, and the bound harmonic alone.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundFit {
    pub d_min: f64,
    pub gauges: usize,
    pub k_over_linear: f64,
    /// |I|, |R| and |B| of the three-wave fit, and its residual over sum |Z|^2.
    pub incident: f64,
    pub reflected: f64,
    pub bound: f64,
    pub residual: f64,
    /// |B| of the bound harmonic fitted alone, and its residual over sum |Z|^2.
    pub bound_alone: f64,
    pub residual_alone: f64,
}

/// The two free waves with a decay rate in space fitted to the gauges at d >= `d_min`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DampedFit {
    pub d_min: f64,
    pub gauges: usize,
    /// The wavenumber of least residual over linear theory's.
    pub k_over_linear: f64,
    /// The amplitude's decay rate per unit length, alpha.
    pub decay: f64,
    /// The standard error of `decay` ([`super::reflection::damped_covariance`];
    /// NaN with four gauges, which leave too little).
    pub decay_se: f64,
    /// That error with the scatter's correlation along the row taken in (the
    /// correlation of `kr_nearest_correlated`).
    pub decay_correlated: CorrelatedError,
    /// K_r = |R/I| e^{2 alpha x} at the nearest and at the farthest gauge used.
    pub kr_nearest: f64,
    pub kr_farthest: f64,
    /// The standard error of `kr_nearest` from the scatter about the fit
    /// ([`super::reflection::damped_covariance`]; NaN with four gauges, which leave
    /// too little).
    pub kr_nearest_se: f64,
    /// That error with the scatter's correlation along the row taken in.
    pub kr_nearest_correlated: CorrelatedError,
    /// |I| at the nearest gauge, and the residual over sum |Z|^2.
    pub incident: f64,
    pub residual: f64,
}

/// A row's fits for each nearest distance.
#[derive(Debug, Clone, PartialEq)]
pub struct RowFits {
    /// The gauges, nearest the body first.
    pub gauges: Vec<RowGauge>,
    /// One fit per d_min with at least three gauges beyond it.
    pub free: Vec<FreeFit>,
    /// One damped fit per d_min with at least four gauges beyond it.
    pub damped: Vec<DampedFit>,
    /// With a bound wavenumber: one fit per d_min with at least four gauges beyond it.
    pub with_bound: Vec<BoundFit>,
}

/// The gauges from index `first` on: x from the first of them, Z, and sum |Z|^2.
fn beyond(gauges: &[RowGauge], first: usize) -> (Vec<f64>, Vec<C>, f64) {
    let used = &gauges[first..];
    let x = used.iter().map(|g| g.distance - used[0].distance).collect();
    let z: Vec<C> = used.iter().map(|g| g.amplitude).collect();
    let energy = z.iter().map(|v| v.norm_sqr()).sum();
    (x, z, energy)
}

/// The fits of a row of gauges (any order; sorted here by distance) at a frequency of
/// linear wavenumber `k_lin`, and with the bound harmonic's wavenumber `k_bound` also
/// the three-wave fits.
pub fn fit_row(mut gauges: Vec<RowGauge>, k_lin: f64, k_bound: Option<f64>) -> RowFits {
    gauges.sort_by(|a, b| a.distance.total_cmp(&b.distance));
    let free = (0..gauges.len().saturating_sub(2))
        .map(|first| {
            let (x, z, energy) = beyond(&gauges, first);
            let (i, r, res) = least_squares(&x, &z, k_lin);
            let fitted = fit_wavenumber(&x, &z, k_lin).map(|k| (k, least_squares(&x, &z, k)));
            let (k, (fi, fr, fres)) =
                fitted.unwrap_or((f64::NAN, (C::default(), C::default(), f64::NAN)));
            let (se, correlated) = waves_kr_errors(&x, &z, k, (fi, fr, fres), 5);
            FreeFit {
                d_min: gauges[first].distance,
                gauges: z.len(),
                kr_linear: r.norm() / i.norm(),
                residual_linear: res / energy,
                kr_fitted: fr.norm() / fi.norm(),
                k_over_linear: k / k_lin,
                residual_fitted: fres / energy,
                kr_fitted_se: se,
                kr_fitted_correlated: correlated,
            }
        })
        .collect();
    let with_bound = k_bound.map_or_else(Vec::new, |kb| {
        (0..gauges.len().saturating_sub(3))
            .map(|first| bound_fit(&gauges, first, k_lin, kb))
            .collect()
    });
    let damped = (0..gauges.len().saturating_sub(3))
        .map(|first| damped_fit(&gauges, first, k_lin))
        .collect();
    RowFits {
        gauges,
        free,
        damped,
        with_bound,
    }
}

/// The damped fit over the gauges from index `first` on.
fn damped_fit(gauges: &[RowGauge], first: usize, k_lin: f64) -> DampedFit {
    let (x, z, energy) = beyond(gauges, first);
    let fit = fit_decaying_waves(&x, &z, k_lin).unwrap_or(DecayingFit::UNFITTED);
    let far = x.last().copied().unwrap_or(0.0);
    let kr_nearest = fit.kr();
    DampedFit {
        d_min: gauges[first].distance,
        gauges: z.len(),
        k_over_linear: fit.k / k_lin,
        decay: fit.alpha,
        decay_se: fit.alpha_se,
        decay_correlated: fit.alpha_correlated,
        kr_nearest,
        kr_farthest: kr_nearest * (2.0 * fit.alpha * far).exp(),
        kr_nearest_se: fit.kr_se,
        kr_nearest_correlated: fit.correlated,
        incident: fit.incident.norm(),
        residual: fit.residual / energy,
    }
}

/// The three-wave and the bound-alone fits over the gauges from index `first` on.
fn bound_fit(gauges: &[RowGauge], first: usize, k_lin: f64, kb: f64) -> BoundFit {
    let (x, z, energy) = beyond(gauges, first);
    let k = fit_wavenumber_beside(&x, &z, k_lin, &[kb]).unwrap_or(f64::NAN);
    let nan = (vec![C::new(f64::NAN, 0.0); 3], f64::NAN);
    let (three, res) = fit_waves(&x, &z, &[k, -k, kb]).unwrap_or(nan.clone());
    let (alone, res_alone) = fit_waves(&x, &z, &[kb]).unwrap_or(nan);
    BoundFit {
        d_min: gauges[first].distance,
        gauges: z.len(),
        k_over_linear: k / k_lin,
        incident: three[0].norm(),
        reflected: three[1].norm(),
        bound: three[2].norm(),
        residual: res / energy,
        bound_alone: alone[0].norm(),
        residual_alone: res_alone / energy,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Incident `ai` and reflected `ar` waves of wavenumber `k`, a local term
    /// `local` e^{-d / decay} and a bound wave `b` of wavenumber `kb`.
    #[derive(Default)]
    struct Field {
        k: f64,
        ai: f64,
        ar: f64,
        local: f64,
        decay: f64,
        b: f64,
        kb: f64,
    }

    /// The field's amplitudes at distances `d` from the body.
    fn row(d: &[f64], f: &Field) -> Vec<RowGauge> {
        let decay = if f.decay > 0.0 { f.decay } else { 1.0 };
        d.iter()
            .map(|&dm| RowGauge {
                distance: dm,
                amplitude: C::from_polar(f.ai, -f.k * dm)
                    + C::from_polar(f.ar, f.k * dm + 0.7)
                    + C::new(f.local * (-dm / decay).exp(), 0.0)
                    + C::from_polar(f.b, -f.kb * dm + 0.3),
            })
            .collect()
    }

    /// A wave of K_r = 0.1 with a decaying local term: K_r falls to 0.1 as d_min leaves
    /// the local term behind, at linear k and at the fitted k.
    #[test]
    fn the_reflection_beyond_the_near_field_is_recovered() {
        let k = std::f64::consts::TAU / 47.0;
        let d: Vec<f64> = (3..=19).map(f64::from).collect();
        let fits = fit_row(
            row(
                &d,
                &Field {
                    k,
                    ai: 0.02,
                    ar: 0.002,
                    local: 0.05,
                    decay: 1.5,
                    ..Field::default()
                },
            ),
            k,
            None,
        );
        assert_eq!(fits.free.len(), d.len() - 2);
        let near = &fits.free[0];
        assert!((near.kr_linear - 0.1).abs() > 0.01, "{near:?}");
        let far = fits.free.iter().find(|f| f.d_min == 12.0).unwrap();
        assert!((far.kr_linear - 0.1).abs() < 1e-3, "{far:?}");
        assert!((far.kr_fitted - 0.1).abs() < 1e-3, "{far:?}");
        assert!((far.k_over_linear - 1.0).abs() < 1e-3, "{far:?}");
        assert!(far.residual_fitted < 1e-6, "{far:?}");
        assert!(fits.with_bound.is_empty());
    }

    /// Waves that decay along their directions of travel: the damped fit recovers k,
    /// the decay rate and K_r at both ends, where waves of constant amplitude leave a
    /// residual and a K_r of neither end.
    #[test]
    fn the_damped_fit_recovers_waves_that_decay_in_space() {
        let k_lin = std::f64::consts::TAU / 71.3;
        let (k, alpha, kr) = (0.93 * k_lin, 0.007, 0.05);
        let d: Vec<f64> = (0..=24).map(|v| 30.0 + 5.0 * f64::from(v)).collect();
        let gauges: Vec<RowGauge> = d
            .iter()
            .map(|&dm| {
                let x = dm - d[0];
                RowGauge {
                    distance: dm,
                    amplitude: C::from_polar(0.02 * (-alpha * x).exp(), -k * x)
                        + C::from_polar(0.02 * kr * (alpha * x).exp(), k * x + 0.4),
                }
            })
            .collect();
        let fits = fit_row(gauges, k_lin, None);
        assert_eq!(fits.damped.len(), d.len() - 3);
        let f = &fits.damped[0];
        assert!((f.k_over_linear - 0.93).abs() < 1e-6, "{f:?}");
        assert!((f.decay - alpha).abs() < 1e-7, "{f:?}");
        assert!((f.kr_nearest - kr).abs() < 1e-6, "{f:?}");
        let far = kr * (2.0 * alpha * (d[d.len() - 1] - d[0])).exp();
        assert!((f.kr_farthest - far).abs() < 1e-5, "{f:?}");
        assert!(
            (f.incident - 0.02).abs() < 1e-8 && f.residual < 1e-10,
            "{f:?}"
        );
        let free = &fits.free[0];
        assert!(free.residual_fitted > 0.01, "{free:?}");
        // without decay the damped fit is the free fit at the fitted k
        let still: Vec<RowGauge> = d
            .iter()
            .map(|&dm| RowGauge {
                distance: dm,
                amplitude: C::from_polar(0.02, -k * dm) + C::from_polar(0.002, k * dm),
            })
            .collect();
        let fits = fit_row(still, k_lin, None);
        let (f, free) = (&fits.damped[0], &fits.free[0]);
        assert!(f.decay < 1e-7 && (f.kr_nearest - 0.1).abs() < 1e-6, "{f:?}");
        assert!((free.kr_fitted - 0.1).abs() < 1e-6, "{free:?}");
    }

    /// Free waves of k' = 0.9 k read as reflection at linear k, not at the fitted k.
    #[test]
    fn the_fitted_wavenumber_takes_a_wave_off_linear_theory() {
        let k = std::f64::consts::TAU / 12.0;
        let d: Vec<f64> = (4..=23).map(|v| 0.5 * f64::from(v)).collect();
        let fits = fit_row(
            row(
                &d,
                &Field {
                    k: 0.9 * k,
                    ai: 0.02,
                    ..Field::default()
                },
            ),
            k,
            None,
        );
        let f = &fits.free[0];
        assert!(f.kr_linear > 0.03, "{f:?}");
        assert!(f.kr_fitted < 1e-6, "{f:?}");
        assert!((f.k_over_linear - 0.9).abs() < 1e-6, "{f:?}");
    }

    /// Free waves at a harmonic with the bound harmonic beside them: the three-wave fit
    /// recovers all three amplitudes, the bound wave alone does not fit.
    #[test]
    fn the_bound_harmonic_is_fitted_beside_the_free_waves() {
        let k1 = std::f64::consts::TAU / 47.0;
        let (k2, kb) = (3.2 * k1, 2.0 * k1);
        let d: Vec<f64> = (3..=19).map(f64::from).collect();
        let fits = fit_row(
            row(
                &d,
                &Field {
                    k: k2,
                    ai: 0.004,
                    ar: 0.0008,
                    b: 0.003,
                    kb,
                    ..Field::default()
                },
            ),
            k2,
            Some(kb),
        );
        assert_eq!(fits.with_bound.len(), d.len() - 3);
        let b = &fits.with_bound[0];
        assert!((b.incident - 0.004).abs() < 1e-9, "{b:?}");
        assert!((b.reflected - 0.0008).abs() < 1e-9, "{b:?}");
        assert!((b.bound - 0.003).abs() < 1e-9, "{b:?}");
        assert!((b.k_over_linear - 1.0).abs() < 1e-6, "{b:?}");
        assert!(b.residual < 1e-12 && b.residual_alone > 0.1, "{b:?}");
    }

    /// `fit_waves` with the pair k, -k is `least_squares`; with a repeated wavenumber it
    /// is singular.
    #[test]
    fn fit_waves_agrees_with_the_closed_form_and_refuses_a_singular_set() {
        let x = [0.0, 1.3, 2.9, 4.0];
        let z = [
            C::new(0.3, -0.1),
            C::new(-0.2, 0.25),
            C::new(0.05, 0.3),
            C::new(0.1, -0.2),
        ];
        let k = 0.8;
        let (i, r, res) = least_squares(&x, &z, k);
        let (c, res_n) = fit_waves(&x, &z, &[k, -k]).unwrap();
        assert!((c[0] - i).norm() < 1e-12 && (c[1] - r).norm() < 1e-12);
        assert!((res - res_n).abs() < 1e-12);
        assert!(fit_waves(&x, &z, &[k, k]).is_none());
    }
}

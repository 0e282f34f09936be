//! The gauges' scatter about the fitted waves, correlated from gauge to gauge along a row.
//!
//! The standard errors of [`super::reflection`] take the scatter of the gauge amplitudes
//! about the fitted waves as independent from gauge to gauge. Along a row whose gauges
//! stand a small part of a wavelength apart, what the two free waves leave (the body's
//! near field, short waves of the liquid's own, a bound harmonic) varies smoothly from
//! one gauge to the next, so neighbouring gauges scatter alike and the independent error
//! is too small. Here the scatter is modelled as an AR(1) sequence along the row: the
//! scatter eps of gauges m and l correlates as rho^|m - l|, E[eps eps^H] = sigma^2 S(rho).
//!
//! - **The correlation** ([`scatter_correlation`]): the residuals of a least squares
//!   fit correlate less than the scatter does (the fit takes up its smooth part), and
//!   the more so the more the fit moves: the amplitudes, and a fitted wavenumber or
//!   decay rate too. In real form (each gauge's real and imaginary parts, each
//!   scattering as sigma^2 / 2 S, apart from each other) the residuals are e = P eps to
//!   first order, P = 1 - J (J^T J)^-1 J^T the projection off the columns J along which
//!   the fitted model moves with each real parameter. So rho is the value at which the
//!   residuals' expected neighbour ratio E[sum_m Re(e_m conj e_{m+1})] / E[sum_m |e_m|^2]
//!   = tr(P N P S) / tr(P S) (N the neighbour pairs, 1/2 at (m, m+1) and (m+1, m) in each
//!   part) equals their own.
//! - **The widened error** ([`correlated_kr_error`]): the fitted parameters then
//!   scatter with covariance (sigma^2 / 2) G^-1 W G^-1 (G = J^T J, W = J^T S J in real
//!   form), sigma^2 estimated from E sum |e|^2 = (sigma^2 / 2) tr(P S) in real form, and
//!   K_r's variance is its gradient's quadratic form in that covariance
//!   ([`super::reflection::FitCovariance`]); at rho = 0 it is the independent
//!   error.
//!
//! The correlation is read no lower than 0 (scatter that alternates from gauge to gauge
//! would narrow the error below the independent one), and no higher than
//! [`MAX_CORRELATION`]; a row of fewer than
//! [`MIN_GAUGES`] gauges cannot tell it and keeps the independent error.

use super::reflection::{real_gram, real_inverse, FitCovariance};
use realfft::num_complex::Complex64 as C;

/// The fewest gauges from which the correlation is read.
pub const MIN_GAUGES: usize = 6;

/// The largest correlation read: towards 1 the factor grows without bound while the
/// residuals hardly tell one rho from another.
pub const MAX_CORRELATION: f64 = 0.95;

/// The error of K_r with the scatter's correlation along the row taken in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CorrelatedError {
    /// The fitted AR(1) correlation of neighbouring gauges' scatter (NaN where a row is
    /// too short to read it).
    pub correlation: f64,
    /// The error of K_r for scatter of that correlation (the independent error where
    /// the correlation is not read).
    pub se: f64,
}

impl CorrelatedError {
    /// What a fit that was not made gives: both NaN.
    pub const UNREAD: Self = Self {
        correlation: f64::NAN,
        se: f64::NAN,
    };
}

/// sum_d c_d rho^d.
fn at_correlation(c: &[f64], rho: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, v| acc * rho + v)
}

/// The real projection P = 1 - J (J^T J)^-1 J^T (2n x 2n, the real parts of the n gauges
/// first, then their imaginary parts) off the `fitted` columns, each the complex change
/// of the model at the n gauges along one real parameter; None where J^T J is singular.
fn real_projection(fitted: &[Vec<C>]) -> Option<Vec<Vec<f64>>> {
    let n = fitted.first()?.len();
    let part = |c: &[C], row: usize| if row < n { c[row].re } else { c[row - n].im };
    let inverse = real_inverse(&real_gram(fitted, |m, l| if m == l { 1.0 } else { 0.0 }))?;
    // G^-1 J^T, one row per parameter
    let pseudo_inverse: Vec<Vec<f64>> = inverse
        .iter()
        .map(|row| {
            (0..2 * n)
                .map(|m| row.iter().zip(fitted).map(|(g, c)| g * part(c, m)).sum())
                .collect()
        })
        .collect();
    Some(
        (0..2 * n)
            .map(|a| {
                (0..2 * n)
                    .map(|b| {
                        let hat: f64 = (0..fitted.len())
                            .map(|j| part(&fitted[j], a) * pseudo_inverse[j][b])
                            .sum();
                        if a == b {
                            1.0 - hat
                        } else {
                            -hat
                        }
                    })
                    .collect()
            })
            .collect(),
    )
}

/// sum_ab S~_ab M_ba of a real 2n x 2n matrix `m` (the two parts as in
/// [`real_projection`]), as coefficients c_d of rho^d: S~ holds S = rho^|m - l| in each
/// part and nothing between them.
fn real_by_lag(m: &[Vec<f64>]) -> Vec<f64> {
    let n = m.len() / 2;
    let mut c = vec![0.0; n];
    for part in [0, n] {
        for j in 0..n {
            for k in 0..n {
                c[j.abs_diff(k)] += m[part + k][part + j];
            }
        }
    }
    c
}

/// The rho in [0, [`MAX_CORRELATION`]] at which `expected`(rho), increasing, is `seen`.
fn matching_correlation(seen: f64, expected: impl Fn(f64) -> f64) -> f64 {
    let (mut lo, mut hi) = (0.0, MAX_CORRELATION);
    if seen <= expected(lo) {
        return lo;
    }
    if seen >= expected(hi) {
        return hi;
    }
    for _ in 0..50 {
        let mid = 0.5 * (lo + hi);
        if expected(mid) < seen {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// The AR(1) correlation of the scatter along a row of gauges, in their order along it,
/// from the `residuals` of a fit that moved along the `fitted` columns, each the complex
/// change of the model at the gauges along one real parameter (module comment): for
/// waves `a` and `b` of fixed wavenumber [`amplitude_columns`]`(a, b)`, with a fitted k
/// or decay rate their columns too. NaN with fewer than [`MIN_GAUGES`] gauges, a
/// singular fit or residuals that are not finite.
pub fn scatter_correlation(fitted: &[Vec<C>], residuals: &[C]) -> f64 {
    let n = residuals.len();
    let energy: f64 = residuals.iter().map(|e| e.norm_sqr()).sum();
    if n < MIN_GAUGES || !energy.is_finite() || fitted.iter().any(|c| c.len() != n) {
        return f64::NAN;
    }
    let Some(p) = real_projection(fitted) else {
        return f64::NAN;
    };
    if energy <= 0.0 {
        return 0.0;
    }
    let seen = residuals
        .windows(2)
        .map(|w| (w[0] * w[1].conj()).re)
        .sum::<f64>()
        / energy;
    // P N P, N = 1/2 at (m, m+1) and (m+1, m) in each part
    let neighbours_of = |a: usize, b: usize| -> f64 {
        [0, n]
            .iter()
            .flat_map(|&part| (0..n - 1).map(move |m| part + m))
            .map(|c| 0.5 * (p[a][c] * p[c + 1][b] + p[a][c + 1] * p[c][b]))
            .sum()
    };
    let pnp: Vec<Vec<f64>> = (0..2 * n)
        .map(|a| (0..2 * n).map(|b| neighbours_of(a, b)).collect())
        .collect();
    let (neighbours, trace) = (real_by_lag(&pnp), real_by_lag(&p));
    matching_correlation(seen, |rho| {
        at_correlation(&neighbours, rho) / at_correlation(&trace, rho)
    })
}

/// The columns along which waves `a` and `b` of fixed wavenumber move with the real and
/// imaginary parts of their amplitudes: a, i a, b, i b.
pub fn amplitude_columns(a: &[C], b: &[C]) -> Vec<Vec<C>> {
    let times_i = |v: &[C]| v.iter().map(|e| C::i() * e).collect::<Vec<C>>();
    vec![a.to_vec(), times_i(a), b.to_vec(), times_i(b)]
}

/// The scatter's correlation read from the residuals of the fit Z = `i` a + `r` b to the
/// amplitudes `z` of a row's gauges in their order along it, which moved along the
/// `fitted` columns (the [`super::reflection::wave_jacobian`] of the fit, or
/// [`amplitude_columns`]`(a, b)` for fixed waves) ([`scatter_correlation`]; NaN where
/// the row is too short to read it), and the fit's covariance at that rho (at 0, the
/// independent one, where it is not read).
pub fn correlated_covariance(
    (a, b): (&[C], &[C]),
    (i, r): (C, C),
    z: &[C],
    fitted: &[Vec<C>],
) -> (f64, Option<FitCovariance>) {
    let residuals: Vec<C> = (0..z.len()).map(|m| z[m] - i * a[m] - r * b[m]).collect();
    let residual: f64 = residuals.iter().map(|e| e.norm_sqr()).sum();
    let correlation = scatter_correlation(fitted, &residuals);
    let rho = if correlation.is_finite() {
        correlation
    } else {
        0.0
    };
    (correlation, FitCovariance::new(fitted, residual, rho))
}

/// The error of K_r from the fit of [`correlated_covariance`], with the correlation
/// read: [`FitCovariance::kr_standard_error`] at that rho, or at 0 (the independent
/// error) where the row is too short to read it.
pub fn correlated_kr_error(
    (a, b): (&[C], &[C]),
    (i, r): (C, C),
    z: &[C],
    fitted: &[Vec<C>],
) -> CorrelatedError {
    let (correlation, covariance) = correlated_covariance((a, b), (i, r), z, fitted);
    CorrelatedError {
        correlation,
        se: covariance.map_or(f64::NAN, |c| c.kr_standard_error(i, r)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::complex_noise;
    use crate::analysis::reflection::{kr_error, kr_standard_error, least_squares};
    use approx::assert_relative_eq;
    use std::f64::consts::TAU;

    /// Over 2000 rows of `n` gauges `dx` apart (a wavelength of 71.3, K_r 0.1) with
    /// scatter correlated as `rho`^|m - l| (8 % of the incident amplitude), fitted at the
    /// true k: the spread of K_r, the mean independent and correlated errors, and the
    /// mean correlation read.
    fn rows_of_correlated_scatter(n: usize, dx: f64, rho: f64) -> [f64; 4] {
        let k = TAU / 71.3;
        let x: Vec<f64> = (0..n).map(|m| dx * m as f64).collect();
        let a: Vec<C> = x.iter().map(|&xm| C::from_polar(1.0, -k * xm)).collect();
        let b: Vec<C> = a.iter().map(|v| v.conj()).collect();
        let (i0, r0) = (C::from_polar(0.017, 0.4), C::from_polar(0.0017, -2.0));
        let v = (0.08f64 * 0.017).powi(2);
        let mut seed = 3 + n as u64;
        let (mut kr, mut sums) = (Vec::new(), [0.0; 3]);
        for _ in 0..2000 {
            let mut eps = complex_noise(&mut seed, v);
            let z: Vec<C> = (0..n)
                .map(|m| {
                    if m > 0 {
                        eps = rho * eps + (1.0 - rho * rho).sqrt() * complex_noise(&mut seed, v);
                    }
                    i0 * a[m] + r0 * b[m] + eps
                })
                .collect();
            let (i, r, res) = least_squares(&x, &z, k);
            let independent = kr_standard_error(&x, k, i, r, res, 4);
            let fitted = amplitude_columns(&a, &b);
            let widened = correlated_kr_error((&a, &b), (i, r), &z, &fitted);
            kr.push(r.norm() / i.norm());
            for (s, e) in sums
                .iter_mut()
                .zip([independent, widened.se, widened.correlation])
            {
                *s += e;
            }
        }
        let draws = kr.len() as f64;
        let mean = kr.iter().sum::<f64>() / draws;
        let spread = (kr.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (draws - 1.0)).sqrt();
        [spread, sums[0] / draws, sums[1] / draws, sums[2] / draws]
    }

    /// Scatter correlated at 0.5 from gauge to gauge along a dense row (49 gauges 0.75
    /// apart): the independent error is 0.6 of K_r's spread, the correlated one the
    /// spread to 6 %, with the correlation read to 0.05. Along a row of 12 over half a
    /// wavelength it is the spread to 15 % (above it: the correlation is read no lower
    /// than 0, where 12 residuals scatter widely).
    #[test]
    fn the_correlated_error_is_the_spread_of_kr_over_rows_of_correlated_scatter() {
        let [spread, independent, widened, rho] = rows_of_correlated_scatter(49, 0.75, 0.5);
        assert!(independent < 0.65 * spread, "{independent} {spread}");
        assert_relative_eq!(widened, spread, max_relative = 0.06);
        assert!((rho - 0.5).abs() < 0.05, "{rho}");
        let [spread, independent, widened, _] = rows_of_correlated_scatter(12, 3.24, 0.5);
        assert!(independent < 0.65 * spread, "{independent} {spread}");
        assert_relative_eq!(widened, spread, max_relative = 0.15);
    }

    /// Independent scatter along the dense row: the correlated error stays the spread to
    /// 6 %, read above 0 only by the residuals' own chance correlation.
    #[test]
    fn the_correlated_error_of_independent_scatter_is_the_independent_one() {
        let [spread, independent, widened, rho] = rows_of_correlated_scatter(49, 0.75, 0.0);
        assert_relative_eq!(independent, spread, max_relative = 0.05);
        assert_relative_eq!(widened, spread, max_relative = 0.06);
        assert!(rho < 0.08, "{rho}");
    }

    /// The error at rho = 0 is the independent one exactly and grows with rho; a row of
    /// fewer than six gauges keeps the independent error and reads no correlation.
    #[test]
    fn no_correlation_leaves_the_error_as_it_is() {
        let k = TAU / 47.0;
        let a: Vec<C> = (0..9)
            .map(|m| C::from_polar(1.0, -k * 2.1 * m as f64))
            .collect();
        let b: Vec<C> = a.iter().map(|v| v.conj()).collect();
        let (i, r) = (C::from_polar(0.02, 0.1), C::from_polar(0.001, 1.3));
        let x: Vec<f64> = (0..9).map(|m| 2.1 * m as f64).collect();
        let fitted = amplitude_columns(&a, &b);
        let independent = kr_standard_error(&x, k, i, r, 1e-6, 4);
        assert_relative_eq!(
            kr_error(&fitted, (i, r), 1e-6, 0.0),
            independent,
            max_relative = 1e-12
        );
        assert!(kr_error(&fitted, (i, r), 1e-6, 0.6) > 1.2 * independent);
        let z: Vec<C> = a.iter().map(|v| i * v + C::new(1e-4, 0.0)).collect();
        let short_fit = amplitude_columns(&a[..5], &b[..5]);
        let short = correlated_kr_error((&a[..5], &b[..5]), (i, r), &z[..5], &short_fit);
        let residual: f64 = (0..5)
            .map(|m| (z[m] - i * a[m] - r * b[m]).norm_sqr())
            .sum();
        assert!(short.correlation.is_nan());
        assert_relative_eq!(
            short.se,
            kr_standard_error(&x[..5], k, i, r, residual, 4),
            max_relative = 1e-9
        );
        // a fit that was not made reads no correlation
        let nan = C::new(f64::NAN, 0.0);
        assert!(correlated_kr_error((&a, &b), (nan, nan), &z, &fitted)
            .correlation
            .is_nan());
    }
}

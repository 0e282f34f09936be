//! Post-processing of time series sampled at uneven times (the solver's time step varies).
//!
//! Every signal is a pair of slices `t`, `y` of the same length with `t` strictly
//! increasing. Integrals treat the signal as the piecewise-linear interpolant of its
//! samples (trapezoid rule), so no uniform spacing is assumed anywhere. To analyse part of
//! a record, slice it with [`window`]:
//!
//! ```text
//! let r = window(&t, 10.0, 40.0);
//! let m = time_mean(&t[r.clone()], &y[r]);
//! ```
//!
//! All functions panic if `t` and `y` differ in length (a programming error); degenerate
//! inputs (no samples, zero duration) give `NaN` or an empty result as documented.

pub mod gauge_row;
pub mod reflection;
pub mod scatter;
pub mod waves;

use std::f64::consts::PI;
use std::ops::Range;

use realfft::RealFftPlanner;

/// Index range of the samples with `t0 <= t[i] <= t1` (`t` sorted increasing).
/// An empty range (located where `t0` would be inserted) if no sample qualifies.
pub fn window(t: &[f64], t0: f64, t1: f64) -> Range<usize> {
    let start = t.partition_point(|&ti| ti < t0);
    let end = t.partition_point(|&ti| ti <= t1).max(start);
    start..end
}

fn check_len(t: &[f64], y: &[f64]) {
    assert_eq!(t.len(), y.len(), "time and value slices differ in length");
}

/// Trapezoidal integral of `f(y)` over the samples' span.
fn trapz_by(t: &[f64], y: &[f64], f: impl Fn(f64) -> f64) -> f64 {
    t.windows(2)
        .zip(y.windows(2))
        .map(|(tw, yw)| 0.5 * (tw[1] - tw[0]) * (f(yw[0]) + f(yw[1])))
        .sum()
}

/// Duration of the record, `t[last] - t[0]` (0 for fewer than two samples).
fn span(t: &[f64]) -> f64 {
    match (t.first(), t.last()) {
        (Some(a), Some(b)) => b - a,
        _ => 0.0,
    }
}

/// Time-weighted mean of `f(y)`: trapezoidal integral divided by the duration.
/// A single sample gives `f(y[0])`; no samples give `NaN`.
fn time_mean_by(t: &[f64], y: &[f64], f: impl Fn(f64) -> f64) -> f64 {
    check_len(t, y);
    match y.len() {
        0 => f64::NAN,
        1 => f(y[0]),
        _ => {
            let d = span(t);
            if d > 0.0 {
                trapz_by(t, y, f) / d
            } else {
                f64::NAN
            }
        }
    }
}

/// Time mean: trapezoidal integral of `y` over the samples' span divided by the span.
/// Unlike the arithmetic mean this is not biased towards stretches with small time steps.
/// One sample gives `y[0]`; no samples give `NaN`.
pub fn time_mean(t: &[f64], y: &[f64]) -> f64 {
    time_mean_by(t, y, |v| v)
}

/// Root mean square **about zero**: `sqrt(time_mean(y^2))` (trapezoid rule on `y^2`).
/// For the fluctuation about the mean use [`time_std`].
pub fn time_rms(t: &[f64], y: &[f64]) -> f64 {
    time_mean_by(t, y, |v| v * v).sqrt()
}

/// Standard deviation in time: the rms **about the time mean** `m = time_mean(t, y)`,
/// `sqrt(time_mean((y - m)^2))`.
pub fn time_std(t: &[f64], y: &[f64]) -> f64 {
    let m = time_mean(t, y);
    time_mean_by(t, y, |v| (v - m) * (v - m)).sqrt()
}

/// `sin(x)/x`, accurate near 0.
fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-2 {
        let x2 = x * x;
        1.0 - x2 / 6.0 * (1.0 - x2 / 20.0)
    } else {
        x.sin() / x
    }
}

/// `(sin x - x cos x) / x^2`, accurate near 0.
fn sinc_moment(x: f64) -> f64 {
    if x.abs() < 1e-2 {
        let x2 = x * x;
        x / 3.0 * (1.0 - x2 / 10.0 * (1.0 - x2 / 28.0))
    } else {
        (x.sin() - x * x.cos()) / (x * x)
    }
}

/// `(∫ y cos(ωt) dt, ∫ y sin(ωt) dt)` over the samples' span, integrating the
/// piecewise-linear interpolant of `y` exactly against the trigonometric factor, so the
/// result does not degrade when a period spans only a few samples.
fn trig_integrals(t: &[f64], y: &[f64], omega: f64) -> (f64, f64) {
    let (mut ic, mut is) = (0.0, 0.0);
    for (tw, yw) in t.windows(2).zip(y.windows(2)) {
        // On the segment, y = c0 + c1 s with s = t - tm, |s| <= d.
        let d = 0.5 * (tw[1] - tw[0]);
        let tm = 0.5 * (tw[0] + tw[1]);
        let c0 = 0.5 * (yw[0] + yw[1]);
        let c1 = if d > 0.0 {
            (yw[1] - yw[0]) / (2.0 * d)
        } else {
            0.0
        };
        let x = omega * d;
        // ∫ (c0 + c1 s) e^{iω(tm+s)} ds = e^{iω tm} 2d (c0 sinc x + i d c1 g(x)).
        let re = 2.0 * d * c0 * sinc(x);
        let im = 2.0 * d * d * c1 * sinc_moment(x);
        let (s, c) = (omega * tm).sin_cos();
        ic += re * c - im * s;
        is += re * s + im * c;
    }
    (ic, is)
}

/// First Fourier harmonic `(a1, b1)` of `y ≈ a0 + a1 cos(ωt) + b1 sin(ωt) + ...`:
/// `a1 = (2/Tw) ∫ y cos(ωt) dt`, `b1 = (2/Tw) ∫ y sin(ωt) dt` over the samples' span
/// `Tw = t[last] - t[0]`. The phase refers to absolute time `t` (not to `t[0]`).
///
/// The piecewise-linear interpolant of the samples is integrated exactly against
/// `cos`/`sin`, so coarse sampling only costs the interpolation error. The projection is
/// exact (no leakage of `a0` or other harmonics) only when `Tw` is a whole number of
/// periods `2π/ω`. Fewer than two samples or zero span give `(NaN, NaN)`.
pub fn first_harmonic(t: &[f64], y: &[f64], omega: f64) -> (f64, f64) {
    check_len(t, y);
    let tw = span(t);
    if t.len() < 2 || tw <= 0.0 {
        return (f64::NAN, f64::NAN);
    }
    let (ic, is) = trig_integrals(t, y, omega);
    (2.0 * ic / tw, 2.0 * is / tw)
}

/// Drag and inertia coefficients of the Morison equation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Morison {
    /// Drag coefficient `C_d`.
    pub cd: f64,
    /// Inertia coefficient `C_i` (= 1 + added-mass coefficient for a fixed body in an
    /// oscillating stream).
    pub ci: f64,
}

/// Morison coefficients of a cylinder in a planar oscillatory flow, by first-harmonic
/// (Fourier) projection.
///
/// Non-dimensional units: diameter `D = 1`, velocity amplitude `U = 1`, density `ρ = 1`,
/// time in `D/U`, so the period is `KC` (Keulegan–Carpenter number) and the cylinder's
/// velocity relative to the fluid is `u_c(t) = -cos φ`, `φ = 2π t/KC`. `c_inline` is the
/// in-line force coefficient `C(t) = F_x / (½ ρ U² D)`, modelled as
///
/// `C = cd cos φ |cos φ| − ci (π²/KC) sin φ`.
///
/// Since the first harmonic of `cos φ |cos φ|` is `8/(3π) cos φ`, projecting
/// `C ≈ a1 cos φ + b1 sin φ` ([`first_harmonic`] with `ω = 2π/KC`) gives
/// `cd = 3π a1 / 8` and `ci = −b1 KC / π²`. The samples should span a whole number of
/// periods (use [`window`] on multiples of `KC`), otherwise the projection leaks.
pub fn morison_coefficients(t: &[f64], c_inline: &[f64], kc: f64) -> Morison {
    let (a1, b1) = first_harmonic(t, c_inline, 2.0 * PI / kc);
    Morison::from_first_harmonic(a1, b1, kc)
}

/// Morison coefficients by least squares in time: the `cd`, `ci` that minimise
/// `∫ (C − cd cos φ |cos φ| + ci (π²/KC) sin φ)² dt` over the samples' span (same
/// units and model as [`morison_coefficients`]; the integrals by the trapezoidal rule
/// on the samples). Unlike the first-harmonic projection, this fit also weighs the
/// odd harmonics that `cos φ |cos φ|` carries, so the two give different `cd` for a
/// force that is not exactly of Morison's form (for `C = cos φ`: `32/(9π)` against
/// `3π/8`). Some studies report one, some the other. Fewer than two samples, zero span
/// or a singular fit give NaN.
pub fn morison_least_squares(t: &[f64], c_inline: &[f64], kc: f64) -> Morison {
    check_len(t, c_inline);
    let n = t.len();
    // trapezoidal weights: half the spans on either side of each sample
    let rows = (0..n).map(|k| {
        let left = if k > 0 { t[k] - t[k - 1] } else { 0.0 };
        let right = if k + 1 < n { t[k + 1] - t[k] } else { 0.0 };
        (0.5 * (left + right), morison_basis(t[k], kc), c_inline[k])
    });
    match least_squares(rows) {
        Some([cd, ci]) if n >= 2 => Morison { cd, ci },
        _ => Morison {
            cd: f64::NAN,
            ci: f64::NAN,
        },
    }
}

/// The two basis functions of Morison's model at time t, (cos φ |cos φ|, −(π²/KC) sin φ)
/// with φ = 2π t/KC, so that C = cd b0 + ci b1.
fn morison_basis(t: f64, kc: f64) -> [f64; 2] {
    let (s, c) = (2.0 * PI * t / kc).sin_cos();
    [c * c.abs(), -(PI * PI / kc) * s]
}

/// Weighted linear least squares: the coefficients x minimising sum w (x . p - y)^2
/// over the rows (w, p, y), by Gaussian elimination with partial pivoting on the normal
/// equations; None if they are singular (or not finite).
fn least_squares<const N: usize>(
    rows: impl IntoIterator<Item = (f64, [f64; N], f64)>,
) -> Option<[f64; N]> {
    let mut m = [[0.0; N]; N];
    let mut r = [0.0; N];
    for (w, p, y) in rows {
        for i in 0..N {
            for j in 0..N {
                m[i][j] += w * p[i] * p[j];
            }
            r[i] += w * p[i] * y;
        }
    }
    let scale = m.iter().flatten().fold(0.0_f64, |a, v| a.max(v.abs()));
    for col in 0..N {
        let pivot = (col..N).max_by(|&a, &b| m[a][col].abs().total_cmp(&m[b][col].abs()))?;
        // a NaN pivot (NaN samples) counts as singular
        let regular = m[pivot][col].abs() > 1e-12 * scale;
        if !regular {
            return None;
        }
        m.swap(col, pivot);
        r.swap(col, pivot);
        let (pivot_row, pivot_r) = (m[col], r[col]);
        for (row, (mr, rr)) in m.iter_mut().zip(r.iter_mut()).enumerate() {
            if row != col {
                let f = mr[col] / pivot_row[col];
                for (a, b) in mr.iter_mut().zip(&pivot_row).skip(col) {
                    *a -= f * b;
                }
                *rr -= f * pivot_r;
            }
        }
    }
    Some(std::array::from_fn(|i| r[i] / m[i][i]))
}

/// The three Morison fits of one in-line force record: first harmonics
/// ([`morison_coefficients`]), least squares ([`morison_least_squares`]) and
/// Morison's own method ([`morison_at_instants`]).
pub fn morison_fits(t: &[f64], c_inline: &[f64], kc: f64) -> [Morison; 3] {
    [
        morison_coefficients(t, c_inline, kc),
        morison_least_squares(t, c_inline, kc),
        morison_at_instants(t, c_inline, kc),
    ]
}

/// The three Morison fits ([`morison_fits`]) of one whole period of a record.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeriodFits {
    /// Start time of the period.
    pub start: f64,
    /// First harmonics, least squares, at the instants.
    pub fits: [Morison; 3],
}

/// How much of a period (as a fraction) the last one of a record may fall short and
/// still count as whole in [`morison_fits_per_period`].
pub(crate) const PERIOD_SHORTFALL: f64 = 0.01;

/// The whole periods `[t0 + k T, t0 + (k+1) T]` of a record sampled at `t` (`t0` its
/// first sample; a part period left at the end is dropped): each period's start and the
/// range of its samples. A period runs from its first sample at or after its start to
/// the next period's first sample, which both share, so the periods tile the record
/// with no interval counted twice.
pub fn whole_periods(t: &[f64], period: f64) -> Vec<(f64, Range<usize>)> {
    let (Some(&t0), Some(&t1)) = (t.first(), t.last()) else {
        return Vec::new();
    };
    if !(period.is_finite() && period > 0.0) {
        return Vec::new();
    }
    // a record of n periods cut at sample times falls short of n T by up to a sample
    // interval: up to 1 % of a period short still counts as a whole period
    let periods = ((t1 - t0) / period + PERIOD_SHORTFALL).floor() as usize;
    // index of the first sample at or after the start of period k (the last sample
    // for the end of a record that ends within PERIOD_SHORTFALL before it)
    let first_at = |k: usize| {
        t.partition_point(|&ti| ti < t0 + k as f64 * period)
            .min(t.len() - 1)
    };
    (0..periods)
        .map(|k| (t0 + k as f64 * period, first_at(k)..first_at(k + 1) + 1))
        .collect()
}

/// The three Morison fits of each whole period of the record ([`whole_periods`], the
/// period KC), so that the period-to-period scatter of a coefficient can be told from a
/// difference between runs. Same units and model as [`morison_coefficients`].
pub fn morison_fits_per_period(t: &[f64], c_inline: &[f64], kc: f64) -> Vec<PeriodFits> {
    check_len(t, c_inline);
    whole_periods(t, kc)
        .into_iter()
        .map(|(start, w)| PeriodFits {
            start,
            fits: morison_fits(&t[w.clone()], &c_inline[w], kc),
        })
        .collect()
}

/// Standard error of the mean over the periods of each fit's `cd` and `ci`
/// ([`mean_and_standard_error`]), in the order of [`PeriodFits::fits`]; none for fewer
/// than two periods, where the scatter from period to period is not known.
pub fn standard_error_over_periods(periods: &[PeriodFits]) -> Option<[Morison; 3]> {
    if periods.len() < 2 {
        return None;
    }
    Some(std::array::from_fn(|f| {
        let of = |get: fn(&Morison) -> f64| {
            let v: Vec<f64> = periods.iter().map(|p| get(&p.fits[f])).collect();
            mean_and_standard_error(&v).1
        };
        Morison {
            cd: of(|m| m.cd),
            ci: of(|m| m.ci),
        }
    }))
}

/// Standard error of a quantity of a record from its period-to-period scatter: the
/// standard error of the mean ([`mean_and_standard_error`]) of `quantity(t, y)` over
/// each whole period ([`whole_periods`]); NaN for fewer than two whole periods. For a
/// time mean or rms over the whole record it is how far the value may move by the noise
/// from period to period alone.
pub fn standard_error_by_period(
    t: &[f64],
    y: &[f64],
    period: f64,
    quantity: impl Fn(&[f64], &[f64]) -> f64,
) -> f64 {
    check_len(t, y);
    let v: Vec<f64> = whole_periods(t, period)
        .into_iter()
        .map(|(_, w)| quantity(&t[w.clone()], &y[w]))
        .collect();
    mean_and_standard_error(&v).1
}

/// Mean and standard error of the mean, `s/sqrt(n)` with the sample standard deviation
/// `s` (divisor `n - 1`); the error is NaN for fewer than two values.
pub fn mean_and_standard_error(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    if v.len() < 2 {
        return (mean, f64::NAN);
    }
    let var = v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// Half-width of the local fit around each instant of [`morison_at_instants`], as a
/// fraction of the period (9 degrees).
const INSTANT_HALF_WIDTH: f64 = 1.0 / 40.0;

/// Morison coefficients by Morison's own method: `cd` from the force at the instants of
/// peak velocity, where the acceleration is zero (`φ = 0, π`: `C = ±cd`), and `ci`
/// from the instants of peak acceleration, where the velocity is zero (`φ = π/2, 3π/2`:
/// `C = ∓ci π²/KC`); same units and model as [`morison_coefficients`]. The samples are
/// folded onto one period by phase (the record should span whole periods), and the
/// force at each of the four instants is the value there of a least-squares quadratic
/// in phase over the samples within `±T/40` of it, from every period: a phase average
/// that does not bias a curved force as a plain window mean would. Then
/// `cd = (C(0) - C(π))/2` and `ci = (C(3π/2) - C(π/2)) KC/(2π²)`. For a force of
/// exactly Morison's form all three fits agree; for `C = cos φ` this one gives
/// `cd = 1`. Fewer than three samples near an instant give NaN.
pub fn morison_at_instants(t: &[f64], c_inline: &[f64], kc: f64) -> Morison {
    check_len(t, c_inline);
    let half = INSTANT_HALF_WIDTH * kc;
    let mut value = [f64::NAN; 4];
    for (j, v) in value.iter_mut().enumerate() {
        let at = j as f64 * kc / 4.0;
        // offsets from the instant, folded into [-T/2, T/2)
        let near: Vec<(f64, f64)> = t
            .iter()
            .zip(c_inline)
            .map(|(&ti, &ci)| ((ti - at + 0.5 * kc).rem_euclid(kc) - 0.5 * kc, ci))
            .filter(|(s, _)| s.abs() <= half)
            .collect();
        if let Some(x) = quadratic_intercept(&near, half) {
            *v = x;
        }
    }
    Morison {
        cd: 0.5 * (value[0] - value[2]),
        ci: 0.5 * (value[3] - value[1]) * kc / (PI * PI),
    }
}

/// The value at offset 0 of the least-squares quadratic through the points (offset,
/// value), offsets scaled by `half`; None with fewer than three points or a singular
/// fit.
fn quadratic_intercept(points: &[(f64, f64)], half: f64) -> Option<f64> {
    if points.len() < 3 {
        return None;
    }
    let rows = points.iter().map(|&(s, y)| {
        let s = s / half;
        (1.0, [1.0, s, s * s], y)
    });
    least_squares(rows).map(|x| x[0])
}

impl Morison {
    /// The coefficients from the first harmonic `C ≈ a1 cos φ + b1 sin φ` of the in-line
    /// force coefficient: `cd = 3π a1 / 8`, `ci = −b1 KC / π²` (see
    /// [`morison_coefficients`]).
    pub fn from_first_harmonic(a1: f64, b1: f64, kc: f64) -> Morison {
        Morison {
            cd: 3.0 * PI * a1 / 8.0,
            ci: -b1 * kc / (PI * PI),
        }
    }
}

/// One-sided amplitude spectrum.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Spectrum {
    /// Bin frequencies divided by the reference frequency `f0`, from 0 to Nyquist.
    pub f_over_f0: Vec<f64>,
    /// Amplitude per bin, scaled so a sinusoid of amplitude `A` peaks at about `A`.
    pub amplitude: Vec<f64>,
}

/// Fewest points of the uniform grid used by [`spectrum`].
pub const SPECTRUM_MIN_POINTS: usize = 256;
/// Most points of the uniform grid used by [`spectrum`] (bounds memory and time).
pub const SPECTRUM_MAX_POINTS: usize = 1 << 22;

/// Median of the positive sample spacings (`NaN` if none).
fn median_spacing(t: &[f64]) -> f64 {
    let mut d: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    if d.is_empty() {
        return f64::NAN;
    }
    let mid = d.len() / 2;
    let (_, m, _) = d.select_nth_unstable_by(mid, f64::total_cmp);
    *m
}

/// Linear interpolation of the samples at `n` equally spaced times from `t[0]` to
/// `t[last]` inclusive. Requires `t.len() >= 2` and `n >= 2`.
fn resample_uniform(t: &[f64], y: &[f64], n: usize) -> (f64, Vec<f64>) {
    let t0 = t[0];
    let dt = span(t) / (n - 1) as f64;
    let mut out = Vec::with_capacity(n);
    let mut j = 0; // segment index: t[j] <= tau <= t[j+1]
    for i in 0..n {
        let tau = if i == n - 1 {
            t[t.len() - 1]
        } else {
            t0 + i as f64 * dt
        };
        while j + 2 < t.len() && t[j + 1] < tau {
            j += 1;
        }
        let h = t[j + 1] - t[j];
        let w = if h > 0.0 {
            ((tau - t[j]) / h).clamp(0.0, 1.0)
        } else {
            0.0
        };
        out.push(y[j] + w * (y[j + 1] - y[j]));
    }
    (dt, out)
}

/// Amplitude spectrum of an unevenly sampled signal, frequencies in units of `f0 > 0`.
///
/// 1. Resample by linear interpolation onto `N` equally spaced times spanning the record,
///    `N = span / median(Δt) + 1` clamped to
///    [[`SPECTRUM_MIN_POINTS`], [`SPECTRUM_MAX_POINTS`]].
/// 2. Remove the mean of the resampled values.
/// 3. Multiply by the Hann window `w_i = ½ (1 − cos(2π i/(N−1)))`.
/// 4. Real FFT `X_k`, `k = 0..=N/2`, at `f_k = k / (N Δt_u)`.
/// 5. Amplitude `|X_k| · 2 / Σw` (factor 1 instead of 2 at `k = 0` and at Nyquist for
///    even `N`). `Σw / N ≈ ½` is the window's coherent gain, so a sinusoid of amplitude `A`
///    centred on a bin reads `A`; between bins the Hann scalloping loss lowers it by at
///    most 15 % (1.42 dB).
///
/// Fewer than two samples or zero span give an empty spectrum.
pub fn spectrum(t: &[f64], y: &[f64], f0: f64) -> Spectrum {
    check_len(t, y);
    let duration = span(t);
    if t.len() < 2 || duration <= 0.0 {
        return Spectrum::default();
    }
    let med = median_spacing(t);
    let n_est = duration / med + 1.0;
    let n = if n_est.is_finite() {
        (n_est.round() as usize).clamp(SPECTRUM_MIN_POINTS, SPECTRUM_MAX_POINTS)
    } else {
        SPECTRUM_MIN_POINTS
    };
    let (dt, mut u) = resample_uniform(t, y, n);
    let mean = u.iter().sum::<f64>() / n as f64;
    let mut wsum = 0.0;
    for (i, v) in u.iter_mut().enumerate() {
        let w = 0.5 * (1.0 - (2.0 * PI * i as f64 / (n - 1) as f64).cos());
        wsum += w;
        *v = (*v - mean) * w;
    }

    let mut planner = RealFftPlanner::<f64>::new();
    let fft = planner.plan_fft_forward(n);
    let mut out = fft.make_output_vec();
    fft.process(&mut u, &mut out)
        .expect("buffer sizes come from the plan");

    let df = 1.0 / (n as f64 * dt);
    let last = out.len() - 1;
    let (f_over_f0, amplitude) = out
        .iter()
        .enumerate()
        .map(|(k, x)| {
            let single = k == 0 || (n % 2 == 0 && k == last);
            let scale = if single { 1.0 } else { 2.0 };
            (k as f64 * df / f0, scale * x.norm() / wsum)
        })
        .unzip();
    Spectrum {
        f_over_f0,
        amplitude,
    }
}

/// Frequency (in units of `f0`) of the largest amplitude among bins with
/// `band[0] <= f_over_f0 <= band[1]`, refined by fitting a parabola to the logarithm of the
/// amplitude at the peak bin and its two neighbours (Gaussian interpolation, close to
/// exact for the Hann window's main lobe; falls back to the linear amplitude if a
/// neighbour is zero). Not refined when the maximum sits at the edge of the search range
/// without being a local maximum. `None` if no bin qualifies or no amplitude is positive.
pub fn peak_f_over_f0(s: &Spectrum, band: [f64; 2]) -> Option<f64> {
    let n = s.f_over_f0.len().min(s.amplitude.len());
    let (k, &peak) = s.amplitude[..n]
        .iter()
        .enumerate()
        .filter(|&(i, a)| (band[0]..=band[1]).contains(&s.f_over_f0[i]) && a.is_finite())
        .max_by(|a, b| a.1.total_cmp(b.1))?;
    if peak <= 0.0 {
        return None;
    }
    let f = s.f_over_f0[k];
    if k == 0 || k + 1 >= n {
        return Some(f);
    }
    let (a, b, c) = (s.amplitude[k - 1], peak, s.amplitude[k + 1]);
    if !(a.is_finite() && c.is_finite()) || a > b || c > b {
        return Some(f);
    }
    let (a, b, c) = if a > 0.0 && c > 0.0 {
        (a.ln(), b.ln(), c.ln())
    } else {
        (a, b, c)
    };
    let denom = a - 2.0 * b + c;
    let p = if denom < 0.0 {
        (0.5 * (a - c) / denom).clamp(-0.5, 0.5)
    } else {
        0.0
    };
    let df = s.f_over_f0[k + 1] - f;
    Some(f + p * df)
}

#[cfg(test)]
/// Gaussian complex noise from a fixed seed (splitmix64 and Box-Muller), E|e|^2 = v.
pub(crate) fn complex_noise(seed: &mut u64, v: f64) -> realfft::num_complex::Complex64 {
    let mut uniform = || {
        *seed = seed.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = *seed;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    let (u1, u2) = (uniform().max(1e-300), uniform());
    realfft::num_complex::Complex64::from_polar((-v * u1.ln()).sqrt(), std::f64::consts::TAU * u2)
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // index loops read like the equations
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// Deterministic pseudo-random numbers in [0, 1) (64-bit LCG, Knuth's constants).
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// Uneven times covering exactly [t0, t1]: steps of `mean_dt` times a factor in
    /// [0.3, 1.7), with the last sample placed at `t1`.
    fn uneven_times(t0: f64, t1: f64, mean_dt: f64, seed: u64) -> Vec<f64> {
        let mut rng = Lcg(seed);
        let mut t = vec![t0];
        loop {
            let next = t[t.len() - 1] + mean_dt * (0.3 + 1.4 * rng.next());
            if next >= t1 - 0.3 * mean_dt {
                break;
            }
            t.push(next);
        }
        t.push(t1);
        t
    }

    #[test]
    fn window_selects_closed_interval() {
        let t = [0.0, 1.0, 2.0, 3.0, 4.0];
        assert_eq!(window(&t, 1.0, 3.0), 1..4);
        assert_eq!(window(&t, 0.5, 3.5), 1..4);
        assert_eq!(window(&t, -1.0, 10.0), 0..5);
        assert!(window(&t, 5.0, 6.0).is_empty());
        assert!(window(&t, 3.0, 1.0).is_empty());
    }

    #[test]
    fn mean_rms_std_of_known_signals_on_uneven_samples() {
        let w = 2.0 * PI;
        // 7 whole periods of sin, with heavily uneven spacing.
        let t = uneven_times(0.0, 7.0, 0.004, 1);
        let sin: Vec<f64> = t.iter().map(|&ti| (w * ti).sin()).collect();
        let y: Vec<f64> = sin.iter().map(|s| 3.0 + s).collect();
        assert_relative_eq!(time_mean(&t, &y), 3.0, epsilon = 1e-4);
        assert_relative_eq!(time_rms(&t, &sin), 0.5f64.sqrt(), epsilon = 1e-4);
        assert_relative_eq!(time_std(&t, &y), 0.5f64.sqrt(), epsilon = 1e-4);
        // rms is about zero, not the mean: sqrt(9 + 1/2).
        assert_relative_eq!(time_rms(&t, &y), 9.5f64.sqrt(), epsilon = 1e-4);
    }

    #[test]
    fn time_mean_is_not_the_arithmetic_mean() {
        // Dense samples where y = 0, one long step where y = 1: time mean weights by time.
        let t = [0.0, 0.1, 0.2, 0.3, 0.4, 10.0, 20.0];
        let y = [0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0];
        let exact = (0.5 * 0.1 + 19.6) / 20.0;
        assert_relative_eq!(time_mean(&t, &y), exact, epsilon = 1e-12);
    }

    #[test]
    fn degenerate_inputs() {
        assert!(time_mean(&[], &[]).is_nan());
        assert_eq!(time_mean(&[1.0], &[4.0]), 4.0);
        assert_eq!(time_rms(&[1.0], &[-2.0]), 2.0);
        let (a, b) = first_harmonic(&[1.0], &[1.0], 1.0);
        assert!(a.is_nan() && b.is_nan());
        assert!(spectrum(&[0.0], &[1.0], 1.0).f_over_f0.is_empty());
        assert_eq!(
            peak_f_over_f0(&Spectrum::default(), [0.0, f64::INFINITY]),
            None
        );
    }

    #[test]
    fn first_harmonic_recovers_coefficients() {
        let kc = 4.0;
        let w = 2.0 * PI / kc;
        let (a0, a1, b1) = (0.4, 0.7, -1.3);
        let f = |t: f64| a0 + a1 * (w * t).cos() + b1 * (w * t).sin() + 0.5 * (3.0 * w * t).cos();
        // Three whole periods starting away from 0; both coarse (series-free branch) and
        // fine (small-argument series branch) sampling.
        // Tolerance: the linear interpolation error, ~ (ω Δt)^2 / 12.
        for (mean_dt, tol) in [(0.02, 5e-4), (0.001, 2e-6)] {
            let t = uneven_times(2.0 * kc, 5.0 * kc, mean_dt, 7);
            let y: Vec<f64> = t.iter().map(|&ti| f(ti)).collect();
            let (ra, rb) = first_harmonic(&t, &y, w);
            assert_relative_eq!(ra, a1, max_relative = tol);
            assert_relative_eq!(rb, b1, max_relative = tol);
        }
    }

    #[test]
    fn trig_integrals_exact_for_piecewise_linear() {
        // y = t on [0, 1.7] with very coarse uneven samples: the interpolant is exact, so
        // the integrals must match the closed forms to rounding.
        let t = [0.0, 0.3, 0.35, 1.0, 1.7];
        let y = t;
        let w = 2.3;
        let (ic, is) = trig_integrals(&t, &y, w);
        let tt: f64 = 1.7;
        let ec = tt * (w * tt).sin() / w + ((w * tt).cos() - 1.0) / (w * w);
        let es = -tt * (w * tt).cos() / w + (w * tt).sin() / (w * w);
        assert_relative_eq!(ic, ec, epsilon = 1e-12);
        assert_relative_eq!(is, es, epsilon = 1e-12);
    }

    /// C(t) of Morison's model, C = cd cos|cos| - ci (pi^2/KC) sin, phi = 2 pi t/KC.
    fn morison_force(t: &[f64], cd: f64, ci: f64, kc: f64) -> Vec<f64> {
        t.iter()
            .map(|&ti| {
                let [b0, b1] = morison_basis(ti, kc);
                cd * b0 + ci * b1
            })
            .collect()
    }

    #[test]
    fn morison_recovers_cd_ci() {
        let (cd, ci) = (2.1, 1.45);
        for kc in [5.0, 12.0] {
            let t = uneven_times(kc, 4.0 * kc, kc / 300.0, 3);
            let c = morison_force(&t, cd, ci, kc);
            let m = morison_coefficients(&t, &c, kc);
            assert_relative_eq!(m.cd, cd, max_relative = 1e-3);
            assert_relative_eq!(m.ci, ci, max_relative = 1e-3);
            let l = morison_least_squares(&t, &c, kc);
            assert_relative_eq!(l.cd, cd, max_relative = 1e-3);
            assert_relative_eq!(l.ci, ci, max_relative = 1e-3);
        }
    }

    /// For a force that is not of Morison's form the two fits differ by known factors:
    /// C = cos(phi) gives cd = 3 pi/8 by the first harmonic and, by least squares,
    /// cd = <cos * cos|cos|> / <cos^4> = (4/(3 pi)) / (3/8) = 32/(9 pi); both give ci = 0.
    #[test]
    fn least_squares_and_first_harmonic_differ_as_expected() {
        let kc = 5.0;
        let t = uneven_times(kc, 4.0 * kc, kc / 400.0, 5);
        let c: Vec<f64> = t.iter().map(|&ti| (2.0 * PI * ti / kc).cos()).collect();
        let h = morison_coefficients(&t, &c, kc);
        let l = morison_least_squares(&t, &c, kc);
        assert_relative_eq!(h.cd, 3.0 * PI / 8.0, max_relative = 1e-3);
        assert_relative_eq!(l.cd, 32.0 / (9.0 * PI), max_relative = 1e-3);
        assert!(h.ci.abs() < 1e-3 && l.ci.abs() < 1e-3, "{h:?} {l:?}");
        assert!(morison_least_squares(&[1.0], &[2.0], kc).cd.is_nan());
        // Morison's own method reads C at the instants: C(0) = 1, C(pi/2) = 0
        let m = morison_at_instants(&t, &c, kc);
        // (the local quadratic leaves the quartic term of cos: 2e-6)
        assert_relative_eq!(m.cd, 1.0, max_relative = 1e-5);
        assert!(m.ci.abs() < 1e-5, "{m:?}");
    }

    /// Morison's own method recovers the coefficients of an exact Morison force, also
    /// through sample noise (deterministic, +-0.2, about 6 % of the peak), which the
    /// local fit averages; an empty record gives NaN.
    #[test]
    fn morison_at_instants_recovers_cd_ci_through_noise() {
        let (cd, ci, kc) = (2.1, 1.45, 5.0);
        let t = uneven_times(kc, 4.0 * kc, kc / 500.0, 7);
        let mut rng = Lcg(99);
        let exact = morison_force(&t, cd, ci, kc);
        let m = morison_at_instants(&t, &exact, kc);
        assert_relative_eq!(m.cd, cd, max_relative = 1e-3);
        assert_relative_eq!(m.ci, ci, max_relative = 1e-3);
        // one period is enough: the instants at its two ends fold together
        let one = window(&t, 2.0 * kc, 3.0 * kc);
        let m1 = morison_at_instants(&t[one.clone()], &exact[one], kc);
        assert_relative_eq!(m1.cd, cd, max_relative = 1e-3);
        assert_relative_eq!(m1.ci, ci, max_relative = 1e-3);
        let noisy: Vec<f64> = exact.iter().map(|c| c + 0.4 * (rng.next() - 0.5)).collect();
        let n = morison_at_instants(&t, &noisy, kc);
        assert!((n.cd - cd).abs() < 0.03 * cd, "{n:?}");
        assert!((n.ci - ci).abs() < 0.03 * ci, "{n:?}");
        assert!(morison_at_instants(&[], &[], kc).cd.is_nan());
    }

    /// Each whole period is fitted on its own: a force whose drag changes from period to
    /// period (c_d 2.0, 2.1, 2.2) gives those values by every fit, and their mean and
    /// standard error (0.1/sqrt 3); a part period at the end is dropped. The record
    /// starts at phase pi/2, where the drag term is zero, so the force stays continuous
    /// where c_d changes.
    #[test]
    fn morison_fits_of_each_period() {
        let (ci, kc) = (1.45, 5.0);
        let cds = [2.0, 2.1, 2.2];
        let t0 = 1.25 * kc;
        // the period boundaries are samples, as a run's sampling nearly gives them
        let mut t = uneven_times(t0, t0 + 3.3 * kc, kc / 400.0, 11);
        t.extend([t0 + kc, t0 + 2.0 * kc, t0 + 3.0 * kc]);
        t.sort_by(f64::total_cmp);
        t.dedup();
        let c: Vec<f64> = t
            .iter()
            .map(|&ti| {
                let cd = cds[(((ti - t0) / kc) as usize).min(2)];
                morison_force(&[ti], cd, ci, kc)[0]
            })
            .collect();
        let per = morison_fits_per_period(&t, &c, kc);
        assert_eq!(per.len(), 3);
        for (p, cd) in per.iter().zip(cds) {
            for m in p.fits {
                assert_relative_eq!(m.cd, cd, max_relative = 1e-3);
                assert_relative_eq!(m.ci, ci, max_relative = 1e-3);
            }
        }
        assert_relative_eq!(per[1].start, t0 + kc, epsilon = 1e-12);
        let fh: Vec<f64> = per.iter().map(|p| p.fits[0].cd).collect();
        let (mean, se) = mean_and_standard_error(&fh);
        assert_relative_eq!(mean, 2.1, max_relative = 1e-3);
        assert_relative_eq!(se, 0.1 / 3f64.sqrt(), max_relative = 1e-2);
        assert!(standard_error_over_periods(&per[..1]).is_none());
        for m in standard_error_over_periods(&per).unwrap() {
            assert_relative_eq!(m.cd, 0.1 / 3f64.sqrt(), max_relative = 1e-2);
            assert!(m.ci < 1e-3, "{m:?}");
        }
        // a record that starts a sample interval late (0.4 % short) still has 3 periods
        let late = window(&t, t0 + 0.02, t0 + 3.0 * kc);
        assert_eq!(
            morison_fits_per_period(&t[late.clone()], &c[late], kc).len(),
            3
        );
        assert!(mean_and_standard_error(&[1.0]).1.is_nan());
        assert!(morison_fits_per_period(&[], &[], kc).is_empty());
    }

    fn two_tone(a1: f64, a2: f64) -> (Vec<f64>, Vec<f64>, f64) {
        let f0 = 0.37;
        // 20.3 periods: deliberately not a whole number, so the peaks fall between bins.
        let t = uneven_times(1.0, 1.0 + 20.3 / f0, 0.05, 11);
        let y: Vec<f64> = t
            .iter()
            .map(|&ti| {
                2.5 + a1 * (2.0 * PI * f0 * ti + 0.3).sin() + a2 * (4.0 * PI * f0 * ti).cos()
            })
            .collect();
        (t, y, f0)
    }

    /// Largest amplitude among bins within `tol` of `f` (in units of f0).
    fn amp_near(s: &Spectrum, f: f64, tol: f64) -> f64 {
        s.f_over_f0
            .iter()
            .zip(&s.amplitude)
            .filter(|(x, _)| (*x - f).abs() <= tol)
            .map(|(_, a)| *a)
            .fold(0.0, f64::max)
    }

    #[test]
    fn spectrum_peaks_of_two_tones() {
        let (t, y, f0) = two_tone(1.0, 0.5);
        let s = spectrum(&t, &y, f0);
        assert!(s.f_over_f0.len() >= SPECTRUM_MIN_POINTS / 2);
        let p = peak_f_over_f0(&s, [0.0, f64::INFINITY]).unwrap();
        assert!((p - 1.0).abs() < 0.02, "main peak at {p}");
        let p2 = peak_f_over_f0(&s, [1.5, f64::INFINITY]).unwrap();
        assert!((p2 - 2.0).abs() < 0.04, "second peak at {p2}");
        // a band that ends below the second tone keeps the first
        let (_, y_swapped, _) = two_tone(0.3, 1.0);
        let below = peak_f_over_f0(&spectrum(&t, &y_swapped, f0), [0.0, 1.5]).unwrap();
        assert!((below - 1.0).abs() < 0.02, "peak below 1.5 f0 at {below}");
        // Amplitudes near A within the Hann scalloping loss; mean removed.
        let a1 = amp_near(&s, 1.0, 0.1);
        let a2 = amp_near(&s, 2.0, 0.1);
        assert!((0.84..=1.02).contains(&a1), "a1 = {a1}");
        assert!((0.42..=0.51).contains(&a2), "a2 = {a2}");
        assert!(
            s.amplitude[0] < 0.05,
            "mean not removed: {}",
            s.amplitude[0]
        );

        // Swap the dominant tone: the peak must follow it.
        let (t, y, f0) = two_tone(0.3, 1.0);
        let p = peak_f_over_f0(&spectrum(&t, &y, f0), [0.0, f64::INFINITY]).unwrap();
        assert!((p - 2.0).abs() < 0.04, "main peak at {p}");
    }

    #[test]
    fn spectrum_amplitude_on_bin_is_exact() {
        // Uniform samples and a tone centred on a bin: amplitude equals A.
        let n = 1024;
        let dt = 0.01;
        let t: Vec<f64> = (0..n).map(|i| i as f64 * dt).collect();
        let df = 1.0 / (n as f64 * dt);
        let f = 40.0 * df;
        let y: Vec<f64> = t
            .iter()
            .map(|&ti| 1.7 * (2.0 * PI * f * ti).cos())
            .collect();
        let s = spectrum(&t, &y, f);
        let k = s
            .f_over_f0
            .iter()
            .position(|&x| (x - 1.0).abs() < 1e-9)
            .unwrap();
        assert_relative_eq!(s.amplitude[k], 1.7, max_relative = 1e-2);
        assert_relative_eq!(
            peak_f_over_f0(&s, [0.5, f64::INFINITY]).unwrap(),
            1.0,
            epsilon = 1e-3
        );
    }

    #[test]
    fn peak_refinement_is_parabolic_and_none_when_flat() {
        let s = Spectrum {
            f_over_f0: vec![0.0, 1.0, 2.0, 3.0],
            amplitude: vec![0.0, 1.0, 2.0, 1.0],
        };
        // Symmetric neighbours: exactly on the bin.
        assert_eq!(peak_f_over_f0(&s, [0.0, f64::INFINITY]), Some(2.0));
        let s = Spectrum {
            f_over_f0: vec![0.0, 1.0, 2.0, 3.0, 4.0],
            amplitude: vec![0.0, 1.0, 2.0, 2.0, 0.0],
        };
        // Equal top bins (zero neighbour: linear fit): half way between them.
        assert_relative_eq!(
            peak_f_over_f0(&s, [0.0, f64::INFINITY]).unwrap(),
            2.5,
            epsilon = 1e-12
        );
        let s = Spectrum {
            f_over_f0: vec![0.0, 1.0],
            amplitude: vec![0.0, 0.0],
        };
        assert_eq!(peak_f_over_f0(&s, [0.0, f64::INFINITY]), None);
    }

    /// Four periods of a_k sin(2 pi t / T), a_k = 1, 2, 3, 4: the per-period rms are
    /// a_k / sqrt 2 and the per-period means 0, so the standard errors are
    /// sd(a_k) / (sqrt 2 sqrt 4) and 0; the periods tile the record.
    #[test]
    fn standard_error_by_period_is_that_of_the_per_period_values() {
        let period = 2.5;
        let t: Vec<f64> = (0..=4000)
            .map(|j| 1.0 + j as f64 * 4.0 * period / 4000.0)
            .collect();
        let y: Vec<f64> = t
            .iter()
            .map(|&ti| {
                let k = (((ti - 1.0) / period).floor()).min(3.0);
                (k + 1.0) * (std::f64::consts::TAU * (ti - 1.0) / period).sin()
            })
            .collect();
        let periods = whole_periods(&t, period);
        assert_eq!(periods.len(), 4);
        for (k, (start, w)) in periods.iter().enumerate() {
            assert!((start - (1.0 + k as f64 * period)).abs() < 1e-12);
            assert_eq!(w.start, k * 1000);
            assert_eq!(w.end, (k + 1) * 1000 + 1);
        }
        let a = [1.0, 2.0, 3.0, 4.0f64];
        let mean = 2.5;
        let sd = (a.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / 3.0).sqrt();
        let want = sd / (2.0f64.sqrt() * 2.0);
        let se = standard_error_by_period(&t, &y, period, time_rms);
        assert_relative_eq!(se, want, max_relative = 1e-5);
        assert!(standard_error_by_period(&t, &y, period, time_mean).abs() < 1e-6);
        // one period is not enough
        let one = &t[..1001];
        assert!(standard_error_by_period(one, &y[..1001], period, time_rms).is_nan());
        assert!(whole_periods(&t, 0.0).is_empty() && whole_periods(&[], period).is_empty());
    }
}

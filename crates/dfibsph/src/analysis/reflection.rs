//! Incident and reflected waves from wave gauges along a line: the two-gauge method of
//! Goda & Suzuki (1976) and, with three or more gauges, the least-squares method of
//! Mansard & Funke (1980) with the wavenumber fitted; per frequency component.
//!
//! Along a line with the gauges at `x_m` (measured from the first gauge, in the
//! direction the incident wave travels), the elevation is taken as two linear wave
//! trains of each frequency, one travelling away from the first gauge (the "incident"
//! wave) and one towards it (the "reflected" wave):
//!
//!   eta(x, t) = Re[(I e^{-ikx} + R e^{ikx}) e^{i omega t}].
//!
//! The complex amplitude of each gauge record at omega, Z = a - i b for a record
//! a cos(omega t) + b sin(omega t), gives Z_m = I e^{-ik x_m} + R e^{ik x_m}.
//!
//! - **Two gauges** (Goda & Suzuki): k from the linear dispersion relation
//!   ([`super::waves`]); the two equations give I and R exactly,
//!   I = (Z1 e^{iks} - Z2) / (2i sin ks), R = (Z2 - Z1 e^{-iks}) / (2i sin ks) (s the
//!   spacing). A wave train whose wavenumber k' differs from the linear one (numerical
//!   dispersion of a coarse run, say) reads as reflection even where there is none: a
//!   lone incident wave gives K_r = |sin((k - k') s/2)| / |sin((k + k') s/2)|, 0.08 for
//!   k' = 0.9 k at s = L/4.
//! - **Three or more gauges** (Mansard & Funke): I and R minimise
//!   sum_m |Z_m - I e^{-ik x_m} - R e^{ik x_m}|^2 (the normal equations, [`least_squares`]),
//!   and k is the wavenumber of least residual ([`fit_wavenumber`]), so a wave train off
//!   linear theory is separated with its own k: a lone incident wave of any k' reads
//!   K_r = 0.
//!
//! Either way a component is solved only where its system is well conditioned: with
//! n gauges and S = sum_m e^{2ik x_m}, the determinant of the normal equations over n^2,
//! 1 - |S|^2/n^2, is sin^2 ks for two gauges, and a component counts where it is at least
//! sin^2(2 pi [`MIN_SPACING_FRACTION`]): for two gauges Goda & Suzuki's band, s/L at least
//! 0.05 from every multiple of 1/2 (0.05 <= s/L <= 0.45 in the first band), where the
//! error of a measured amplitude is amplified at most 1/sin(0.1 pi) = 3.2 times.
//!
//! A harmonic n f0 (n >= 2) of the forcing is also the forcing wave's own bound harmonic,
//! which travels with the wave at f0, so with the wavenumber n k_1 (k_1 that of f0; in
//! deep water half the free one at n f0). Read as free waves, a bound harmonic gives an
//! incident and a "reflected" part that are neither; so with three gauges or more a
//! harmonic whose elevation fits waves of n k_1 at least as well as free waves of the
//! fitted k is marked bound (`Component::bound`), separated at n k_1, and left out of
//! the band's K_r.
//!
//! Each component also gives the wavenumber the phase difference between the first two
//! gauges implies, -arg(Z2/Z1)/x_2, over the linear one
//! (`Component::apparent_k_over_linear`): the lone incident wave's k'/k.
//!
//! The components are the Fourier coefficients at the frequencies j / Tw of a window of
//! Tw = a whole number of forcing periods, so every harmonic of the forcing lies on one;
//! they are integrals of the piecewise-linear interpolant of the samples
//! ([`super::first_harmonic`]), so uneven sampling is fine and the components of a
//! record that is exactly a sum of such waves are recovered exactly.

use super::first_harmonic;
use super::scatter::{correlated_covariance, correlated_kr_error, CorrelatedError};
use super::waves::LinearWave;
use realfft::num_complex::Complex64 as C;
use std::f64::consts::TAU;

/// A component is used only where its system is at least as well conditioned as two
/// gauges whose spacing over the wavelength lies this far from every multiple of 1/2
/// (Goda & Suzuki's 0.05 <= s/L <= 0.45).
pub const MIN_SPACING_FRACTION: f64 = 0.05;
/// The band of the energy-weighted reflection coefficient: components up to this many
/// times the forcing frequency.
pub const BAND_MAX_F_OVER_F0: f64 = 3.0;
/// The fitted wavenumber is sought within this factor of the linear one, either way.
pub const K_FIT_RANGE: (f64, f64) = (0.6, 1.5);

/// Incident and reflected amplitude of one frequency component.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Component {
    /// Frequency over the forcing frequency.
    pub f_over_f0: f64,
    /// The spacing from the first to the last gauge over the component's linear
    /// wavelength.
    pub spacing_over_wavelength: f64,
    /// Amplitudes (half the wave heights) of the incident and reflected waves.
    pub incident: f64,
    pub reflected: f64,
    /// Phase of the reflected wave relative to the incident one at the first gauge
    /// (radians): arg(R / I).
    pub phase: f64,
    /// Whether the system is well conditioned ([`MIN_SPACING_FRACTION`]).
    pub valid: bool,
    /// The wavenumber the phase lag from the first to the second gauge implies, over the
    /// linear one (the branch nearest the linear k x_2): k'/k for a lone incident wave
    /// of k'.
    pub apparent_k_over_linear: f64,
    /// The wavenumber the separation used, over the linear one: 1 with two gauges, the
    /// fitted one with three or more, n k_1 / k_lin for a bound harmonic.
    pub k_over_linear: f64,
    /// At the n-th harmonic of the forcing (n >= 2, three gauges or more): the elevation
    /// fits waves of the bound wavenumber n k_1 (k_1 that of the forcing frequency)
    /// better than free waves of any wavenumber in [`K_FIT_RANGE`] of the linear one.
    /// Such a component is the forcing wave's own harmonic, which travels with it (in
    /// deep water at half the free wavenumber, outside the range); `incident` and
    /// `reflected` are then its parts at n k_1, and their ratio is not a reflection
    /// coefficient of a free wave.
    pub bound: bool,
    /// The standard error of K_r from the gauges' scatter about the fit
    /// ([`kr_standard_error`]); NaN with two or three gauges, which leave too little
    /// scatter to measure.
    pub kr_standard_error: f64,
    /// That error with the scatter's correlation from gauge to gauge taken in
    /// ([`super::scatter`]), and the correlation read.
    pub kr_correlated: CorrelatedError,
    /// With four gauges or more, a free component: the decay rate alpha in space and
    /// K_r at the first gauge of the two waves decaying along their directions of
    /// travel, I e^{-(alpha + ik) x} + R e^{(alpha + ik) x} with k and alpha fitted
    /// ([`fit_damped_wave`]), and that K_r's standard error
    /// ([`damped_covariance`]; NaN with four gauges). A wave that loses energy as
    /// it travels, with nothing reflected, reads K_r = 0 here, where the waves of
    /// constant amplitude read a reflection (the fit bends a standing pattern to the
    /// fall of the amplitude). NaN otherwise.
    pub decay: f64,
    pub kr_decaying: f64,
    pub kr_decaying_se: f64,
    /// The decaying waves' error with the scatter's correlation taken in.
    pub kr_decaying_correlated: CorrelatedError,
}

impl Component {
    /// K_r = H_r / H_i of the component.
    pub fn coefficient(&self) -> f64 {
        self.reflected / self.incident
    }
}

/// The separation of one line of gauge records.
#[derive(Debug, Clone, PartialEq)]
pub struct Separation {
    /// Every component from f0 / n (n the periods in the window) up to
    /// [`BAND_MAX_F_OVER_F0`] f0, valid or not.
    pub components: Vec<Component>,
    /// Number of whole forcing periods in the window.
    pub periods: usize,
}

impl Separation {
    /// The component at the forcing frequency, if its system is well conditioned.
    pub fn at_forcing(&self) -> Option<&Component> {
        self.at_harmonic(1)
    }

    /// The component at n f0, if its system is well conditioned.
    pub fn at_harmonic(&self, n: usize) -> Option<&Component> {
        self.components
            .iter()
            .find(|c| (c.f_over_f0 - n as f64).abs() < 1e-9)
            .filter(|c| c.valid)
    }

    /// K_r at the forcing frequency (NaN where not valid).
    pub fn kr_forcing(&self) -> f64 {
        self.at_forcing().map_or(f64::NAN, Component::coefficient)
    }

    /// Energy-weighted K_r over the valid components of the band that are free waves
    /// (not [`Component::bound`]): sqrt(sum a_r^2 / sum a_i^2); NaN if no component
    /// counts or none has energy.
    pub fn kr_band(&self) -> f64 {
        let (r, i) = self
            .components
            .iter()
            .filter(|c| c.valid && !c.bound)
            .fold((0.0, 0.0), |(r, i), c| {
                (r + c.reflected * c.reflected, i + c.incident * c.incident)
            });
        if i > 0.0 {
            (r / i).sqrt()
        } else {
            f64::NAN
        }
    }
}

/// Whether two gauges `s/L` apart are in Goda & Suzuki's band: at least
/// [`MIN_SPACING_FRACTION`] from every multiple of 1/2 ([`gauges_are_valid`] for two).
pub fn spacing_is_valid(spacing_over_wavelength: f64) -> bool {
    gauges_are_valid(&[0.0, spacing_over_wavelength])
}

/// The conditioning of the system for gauges at `x` and wavenumber `k`: the determinant
/// of the normal equations over n^2, 1 - |sum_m e^{2ik x_m}|^2 / n^2 (sin^2 ks for two
/// gauges s apart), in [0, 1].
pub fn conditioning(x: &[f64], k: f64) -> f64 {
    let n = x.len() as f64;
    let s: C = x.iter().map(|&xm| C::from_polar(1.0, 2.0 * k * xm)).sum();
    (1.0 - s.norm_sqr() / (n * n)).max(0.0)
}

/// Whether gauges at `x` (in wavelengths) can separate a wave of that wavelength: the
/// [`conditioning`] at k = 2 pi is that of two gauges in Goda & Suzuki's band or better.
pub fn gauges_are_valid(x_over_wavelength: &[f64]) -> bool {
    well_conditioned(conditioning(x_over_wavelength, TAU))
}

/// Whether a system of this [`conditioning`] is solved (a hair of tolerance, so that
/// two gauges 0.05 or 0.45 wavelengths apart count).
fn well_conditioned(c: f64) -> bool {
    c >= (TAU * MIN_SPACING_FRACTION).sin().powi(2) * (1.0 - 1e-9)
}

/// The least-squares incident and reflected amplitudes (I, R) of gauge amplitudes `z`
/// at `x` for wavenumber `k`, and the residual sum_m |Z_m - I e^{-ik x_m} - R e^{ik x_m}|^2.
/// With two gauges this is the exact solution (residual 0).
pub fn least_squares(x: &[f64], z: &[C], k: f64) -> (C, C, f64) {
    let n = x.len() as f64;
    let a: Vec<C> = x.iter().map(|&xm| C::from_polar(1.0, -k * xm)).collect();
    // normal equations [[n, S], [conj S, n]] (I, R) = (sum conj(a) Z, sum a Z), since
    // |a_m| = 1 and the reflected wave's factor is conj(a_m)
    let s: C = a.iter().map(|am| am.conj() * am.conj()).sum();
    let (pa, pb): (C, C) = a
        .iter()
        .zip(z)
        .fold((C::default(), C::default()), |(pa, pb), (am, zm)| {
            (pa + am.conj() * zm, pb + am * zm)
        });
    let det = n * n - s.norm_sqr();
    let i = (pa * n - s * pb) / det;
    let r = (pb * n - s.conj() * pa) / det;
    let residual = a
        .iter()
        .zip(z)
        .map(|(am, zm)| (zm - i * am - r * am.conj()).norm_sqr())
        .sum();
    (i, r, residual)
}

/// The fewest real degrees of freedom left over the fit from which the gauges' scatter
/// is estimated: with one (three gauges, k fitted) the estimated error is itself
/// uncertain by about 70 %, too much to decide anything.
pub const MIN_SCATTER_DOF: f64 = 3.0;

/// The standard error of K_r = |R| / |I| from [`least_squares`] at wavenumber `k` over
/// gauges at `x`, with incident and reflected amplitudes `i`, `r` and its `residual`,
/// `parameters` real parameters fitted (4 for I and R, 5 with k fitted too):
/// [`kr_error`] for the waves e^{-ikx} and e^{ikx} ([`wave_jacobian`]), the fitted k's
/// own uncertainty included. With k fixed it reads
///   Var K_r = sigma^2 / (2 det |I|^2) [n (1 + K_r^2) + 2 K_r Re(conj S e^{-i arg(R/I)})],
/// S = sum_m e^{2ik x_m}, det = n^2 - |S|^2, sigma^2 = 2 residual / (2n - 4).
pub fn kr_standard_error(x: &[f64], k: f64, i: C, r: C, residual: f64, parameters: usize) -> f64 {
    let columns = wave_jacobian(x, k, 0.0, (i, r), parameters);
    kr_error(&columns, (i, r), residual, 0.0)
}

/// The standard errors of K_r = |R| / |I| of [`least_squares`]'s waves at wavenumber `k`
/// over gauges at `x` with amplitudes `z`, fitted as (I, R, residual), `parameters`
/// real parameters fitted (4 for I and R, 5 with k fitted too): for independent
/// scatter ([`kr_standard_error`]) and with the scatter's correlation along the row read
/// from the residuals ([`correlated_kr_error`]).
pub fn waves_kr_errors(
    x: &[f64],
    z: &[C],
    k: f64,
    (i, r, residual): (C, C, f64),
    parameters: usize,
) -> (f64, CorrelatedError) {
    let fitted = wave_jacobian(x, k, 0.0, (i, r), parameters);
    let independent = kr_error(&fitted, (i, r), residual, 0.0);
    let (a, b) = decaying_columns(x, k, 0.0);
    (
        independent,
        correlated_kr_error((&a, &b), (i, r), z, &fitted),
    )
}

/// The standard error of K_r = |R| / |I| of a fit of waves Z_m = I a_m + R b_m whose
/// model moves along the real `columns` ([`wave_jacobian`]: a, i a, b, i b, then the
/// columns of a fitted k and decay rate), with the fitted `i`, `r` and `residual`, for
/// scatter correlated as `rho`^|m - l| ([`FitCovariance`]). K_r moves to first
/// order by Re(u^H (dI, dR)), u = (-K_r e^{i arg I}, e^{i arg R}) / |I|, so its gradient
/// over the real parameters is (Re u_I, Im u_I, Re u_R, Im u_R, 0, ...): K_r at x = 0
/// does not move with k or the decay, but its error does, through their covariance with
/// the amplitudes. NaN for a vanishing or unfitted I.
pub fn kr_error(columns: &[Vec<C>], (i, r): (C, C), residual: f64, rho: f64) -> f64 {
    FitCovariance::new(columns, residual, rho).map_or(f64::NAN, |c| c.kr_standard_error(i, r))
}

/// The first-order (Gauss-Newton) covariance of the real parameters of a least-squares
/// fit of complex gauge amplitudes whose model moves along the real columns c_j (the
/// complex change of the model at the n gauges along each real parameter), for scatter
/// correlated as rho^|m - l| along the row (AR(1), [`super::scatter`]; rho = 0 for
/// independent scatter). The fitted parameters move by G^-1 J^T eps, G_jl = sum_m
/// Re(conj(c_j,m) c_l,m); with complex scatter of covariance sigma^2 S, S_ml =
/// rho^|m - l| (each real part sigma^2 / 2 S), a quantity q of the fit with gradient
/// grad q over the parameters has
///   Var q = sigma^2 / 2 h^T W h,  h = G^-1 grad q,  W_jl = sum_ml S_ml Re(conj(c_j,m) c_l,l),
/// with sigma^2 / 2 = residual / (2n - tr(G^-1 W)), the expected residual's share of
/// the scatter. At rho = 0, W = G and this is s^2 grad^T G^-1 grad with
/// s^2 = residual / (2n - p), p the parameters. One covariance gives the error of every
/// quantity of its fit.
#[derive(Debug, Clone, PartialEq)]
pub struct FitCovariance {
    /// G^-1, row j its j-th column.
    inverse: Vec<Vec<f64>>,
    /// W.
    weighted: Vec<Vec<f64>>,
    /// sigma^2 / 2.
    scatter: f64,
}

impl FitCovariance {
    /// The covariance of the fit that moved along `columns` and left `residual`, for
    /// scatter correlated as `rho`^|m - l|. None where fewer than [`MIN_SCATTER_DOF`]
    /// degrees of freedom are left, G is singular or an input (a column of an unfitted
    /// k or decay rate among them) is not finite.
    pub fn new(columns: &[Vec<C>], residual: f64, rho: f64) -> Option<Self> {
        let (n, p) = (columns.first().map_or(0, Vec::len), columns.len());
        let finite = residual.is_finite()
            && rho.is_finite()
            && columns.iter().flatten().all(|c| c.is_finite());
        if 2.0 * n as f64 - (p as f64) < MIN_SCATTER_DOF || !finite {
            return None;
        }
        let gram = real_gram(columns, |m, l| if m == l { 1.0 } else { 0.0 });
        // S is the identity at rho = 0, so W is G
        let weighted = if rho == 0.0 {
            gram.clone()
        } else {
            real_gram(columns, |m, l| rho.powi(m.abs_diff(l) as i32))
        };
        let inverse = real_inverse(&gram)?;
        // tr(G^-1 W)
        let fitted_share: f64 = Self::pairs(p)
            .map(|(j, l)| inverse[j][l] * weighted[l][j])
            .sum();
        let left = 2.0 * n as f64 - fitted_share;
        (left > 0.0).then(|| Self {
            inverse,
            weighted,
            scatter: residual / left,
        })
    }

    fn pairs(p: usize) -> impl Iterator<Item = (usize, usize)> {
        (0..p).flat_map(move |j| (0..p).map(move |l| (j, l)))
    }

    /// The standard error of the quantity whose `gradient` over the fit's real
    /// parameters is given; NaN for a gradient of the wrong length or not finite.
    pub fn standard_error(&self, gradient: &[f64]) -> f64 {
        let p = self.inverse.len();
        if gradient.len() != p || !gradient.iter().all(|g| g.is_finite()) {
            return f64::NAN;
        }
        let h: Vec<f64> = (0..p)
            .map(|j| (0..p).map(|l| self.inverse[l][j] * gradient[l]).sum())
            .collect();
        let h_w_h: f64 = Self::pairs(p)
            .map(|(j, l)| h[j] * self.weighted[j][l] * h[l])
            .sum();
        (self.scatter * h_w_h).max(0.0).sqrt()
    }

    /// The standard error of the fit's `j`-th real parameter.
    pub fn parameter_standard_error(&self, j: usize) -> f64 {
        let mut gradient = vec![0.0; self.inverse.len()];
        match gradient.get_mut(j) {
            Some(g) => *g = 1.0,
            None => return f64::NAN,
        }
        self.standard_error(&gradient)
    }

    /// The standard error of K_r = |R| / |I| for the fitted amplitudes `i` and `r`, the
    /// fit's first four parameters their real and imaginary parts ([`kr_error`]); NaN
    /// for a vanishing or unfitted I.
    pub fn kr_standard_error(&self, i: C, r: C) -> f64 {
        if i.norm() == 0.0 || !i.is_finite() || !r.is_finite() || self.inverse.len() < 4 {
            return f64::NAN;
        }
        let u = kr_gradient(i, r);
        let mut gradient = vec![u[0].re, u[0].im, u[1].re, u[1].im];
        gradient.resize(self.inverse.len(), 0.0);
        self.standard_error(&gradient)
    }

    /// The standard errors of K_r at x = 0 and of the decay rate of a fit of decaying
    /// waves with amplitudes `i`, `r` along [`wave_jacobian`]'s six columns
    /// ([`damped_covariance`]).
    pub fn decaying_errors(&self, i: C, r: C) -> (f64, f64) {
        let decay = self.parameter_standard_error(DECAY_PARAMETER);
        (self.kr_standard_error(i, r), decay)
    }
}

/// The gradient u = (-K_r e^{i arg I}, e^{i arg R}) / |I| of K_r = |R| / |I| over (I, R):
/// K_r moves by Re(u^H (dI, dR)) to first order (a vanishing R's direction taken as 1).
pub(crate) fn kr_gradient(i: C, r: C) -> [C; 2] {
    let unit = |v: C| {
        if v.norm() > 0.0 {
            v / v.norm()
        } else {
            C::new(1.0, 0.0)
        }
    };
    let kr = r.norm() / i.norm();
    [-kr * unit(i) / i.norm(), unit(r) / i.norm()]
}

/// The wavenumber within [`K_FIT_RANGE`] of `k_lin` that gives the least residual of
/// [`least_squares`], among the well-conditioned ones: a scan on a fine grid, then a
/// golden-section search in the best cell. None where no k of the range is well
/// conditioned.
pub fn fit_wavenumber(x: &[f64], z: &[C], k_lin: f64) -> Option<f64> {
    fit_wavenumber_beside(x, z, k_lin, &[])
}

/// [`fit_wavenumber`] with waves of the fixed wavenumbers `extra` fitted beside the free
/// pair ([`fit_waves`] over k, -k and `extra`); with none, [`least_squares`]'s.
pub fn fit_wavenumber_beside(x: &[f64], z: &[C], k_lin: f64, extra: &[f64]) -> Option<f64> {
    const STEPS: usize = 900;
    let (lo, hi) = (K_FIT_RANGE.0 * k_lin, K_FIT_RANGE.1 * k_lin);
    let dk = (hi - lo) / STEPS as f64;
    let cost = |k: f64| {
        if !well_conditioned(conditioning(x, k)) {
            f64::INFINITY
        } else if extra.is_empty() {
            least_squares(x, z, k).2
        } else {
            let ks: Vec<f64> = [k, -k].iter().chain(extra).copied().collect();
            fit_waves(x, z, &ks).map_or(f64::INFINITY, |f| f.1)
        }
    };
    let best = (0..=STEPS)
        .map(|j| (lo + j as f64 * dk, cost(lo + j as f64 * dk)))
        .filter(|(_, c)| c.is_finite())
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    let k = golden_minimum(cost, (best.0 - dk).max(lo), (best.0 + dk).min(hi));
    Some(if cost(k) <= best.1 { k } else { best.0 })
}

/// The minimum of `f` on [lo, hi] by golden-section search (f unimodal there).
pub fn golden_minimum(f: impl Fn(f64) -> f64, lo: f64, hi: f64) -> f64 {
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = (lo, hi);
    for _ in 0..60 {
        let (c, d) = (b - g * (b - a), a + g * (b - a));
        if f(c) <= f(d) {
            b = d;
        } else {
            a = c;
        }
    }
    0.5 * (a + b)
}

/// The least-squares amplitudes c_w of waves e^{-i k_w x} (a negative k_w: a wave
/// travelling towards x = 0) fitted to gauge amplitudes `z` at `x`, minimising
/// sum_m |Z_m - sum_w c_w e^{-i k_w x_m}|^2, and that residual. [`least_squares`] is the
/// case k, -k in closed form. None where the normal equations are singular (two equal
/// wavenumbers, or fewer gauges than waves).
pub fn fit_waves(x: &[f64], z: &[C], ks: &[f64]) -> Option<(Vec<C>, f64)> {
    let columns: Vec<Vec<C>> = ks
        .iter()
        .map(|&k| x.iter().map(|&xm| C::from_polar(1.0, -k * xm)).collect())
        .collect();
    fit_columns(&columns, z)
}

/// The least-squares coefficients c_w of the columns (each a wave's value at every
/// gauge) fitted to gauge amplitudes `z`, minimising sum_m |Z_m - sum_w c_w col_w[m]|^2,
/// and that residual; None where the normal equations are singular.
pub fn fit_columns(columns: &[Vec<C>], z: &[C]) -> Option<(Vec<C>, f64)> {
    let dot = |u: &[C], v: &[C]| -> C { u.iter().zip(v).map(|(a, b)| a.conj() * b).sum() };
    let normal: Vec<Vec<C>> = columns
        .iter()
        .map(|u| columns.iter().map(|v| dot(u, v)).collect())
        .collect();
    let rhs: Vec<C> = columns.iter().map(|u| dot(u, z)).collect();
    let c = solve_complex(normal, rhs)?;
    let residual = z
        .iter()
        .enumerate()
        .map(|(m, zm)| {
            let fit: C = c.iter().zip(columns).map(|(cw, col)| cw * col[m]).sum();
            (zm - fit).norm_sqr()
        })
        .sum();
    Some((c, residual))
}

/// The largest decay rate the damped fit searches, over linear theory's wavenumber
/// (an e-folding length of 0.64 wavelengths).
pub const DECAY_FIT_MAX_OVER_K: f64 = 0.25;

/// The values at the gauges `x` of waves of wavenumber `k` decaying at `alpha` along
/// their directions of travel: e^{-(alpha + ik) x} (incident) and e^{(alpha + ik) x}
/// (reflected).
pub fn decaying_columns(x: &[f64], k: f64, alpha: f64) -> (Vec<C>, Vec<C>) {
    let wave = |sign: f64| {
        x.iter()
            .map(|&xm| C::from_polar((sign * alpha * xm).exp(), sign * k * xm))
            .collect()
    };
    (wave(-1.0), wave(1.0))
}

/// The incident and reflected amplitudes (I, R) of waves of wavenumber `k` decaying at
/// `alpha` along their directions of travel ([`decaying_columns`]), fitted to `z` at
/// `x`, and the residual.
pub fn damped_least_squares(x: &[f64], z: &[C], k: f64, alpha: f64) -> Option<(C, C, f64)> {
    let (incident, reflected) = decaying_columns(x, k, alpha);
    let (c, residual) = fit_columns(&[incident, reflected], z)?;
    Some((c[0], c[1], residual))
}

/// The (k, alpha) of least residual of [`damped_least_squares`], k within
/// [`K_FIT_RANGE`] of `k_lin` and alpha within [0, `DECAY_FIT_MAX_OVER_K` k_lin]: a scan
/// on a grid, then golden-section searches along each in turn around the best point.
pub fn fit_damped_wave(x: &[f64], z: &[C], k_lin: f64) -> Option<(f64, f64)> {
    const K_STEPS: usize = 180;
    const ALPHA_STEPS: usize = 50;
    let cost = |k: f64, a: f64| damped_least_squares(x, z, k, a).map_or(f64::INFINITY, |f| f.2);
    let (k_lo, k_hi) = (K_FIT_RANGE.0 * k_lin, K_FIT_RANGE.1 * k_lin);
    let a_hi = DECAY_FIT_MAX_OVER_K * k_lin;
    let (dk, da) = ((k_hi - k_lo) / K_STEPS as f64, a_hi / ALPHA_STEPS as f64);
    let grid = (0..=K_STEPS).flat_map(|i| (0..=ALPHA_STEPS).map(move |j| (i, j)));
    let best = grid
        .map(|(i, j)| (k_lo + i as f64 * dk, j as f64 * da))
        .map(|(k, a)| (k, a, cost(k, a)))
        .filter(|p| p.2.is_finite())
        .min_by(|p, q| p.2.total_cmp(&q.2))?;
    let (mut k, mut a) = (best.0, best.1);
    for _ in 0..4 {
        k = golden_minimum(|v| cost(v, a), (k - dk).max(k_lo), (k + dk).min(k_hi));
        a = golden_minimum(|v| cost(k, v), (a - da).max(0.0), (a + da).min(a_hi));
    }
    Some(if cost(k, a) <= best.2 {
        (k, a)
    } else {
        (best.0, best.1)
    })
}

/// The index of the decay rate among [`wave_jacobian`]'s real parameters.
pub const DECAY_PARAMETER: usize = 5;

/// The covariance of the six real parameters (I, R, k, alpha: [`wave_jacobian`]) of
/// [`damped_least_squares`]'s fit at (`k`, `alpha`) over gauges at `x` with amplitudes
/// `i`, `r` and `residual`, for scatter correlated as `rho`^|m - l| (0 for independent
/// scatter): K_r's error at x = 0 with k's and the decay's own uncertainty in it
/// ([`FitCovariance::kr_standard_error`]), and the decay rate's
/// ([`FitCovariance::parameter_standard_error`] of [`DECAY_PARAMETER`]).
pub fn damped_covariance(
    x: &[f64],
    k: f64,
    alpha: f64,
    (i, r): (C, C),
    residual: f64,
    rho: f64,
) -> Option<FitCovariance> {
    FitCovariance::new(&wave_jacobian(x, k, alpha, (i, r), 6), residual, rho)
}

/// The columns along which the model I A + R B, A_m = e^{-(alpha + ik) x_m},
/// B_m = e^{(alpha + ik) x_m}, moves with its real parameters, the first `parameters` of
/// A, iA, B, iB (the amplitudes), i x (R B - I A) (k) and x (R B - I A) (alpha): 4 for
/// waves of a fixed wavenumber and decay, 5 with k fitted, 6 with the decay fitted too.
pub fn wave_jacobian(
    x: &[f64],
    k: f64,
    alpha: f64,
    (i, r): (C, C),
    parameters: usize,
) -> Vec<Vec<C>> {
    let (a, b) = decaying_columns(x, k, alpha);
    let along_x: Vec<C> = x
        .iter()
        .zip(a.iter().zip(&b))
        .map(|(&xm, (am, bm))| xm * (r * bm - i * am))
        .collect();
    let times_i = |v: &[C]| v.iter().map(|e| C::i() * e).collect::<Vec<C>>();
    let (ia, ib, i_along_x) = (times_i(&a), times_i(&b), times_i(&along_x));
    let mut columns = vec![a, ia, b, ib, i_along_x, along_x];
    columns.truncate(parameters);
    columns
}

/// sum_ml s(m, l) Re(conj(c_j,m) c_l,l) for each pair of `columns` (a real matrix, kept
/// complex for [`solve_complex`]); with s the identity, J^T J of the columns' real form.
pub(crate) fn real_gram(columns: &[Vec<C>], s: impl Fn(usize, usize) -> f64) -> Vec<Vec<f64>> {
    let n = columns.first().map_or(0, Vec::len);
    let pair = |cj: &[C], cl: &[C]| -> f64 {
        (0..n)
            .flat_map(|m| (0..n).map(move |l| (m, l)))
            .map(|(m, l)| s(m, l) * (cj[m].conj() * cl[l]).re)
            .sum()
    };
    columns
        .iter()
        .map(|cj| columns.iter().map(|cl| pair(cj, cl)).collect())
        .collect()
}

/// The inverse of a real symmetric matrix (as [`real_gram`] gives it), row j its j-th
/// column; None where it is singular.
pub(crate) fn real_inverse(gram: &[Vec<f64>]) -> Option<Vec<Vec<f64>>> {
    let p = gram.len();
    let gram: Vec<Vec<C>> = gram
        .iter()
        .map(|row| row.iter().map(|&v| C::new(v, 0.0)).collect())
        .collect();
    (0..p)
        .map(|j| {
            let unit = (0..p)
                .map(|l| C::new(if l == j { 1.0 } else { 0.0 }, 0.0))
                .collect();
            let column = solve_complex(gram.clone(), unit)?;
            Some(column.iter().map(|v| v.re).collect())
        })
        .collect()
}

/// x with a x = b, by Gaussian elimination with partial pivoting; None where a pivot
/// vanishes against the matrix's scale (a singular system).
fn solve_complex(mut a: Vec<Vec<C>>, mut b: Vec<C>) -> Option<Vec<C>> {
    let n = b.len();
    let scale = a.iter().flatten().map(|v| v.norm()).fold(0.0, f64::max);
    for i in 0..n {
        let p = (i..n).max_by(|&r, &s| a[r][i].norm().total_cmp(&a[s][i].norm()))?;
        if a[p][i].norm() <= 1e-12 * scale {
            return None;
        }
        a.swap(i, p);
        b.swap(i, p);
        let (pivot, below) = a.split_at_mut(i + 1);
        let pivot = &pivot[i];
        for (r, row) in below.iter_mut().enumerate() {
            let f = row[i] / pivot[i];
            for (v, p) in row[i..].iter_mut().zip(&pivot[i..]) {
                *v -= f * p;
            }
            let bi = b[i];
            b[i + 1 + r] -= f * bi;
        }
    }
    let mut x = vec![C::default(); n];
    for i in (0..n).rev() {
        let known: C = (i + 1..n).map(|c| a[i][c] * x[c]).sum();
        x[i] = (b[i] - known) / a[i][i];
    }
    Some(x)
}

/// Complex amplitude a - i b of a cos(wt) + b sin(wt) in the record.
pub fn complex_amplitude(t: &[f64], y: &[f64], omega: f64) -> C {
    let (a, b) = first_harmonic(t, y, omega);
    C::new(a, -b)
}

/// Separate incident and reflected waves in the gauge `records` sampled at the times
/// `t`, the gauges at `x` (from the first gauge, increasing in the direction the
/// incident wave travels; two or more), forcing period `period`, gravity `gravity`,
/// depth `depth`. Two gauges: Goda & Suzuki with the linear k; three or more: Mansard &
/// Funke with k fitted per component. The window is the last whole number of periods of
/// the record (the record should start and end on the forcing's phase for the harmonics
/// to fall exactly on components; the samples are used from `t_end - n period`). None if
/// the record holds less than one period, a sample is not finite, or the gauges or
/// parameters are not usable.
pub fn separate(
    t: &[f64],
    records: &[&[f64]],
    x: &[f64],
    period: f64,
    gravity: f64,
    depth: f64,
) -> Option<Separation> {
    assert!(records.len() == x.len() && records.iter().all(|r| r.len() == t.len()));
    let ordered = x.windows(2).all(|w| w[1] > w[0]) && x.iter().all(|v| v.is_finite());
    let period_ok = period.is_finite() && period > 0.0;
    if x.len() < 2 || !ordered || !period_ok || t.len() < 2 {
        return None;
    }
    let (t0, t1) = (t[0], t[t.len() - 1]);
    // the last whole number of periods (a little short still counts, as for the forces)
    let periods = ((t1 - t0) / period + super::PERIOD_SHORTFALL).floor() as usize;
    if periods == 0 {
        return None;
    }
    let start = (t1 - periods as f64 * period).max(t0);
    let w = super::window(t, start - 1e-9 * period, t1);
    let t = &t[w.clone()];
    let records: Vec<&[f64]> = records.iter().map(|r| &r[w.clone()]).collect();
    if records.iter().any(|r| r.iter().any(|v| !v.is_finite())) {
        return None;
    }
    let span = periods as f64 * period;
    let top = (BAND_MAX_F_OVER_F0 * periods as f64).floor() as usize;
    let k1 = LinearWave::new(TAU / period, gravity, depth)?.k;
    let mut components = Vec::new();
    for j in 1..=top {
        let omega = TAU * j as f64 / span;
        let wave = LinearWave::new(omega, gravity, depth)?;
        let z: Vec<C> = records
            .iter()
            .map(|r| complex_amplitude(t, r, omega))
            .collect();
        // the n-th harmonic of the forcing (n >= 2) may be bound to the forcing wave
        let harmonic = j / periods;
        let bound_k = (j % periods == 0 && harmonic >= 2).then_some(harmonic as f64 * k1);
        components.push(component(
            x,
            &z,
            wave.k,
            bound_k,
            j as f64 / periods as f64,
            (x[x.len() - 1] - x[0]) / wave.wavelength,
        ));
    }
    Some(Separation {
        components,
        periods,
    })
}

/// One component from the gauge amplitudes `z` at `x`, the linear wavenumber `k_lin`,
/// and at a harmonic of the forcing the wavenumber `bound_k` of its bound wave.
fn component(
    x: &[f64],
    z: &[C],
    k_lin: f64,
    bound_k: Option<f64>,
    f_over_f0: f64,
    span_over_l: f64,
) -> Component {
    let free_k = if x.len() > 2 {
        fit_wavenumber(x, z, k_lin)
    } else {
        Some(k_lin)
    };
    // with three gauges or more, the bound wavenumber where it fits no worse
    let fit = |k: f64| (k, least_squares(x, z, k));
    let free = free_k.map(fit);
    let bound_fit = bound_k
        .filter(|&kb| x.len() > 2 && well_conditioned(conditioning(x, kb)))
        .map(fit);
    let (chosen, bound) = match (free, bound_fit) {
        (Some(f), Some(b)) if b.1 .2 > f.1 .2 => (Some(f), false),
        (_, Some(b)) => (Some(b), true),
        (f, None) => (f, false),
    };
    let k = chosen.map(|c| c.0);
    let (i, r) = chosen.map_or((C::new(f64::NAN, 0.0), C::new(f64::NAN, 0.0)), |c| {
        (c.1 .0, c.1 .1)
    });
    // I and R, and k where the free one was fitted
    let parameters = if x.len() > 2 && !bound { 5 } else { 4 };
    let (se, kr_correlated) = chosen.map_or((f64::NAN, CorrelatedError::UNREAD), |(k, fit)| {
        waves_kr_errors(x, z, k, fit, parameters)
    });
    let valid = k.is_some_and(|k| well_conditioned(conditioning(x, k)));
    let decaying = (x.len() >= 4 && !bound && valid)
        .then(|| fit_decaying_waves(x, z, k_lin))
        .flatten();
    let fit = decaying.unwrap_or(DecayingFit::UNFITTED);
    let (decay, kr_decaying, kr_decaying_se) = (fit.alpha, fit.kr(), fit.kr_se);
    let kr_decaying_correlated = fit.correlated;
    // the phase lag from the first to the second gauge, on the branch nearest k_lin x_2
    let s = x[1] - x[0];
    let lag = -(z[1] / z[0]).arg();
    let turns = ((k_lin * s - lag) / TAU).round();
    Component {
        f_over_f0,
        spacing_over_wavelength: span_over_l,
        incident: i.norm(),
        reflected: r.norm(),
        phase: (r / i).arg(),
        valid,
        apparent_k_over_linear: (lag + TAU * turns) / (k_lin * s),
        k_over_linear: k.map_or(f64::NAN, |k| k / k_lin),
        bound,
        kr_standard_error: se,
        kr_correlated,
        decay,
        kr_decaying,
        kr_decaying_se,
        kr_decaying_correlated,
    }
}

/// The decaying waves of least residual fitted to `z` at `x` ([`fit_damped_wave`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DecayingFit {
    pub k: f64,
    pub alpha: f64,
    pub incident: C,
    pub reflected: C,
    pub residual: f64,
    /// The standard error of alpha ([`damped_covariance`]).
    pub alpha_se: f64,
    /// That error with the scatter's correlation from gauge to gauge taken in (the
    /// correlation that [`Self::correlated`] reads).
    pub alpha_correlated: CorrelatedError,
    /// The standard error of |R / I| at x = 0 ([`damped_covariance`]).
    pub kr_se: f64,
    /// That error with the scatter's correlation from gauge to gauge taken in.
    pub correlated: CorrelatedError,
}

impl DecayingFit {
    /// What a row that cannot be fitted gives: every number NaN.
    pub const UNFITTED: Self = Self {
        k: f64::NAN,
        alpha: f64::NAN,
        incident: C::new(f64::NAN, 0.0),
        reflected: C::new(0.0, 0.0),
        residual: f64::NAN,
        alpha_se: f64::NAN,
        alpha_correlated: CorrelatedError::UNREAD,
        kr_se: f64::NAN,
        correlated: CorrelatedError::UNREAD,
    };

    /// K_r at x = 0, |R / I|.
    pub fn kr(&self) -> f64 {
        self.reflected.norm() / self.incident.norm()
    }
}

/// [`fit_damped_wave`], then its amplitudes, residual, the standard error of the decay
/// rate and those of K_r (independent and correlated scatter).
pub fn fit_decaying_waves(x: &[f64], z: &[C], k_lin: f64) -> Option<DecayingFit> {
    let (k, alpha) = fit_damped_wave(x, z, k_lin)?;
    let (incident, reflected, residual) = damped_least_squares(x, z, k, alpha)?;
    let waves = (incident, reflected);
    let fitted = wave_jacobian(x, k, alpha, waves, 6);
    let (a, b) = decaying_columns(x, k, alpha);
    let (rho, at_rho) = correlated_covariance((&a, &b), waves, z, &fitted);
    let errors = |c: Option<FitCovariance>| {
        c.map_or((f64::NAN, f64::NAN), |c| {
            c.decaying_errors(incident, reflected)
        })
    };
    let (kr_se, alpha_se) = errors(FitCovariance::new(&fitted, residual, 0.0));
    let (kr_at_rho, alpha_at_rho) = errors(at_rho);
    let correlated = CorrelatedError {
        correlation: rho,
        se: kr_at_rho,
    };
    let alpha_correlated = CorrelatedError {
        correlation: rho,
        se: alpha_at_rho,
    };
    Some(DecayingFit {
        k,
        alpha,
        incident,
        reflected,
        residual,
        alpha_se,
        alpha_correlated,
        kr_se,
        correlated,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// Incident a_i cos(k' x - w t) plus reflected a_r cos(k' x + w t + phase) (x from
    /// the first gauge, k' = k_factor times the linear k) at several frequencies,
    /// sampled unevenly at gauges `x`.
    fn records_at(
        waves: &[(f64, f64, f64, f64)], // (f/f0, a_i, a_r, phase)
        x: &[f64],
        k_factor: f64,
        period: f64,
        g: f64,
        depth: f64,
    ) -> (Vec<f64>, Vec<Vec<f64>>) {
        // uneven times, 6 periods starting at t = 3.3 T
        let mut t = Vec::new();
        let (t0, t1) = (3.3 * period, 9.3 * period);
        let mut s = t0;
        let mut k = 0u64;
        while s < t1 {
            t.push(s);
            k += 1;
            s += period / 400.0 * (0.6 + 0.8 * ((k * 7919 % 97) as f64 / 97.0));
        }
        t.push(t1);
        let eta = |x: f64, ti: f64| -> f64 {
            waves
                .iter()
                .map(|&(f, ai, ar, ph)| {
                    let w = LinearWave::of_period(period / f, g, depth).unwrap();
                    let (k, om) = (k_factor * w.k, w.omega);
                    ai * (k * x - om * ti).cos() + ar * (k * x + om * ti + ph).cos()
                })
                .sum()
        };
        let e = x
            .iter()
            .map(|&xm| t.iter().map(|&ti| eta(xm, ti)).collect())
            .collect();
        (t, e)
    }

    /// `records_at` two gauges `spacing` apart, on linear theory's k.
    fn records(
        waves: &[(f64, f64, f64, f64)],
        spacing: f64,
        period: f64,
        g: f64,
        depth: f64,
    ) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let (t, mut e) = records_at(waves, &[0.0, spacing], 1.0, period, g, depth);
        let e2 = e.pop().unwrap();
        (t, e.pop().unwrap(), e2)
    }

    /// Two gauges `s` apart.
    fn two(
        t: &[f64],
        e1: &[f64],
        e2: &[f64],
        s: f64,
        period: f64,
        g: f64,
        depth: f64,
    ) -> Option<Separation> {
        separate(t, &[e1, e2], &[0.0, s], period, g, depth)
    }

    /// In the study's units: g = 1/0.35^2, depth 7, KC = 3, gauges a quarter of the
    /// forcing wavelength apart.
    fn setup() -> (f64, f64, f64, f64) {
        let (g, depth, period) = (1.0 / 0.35f64.powi(2), 7.0, 3.0);
        let l = LinearWave::of_period(period, g, depth).unwrap().wavelength;
        (g, depth, period, 0.25 * l)
    }

    /// A lone incident wave 10 % longer than linear theory reads as K_r =
    /// |sin((k - k') s/2)| / |sin((k + k') s/2)|, and its apparent wavenumber is k'.
    #[test]
    fn a_wave_off_the_linear_wavenumber_reads_as_reflection() {
        let (g, depth, period, s) = setup();
        let w = LinearWave::of_period(period, g, depth).unwrap();
        let k1 = 0.9 * w.k;
        let mut t = Vec::new();
        for j in 0..=2400 {
            t.push(3.0 * period + j as f64 * 6.0 * period / 2400.0);
        }
        let e1: Vec<f64> = t.iter().map(|&ti| 0.05 * (w.omega * ti).cos()).collect();
        let e2: Vec<f64> = t
            .iter()
            .map(|&ti| 0.05 * (k1 * s - w.omega * ti).cos())
            .collect();
        let sep = two(&t, &e1, &e2, s, period, g, depth).unwrap();
        let f0 = sep.at_forcing().unwrap();
        let want = (0.5 * (w.k - k1) * s).sin().abs() / (0.5 * (w.k + k1) * s).sin().abs();
        assert_relative_eq!(f0.coefficient(), want, max_relative = 1e-3);
        assert!((want - 0.079).abs() < 1e-3, "{want}");
        assert_relative_eq!(f0.apparent_k_over_linear, 0.9, max_relative = 1e-4);
    }

    /// A fitted value (K_r, say) and its standard error from `fit` over `draws` draws
    /// of `exact` with complex noise of variance `v` at each gauge: the draws' mean
    /// value, their standard deviation, and the mean predicted error.
    fn noisy_rows(
        exact: &[C],
        v: f64,
        seed: u64,
        draws: usize,
        fit: impl Fn(&[C]) -> (f64, f64),
    ) -> (f64, f64, f64) {
        let fits = fits_of_noisy_rows(exact, (v, 0.0), seed, draws, fit);
        let (mean, spread) = mean_and_spread(fits.iter().map(|f| f.0));
        let predicted = fits.iter().map(|f| f.1).sum::<f64>() / fits.len() as f64;
        (mean, spread, predicted)
    }

    /// The mean and the standard deviation of `values`.
    fn mean_and_spread(values: impl Iterator<Item = f64>) -> (f64, f64) {
        let v: Vec<f64> = values.collect();
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let spread = (v.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        (mean, spread)
    }

    /// `fit` of each of `draws` draws of `exact` with complex noise correlated from gauge
    /// to gauge as rho^|m - l| (AR(1) along the row, each gauge's variance v; `noise` is
    /// (v, rho)).
    fn fits_of_noisy_rows<T>(
        exact: &[C],
        (v, rho): (f64, f64),
        seed: u64,
        draws: usize,
        fit: impl Fn(&[C]) -> T,
    ) -> Vec<T> {
        let mut seed = seed;
        (0..draws)
            .map(|_| {
                let mut eps = C::default();
                let z: Vec<C> = exact
                    .iter()
                    .enumerate()
                    .map(|(m, e)| {
                        let fresh = crate::analysis::complex_noise(&mut seed, v);
                        eps = if m == 0 {
                            fresh
                        } else {
                            rho * eps + (1.0 - rho * rho).sqrt() * fresh
                        };
                        e + eps
                    })
                    .collect();
                fit(&z)
            })
            .collect()
    }

    /// The standard error of K_r is the spread of K_r over many rows of noisy gauges:
    /// 12 gauges at uneven spacing over half a wavelength (S != 0), K_r 0.1, per-gauge
    /// noise 8 % of the incident amplitude, 4000 draws. The mean predicted error and the
    /// draws' standard deviation agree to the draws' sampling error (about 1-2 %).
    #[test]
    fn the_standard_error_of_kr_is_the_spread_of_kr_over_noisy_rows() {
        let k = TAU / 71.3;
        let x: Vec<f64> = (0..12)
            .map(|m| 3.24 * m as f64 + 0.3 * (m % 3) as f64)
            .collect();
        let (i0, r0) = (C::from_polar(0.017, 0.4), C::from_polar(0.0017, -2.0));
        let exact: Vec<C> = x
            .iter()
            .map(|&xm| i0 * C::from_polar(1.0, -k * xm) + r0 * C::from_polar(1.0, k * xm))
            .collect();
        let v = (0.08f64 * 0.017).powi(2);
        let (mean, spread, predicted) = noisy_rows(&exact, v, 7, 4000, |z| {
            let (i, r, res) = least_squares(&x, z, k);
            (r.norm() / i.norm(), kr_standard_error(&x, k, i, r, res, 4))
        });
        assert_relative_eq!(mean, 0.1, max_relative = 0.05);
        assert_relative_eq!(predicted, spread, max_relative = 0.05);
        // and the closed form at the exact sigma^2 with S = 0 (gauges a quarter
        // wavelength apart): Var K_r = sigma^2 (1 + K_r^2) / (2 n |I|^2)
        let quarter: Vec<f64> = (0..4).map(|m| 71.3 / 4.0 * m as f64).collect();
        let res = 0.5 * v * (2.0 * 4.0 - 4.0);
        let want = (v * (1.0 + 0.01) / (2.0 * 4.0 * i0.norm_sqr())).sqrt();
        let got = kr_standard_error(&quarter, k, i0, r0, res, 4);
        assert_relative_eq!(got, want, max_relative = 1e-9);
        // too few degrees of freedom left: two gauges, or three with k fitted
        assert!(kr_standard_error(&[0.0, 17.8], k, i0, r0, 0.0, 4).is_nan());
        assert!(kr_standard_error(&quarter[..3], k, i0, r0, 1e-6, 5).is_nan());
        assert!(kr_standard_error(&quarter, k, i0, r0, 1e-6, 5).is_finite());
    }

    /// The general form of the error, for the constant-amplitude waves at a fixed k, is
    /// the closed form of [`kr_standard_error`]'s comment at uneven gauges (S != 0); with
    /// k fitted too it is larger, by more than the one degree of freedom fewer.
    #[test]
    fn the_standard_error_of_the_two_waves_is_its_closed_form() {
        let k = TAU / 71.3;
        let x: Vec<f64> = (0..9)
            .map(|m| 4.1 * m as f64 + 0.7 * (m % 2) as f64)
            .collect();
        let (i, r, res) = (C::from_polar(0.02, 0.3), C::from_polar(0.003, 1.9), 2e-6);
        let n = x.len() as f64;
        let s: C = x.iter().map(|&xm| C::from_polar(1.0, 2.0 * k * xm)).sum();
        let det = n * n - s.norm_sqr();
        let (kr, sigma2) = (r.norm() / i.norm(), 2.0 * res / (2.0 * n - 4.0));
        let cross = (s.conj() * C::from_polar(1.0, -(r / i).arg())).re;
        let want =
            (sigma2 / (2.0 * det * i.norm_sqr()) * (n * (1.0 + kr * kr) + 2.0 * kr * cross)).sqrt();
        assert_relative_eq!(
            kr_standard_error(&x, k, i, r, res, 4),
            want,
            max_relative = 1e-12
        );
        let fewer_dof = want * ((2.0 * n - 4.0) / (2.0 * n - 5.0)).sqrt();
        assert!(kr_standard_error(&x, k, i, r, res, 5) > 1.001 * fewer_dof);
    }

    /// The standard errors of K_r and of the decay rate of the damped fit at
    /// (k, alpha) ([`FitCovariance::decaying_errors`]), NaN where it has none.
    fn damped_errors(
        x: &[f64],
        (k, alpha): (f64, f64),
        waves: (C, C),
        residual: f64,
        rho: f64,
    ) -> (f64, f64) {
        damped_covariance(x, k, alpha, waves, residual, rho).map_or((f64::NAN, f64::NAN), |c| {
            c.decaying_errors(waves.0, waves.1)
        })
    }

    /// The row of the tests of decaying waves: k and decay rate, 12 gauges over half a
    /// wavelength, the exact values there of waves with K_r 0.1 at the first gauge, and a
    /// noise variance of (8 % of the incident amplitude)^2.
    fn decaying_row() -> (f64, f64, Vec<f64>, Vec<C>, f64) {
        let (k, alpha) = (TAU / 71.3, 0.008);
        let x: Vec<f64> = (0..12).map(|m| 35.6 / 11.0 * m as f64).collect();
        let (incident, reflected) = decaying_columns(&x, k, alpha);
        let (i0, r0) = (C::from_polar(0.02, -0.6), C::from_polar(0.002, 2.4));
        let exact = incident
            .iter()
            .zip(&reflected)
            .map(|(a, b)| i0 * a + r0 * b)
            .collect();
        (k, alpha, x, exact, (0.08f64 * 0.02).powi(2))
    }

    /// The same for waves that decay along their directions of travel: 12 gauges over
    /// half a wavelength, K_r 0.1 at the first gauge, decay 0.008 per unit length, noise
    /// 8 % of the incident amplitude, 4000 draws fitted at the true k and decay. Fitted
    /// with k and the decay in each of 1000 draws, the error with their uncertainty
    /// taken in ([`damped_covariance`]) is the spread of K_r to the draws'
    /// sampling error (about 2-3 %); the error of the amplitudes alone at the fitted k
    /// and decay, which leaves it out, falls short of it by over 10 %.
    #[test]
    fn the_standard_error_of_the_decaying_waves_is_the_spread_over_noisy_rows() {
        let (k, alpha, x, exact, v) = decaying_row();
        let (mean, spread, predicted) = noisy_rows(&exact, v, 11, 4000, |z| {
            let (i, r, res) = damped_least_squares(&x, z, k, alpha).unwrap();
            let columns = wave_jacobian(&x, k, alpha, (i, r), 4);
            (r.norm() / i.norm(), kr_error(&columns, (i, r), res, 0.0))
        });
        assert_relative_eq!(mean, 0.1, max_relative = 0.05);
        assert_relative_eq!(predicted, spread, max_relative = 0.05);
        let fits = fits_of_noisy_rows(&exact, (v, 0.0), 31, 1000, |z| {
            let f = fit_decaying_waves(&x, z, k).unwrap();
            let amplitudes = wave_jacobian(&x, f.k, f.alpha, (f.incident, f.reflected), 4);
            let amplitudes_only = kr_error(&amplitudes, (f.incident, f.reflected), f.residual, 0.0);
            (f, amplitudes_only)
        });
        let (_, fitted_spread) = mean_and_spread(fits.iter().map(|f| f.0.kr()));
        let mean_of = |e: &dyn Fn(&(DecayingFit, f64)) -> f64| {
            fits.iter().map(e).sum::<f64>() / fits.len() as f64
        };
        let fitted_se = mean_of(&|f| f.0.kr_se);
        let amplitudes_only = mean_of(&|f| f.1);
        assert_relative_eq!(fitted_se, fitted_spread, max_relative = 0.08);
        assert!(
            amplitudes_only < 0.9 * fitted_spread,
            "{amplitudes_only} {fitted_spread}"
        );
        let (i, r, res) = damped_least_squares(&x, &exact, k, alpha).unwrap();
        assert!(damped_errors(&x, (k, alpha), (i, r), res + 1e-8, 0.0).0 > 0.0);
        assert!(damped_errors(&x[..3], (k, alpha), (i, r), 1e-8, 0.0)
            .0
            .is_nan());
    }

    /// Over a quarter wavelength (12 gauges, the span of the study file's rows at KC =
    /// 3), k and the decay fitted in each of 300 draws, decay 0.008 per unit length: with
    /// the noise 2 % of the incident amplitude and K_r 0.03 the error is the spread of
    /// K_r to 10 %; with 8 % and K_r 0.1 it lies above the spread, by up to 35 % (the
    /// fit keeps the decay rate at 0 or more, which narrows the spread of the fitted
    /// parameters below their first-order covariance), and the error of the amplitudes
    /// alone falls short of it by a third or more.
    #[test]
    fn over_a_quarter_wavelength_the_decaying_waves_error_is_the_spread_or_above() {
        let (k, alpha) = (TAU / 71.3, 0.008);
        let x: Vec<f64> = (0..12).map(|m| 71.3 / 44.0 * m as f64).collect();
        let (incident, reflected) = decaying_columns(&x, k, alpha);
        let over_spread = |noise: f64, kr: f64, seed: u64| {
            let (i0, r0) = (C::from_polar(0.02, -0.6), C::from_polar(0.02 * kr, 2.4));
            let exact: Vec<C> = incident
                .iter()
                .zip(&reflected)
                .map(|(a, b)| i0 * a + r0 * b)
                .collect();
            let v = (noise * 0.02f64).powi(2);
            let fits = fits_of_noisy_rows(&exact, (v, 0.0), seed, 300, |z| {
                let f = fit_decaying_waves(&x, z, k).unwrap();
                let amplitudes = wave_jacobian(&x, f.k, f.alpha, (f.incident, f.reflected), 4);
                let alone = kr_error(&amplitudes, (f.incident, f.reflected), f.residual, 0.0);
                (f.kr(), f.kr_se, alone)
            });
            let (_, spread) = mean_and_spread(fits.iter().map(|f| f.0));
            let mean = |e: fn(&(f64, f64, f64)) -> f64| {
                fits.iter().map(e).sum::<f64>() / fits.len() as f64 / spread
            };
            (mean(|f| f.1), mean(|f| f.2))
        };
        let (resolved, _) = over_spread(0.02, 0.03, 41);
        assert_relative_eq!(resolved, 1.0, max_relative = 0.1);
        let (loose, alone) = over_spread(0.08, 0.1, 43);
        assert!((1.0..1.35).contains(&loose), "{loose}");
        assert!(alone < 0.67, "{alone}");
    }

    /// The standard error of the fitted decay rate is the spread of the decay rates that
    /// [`fit_damped_wave`] finds over noisy rows: the row of the previous test (12 gauges
    /// over half a wavelength, K_r 0.1, decay 0.008 per unit length, noise 8 % of the
    /// incident amplitude), k and the decay fitted in each of 400 draws. The mean
    /// predicted error and the draws' standard deviation agree to the draws' sampling
    /// error (about 4 %).
    #[test]
    fn the_standard_error_of_the_decay_rate_is_the_spread_of_fitted_decay_rates() {
        let (k_lin, alpha, x, exact, v) = decaying_row();
        let (mean, spread, predicted) = noisy_rows(&exact, v, 23, 400, |z| {
            let (k, a) = fit_damped_wave(&x, z, k_lin).unwrap();
            let (i, r, res) = damped_least_squares(&x, z, k, a).unwrap();
            (a, damped_errors(&x, (k, a), (i, r), res, 0.0).1)
        });
        assert!((mean - alpha).abs() < 0.2 * spread, "{mean} {spread}");
        assert_relative_eq!(predicted, spread, max_relative = 0.1);
        let (i, r, res) = damped_least_squares(&x, &exact, k_lin, alpha).unwrap();
        assert!(damped_errors(&x[..4], (k_lin, alpha), (i, r), res, 0.0)
            .1
            .is_nan());
    }

    /// With the gauges' scatter correlated along the row (AR(1), rho 0.6), the row of the
    /// previous tests with k and the decay fitted in each of 400 draws: the independent
    /// error of the decay rate falls short of the spread of the fitted rates, the error
    /// at the true rho is that spread, and so is the median of the errors with the
    /// correlation each row's residuals show ([`DecayingFit::alpha_correlated`]), the rho
    /// read averaging within 0.1 of 0.6. But one row of 12 reads rho loosely (about one
    /// in six 0.1 or less, over one in five 0.9 or more), so one row's widened error is
    /// uncertain by a factor of about 2, and the errors' mean lies above the spread.
    /// K_r's errors at the nearest gauge ([`damped_covariance`]) do the same: the
    /// independent one falls short of the spread of K_r, the one at the true rho is that
    /// spread, and so is the widened one's median.
    #[test]
    fn the_decay_rates_error_with_correlated_scatter_is_the_spread_of_fitted_rates() {
        let (k_lin, alpha, x, exact, v) = decaying_row();
        let fits = fits_of_noisy_rows(&exact, (v, 0.6), 29, 400, |z| {
            let f = fit_decaying_waves(&x, z, k_lin).unwrap();
            let waves = (f.incident, f.reflected);
            let (kr_at_true_rho, at_true_rho) =
                damped_errors(&x, (f.k, f.alpha), waves, f.residual, 0.6);
            (f, at_true_rho, kr_at_true_rho)
        });
        let median = |mut v: Vec<f64>| {
            v.sort_by(f64::total_cmp);
            0.5 * (v[v.len() / 2 - 1] + v[v.len() / 2])
        };
        let mean_of = |v: Vec<f64>| v.iter().sum::<f64>() / v.len() as f64;
        let (mean, spread) = mean_and_spread(fits.iter().map(|f| f.0.alpha));
        let independent = mean_of(fits.iter().map(|f| f.0.alpha_se).collect());
        let at_true_rho = mean_of(fits.iter().map(|f| f.1).collect());
        let widened = median(fits.iter().map(|f| f.0.alpha_correlated.se).collect());
        let rho = mean_of(
            fits.iter()
                .map(|f| f.0.alpha_correlated.correlation)
                .collect(),
        );
        assert!((mean - alpha).abs() < 0.2 * spread, "{mean} {spread}");
        assert!(independent < 0.8 * spread, "{independent} {spread}");
        assert_relative_eq!(at_true_rho, spread, max_relative = 0.1);
        assert_relative_eq!(widened, spread, max_relative = 0.12);
        assert!((rho - 0.6).abs() < 0.1, "{rho}");
        let share = |keep: &dyn Fn(f64) -> bool| {
            let n = fits
                .iter()
                .filter(|f| keep(f.0.alpha_correlated.correlation))
                .count();
            n as f64 / fits.len() as f64
        };
        let (low, high) = (share(&|r| r <= 0.1), share(&|r| r >= 0.9));
        // one row in six or more reads rho 0.1 or less, one in five or more 0.9 or more
        assert!(low > 1.0 / 6.0 - 0.02 && high > 0.2, "{low} {high}");
        let (_, kr_spread) = mean_and_spread(fits.iter().map(|f| f.0.kr()));
        let kr_independent = mean_of(fits.iter().map(|f| f.0.kr_se).collect());
        let kr_at_true_rho = mean_of(fits.iter().map(|f| f.2).collect());
        let kr_widened = median(fits.iter().map(|f| f.0.correlated.se).collect());
        assert!(
            kr_independent < 0.6 * kr_spread,
            "{kr_independent} {kr_spread}"
        );
        assert_relative_eq!(kr_at_true_rho, kr_spread, max_relative = 0.1);
        assert_relative_eq!(kr_widened, kr_spread, max_relative = 0.12);
        // at rho = 0 the correlated form is the independent one
        let (i, r, res) = damped_least_squares(&x, &exact, k_lin, alpha).unwrap();
        let res = res + 1e-8;
        assert_relative_eq!(
            damped_errors(&x, (k_lin, alpha), (i, r), res, 0.0).1,
            damped_errors(&x, (k_lin, alpha), (i, r), res, 1e-12).1,
            max_relative = 1e-9
        );
    }

    /// An incident wave that loses amplitude as it travels (e^{-0.008 x}, a wavelength
    /// of 71.3, 12 gauges over 35.6), with nothing reflected: the constant-amplitude
    /// waves read it as K_r = 0.041, the decaying waves as 0 with the decay recovered.
    #[test]
    fn a_wave_that_decays_as_it_travels_reads_as_reflection_unless_its_decay_is_fitted() {
        let (g, depth, period, alpha) = (1.0 / 0.35f64.powi(2), 7.0, 10.0, 0.008);
        let wave = LinearWave::of_period(period, g, depth).unwrap();
        assert_relative_eq!(wave.wavelength, 71.3, max_relative = 1e-3);
        let x: Vec<f64> = (0..12).map(|m| 35.6 / 11.0 * m as f64).collect();
        let t: Vec<f64> = (0..=2000).map(|j| 50.0 + 0.025 * j as f64).collect();
        let e: Vec<Vec<f64>> = x
            .iter()
            .map(|&xm| {
                let a = 0.02 * (-alpha * xm).exp();
                t.iter()
                    .map(|&ti| a * (wave.k * xm - wave.omega * ti).cos())
                    .collect()
            })
            .collect();
        let records: Vec<&[f64]> = e.iter().map(|r| r.as_slice()).collect();
        let sep = separate(&t, &records, &x, period, g, depth).unwrap();
        let f0 = sep.at_forcing().unwrap();
        assert!((f0.coefficient() - 0.041).abs() < 0.0005, "{f0:?}");
        assert!(f0.kr_decaying < 1e-5, "{f0:?}");
        assert_relative_eq!(f0.decay, alpha, max_relative = 1e-4);
        // with three gauges the decaying waves are not fitted
        let sep = separate(&t, &records[..3], &x[..3], period, g, depth).unwrap();
        assert!(sep.at_forcing().unwrap().kr_decaying.is_nan());
    }

    #[test]
    fn known_reflection_is_recovered_exactly() {
        let (g, depth, period, s) = setup();
        // K_r 0.2 at f0 with a phase of 1.1 rad, 0.5 at 1.5 f0 (a component between the
        // harmonics), and a wave of 2 f0 with K_r 0.1
        let waves = [
            (1.0, 0.05, 0.01, 1.1),
            (1.5, 0.02, 0.01, -0.4),
            (2.0, 0.03, 0.003, 2.0),
        ];
        let (t, e1, e2) = records(&waves, s, period, g, depth);
        let sep = two(&t, &e1, &e2, s, period, g, depth).unwrap();
        assert_eq!(sep.periods, 6);
        let f0 = sep.at_forcing().unwrap();
        // the linear interpolant of 400 samples a period: error ~ (w dt)^2 / 12 = 2e-5
        assert_relative_eq!(f0.incident, 0.05, max_relative = 1e-4);
        assert_relative_eq!(f0.reflected, 0.01, max_relative = 1e-4);
        assert_relative_eq!(sep.kr_forcing(), 0.2, max_relative = 2e-4);
        // reflected a_r cos(kx + wt + ph) = Re[a_r e^{i ph} e^{ikx} e^{iwt}];
        // incident a_i cos(kx - wt) = Re[a_i e^{-ikx} e^{iwt}]: arg(R/I) = ph
        assert!((f0.phase - 1.1).abs() < 1e-4, "{}", f0.phase);
        for &(f, ai, ar, ph) in &waves[1..] {
            let c = sep
                .components
                .iter()
                .find(|c| (c.f_over_f0 - f).abs() < 1e-9)
                .unwrap();
            assert_relative_eq!(c.incident, ai, max_relative = 1e-3);
            assert_relative_eq!(c.reflected, ar, max_relative = 1e-3);
            assert!((c.phase - ph).abs() < 1e-3, "{f}: {}", c.phase);
        }
        // every other component is empty
        let others = sep
            .components
            .iter()
            .filter(|c| waves.iter().all(|w| (w.0 - c.f_over_f0).abs() > 1e-9));
        for c in others {
            assert!(c.incident < 1e-5 && c.reflected < 1e-5, "{c:?}");
        }
        // energy weighting over the valid components
        let valid: Vec<_> = waves
            .iter()
            .filter(|w| {
                spacing_is_valid(
                    s / LinearWave::of_period(period / w.0, g, depth)
                        .unwrap()
                        .wavelength,
                )
            })
            .collect();
        assert!(valid.len() >= 2, "{valid:?}");
        let r: f64 = valid.iter().map(|w| w.2 * w.2).sum();
        let i: f64 = valid.iter().map(|w| w.1 * w.1).sum();
        assert_relative_eq!(sep.kr_band(), (r / i).sqrt(), max_relative = 1e-3);
    }

    #[test]
    fn a_progressive_wave_has_no_reflection() {
        let (g, depth, period, s) = setup();
        let (t, e1, e2) = records(
            &[(1.0, 0.1, 0.0, 0.0), (2.0, 0.02, 0.0, 0.0)],
            s,
            period,
            g,
            depth,
        );
        let sep = two(&t, &e1, &e2, s, period, g, depth).unwrap();
        assert!(sep.kr_forcing() < 1e-4, "{}", sep.kr_forcing());
        assert!(sep.kr_band() < 1e-4, "{}", sep.kr_band());
        assert_relative_eq!(sep.at_forcing().unwrap().incident, 0.1, max_relative = 1e-4);
        // the same wave read with the gauges the other way round is wholly "reflected"
        let back = two(&t, &e2, &e1, s, period, g, depth).unwrap();
        assert!(back.kr_forcing() > 1e3, "{}", back.kr_forcing());
    }

    #[test]
    fn the_validity_band_avoids_half_wavelength_spacings() {
        assert!(spacing_is_valid(0.25) && spacing_is_valid(0.05) && spacing_is_valid(0.45));
        assert!(spacing_is_valid(0.75) && spacing_is_valid(0.55));
        assert!(!spacing_is_valid(0.5) && !spacing_is_valid(0.52) && !spacing_is_valid(0.02));
        assert!(!spacing_is_valid(1.0) && !spacing_is_valid(0.97));
        // gauges half a forcing wavelength apart: no valid component at f0
        let (g, depth, period, s) = setup();
        let (t, e1, e2) = records(&[(1.0, 0.1, 0.02, 0.0)], 2.0 * s, period, g, depth);
        let sep = two(&t, &e1, &e2, 2.0 * s, period, g, depth).unwrap();
        assert!(sep.at_forcing().is_none() && sep.kr_forcing().is_nan());
    }

    #[test]
    fn short_or_broken_records_give_none() {
        let (g, depth, period, s) = setup();
        let t = [0.0, 0.5 * period];
        assert!(two(&t, &[0.0, 0.1], &[0.0, 0.1], s, period, g, depth).is_none());
        let t = [0.0, 0.5 * period, period];
        let bad = [0.0, f64::NAN, 0.0];
        assert!(two(&t, &bad, &[0.0; 3], s, period, g, depth).is_none());
        assert!(two(&t, &[0.0; 3], &[0.0; 3], 0.0, period, g, depth).is_none());
    }

    /// Mansard & Funke's layout: gauges at 0, L/10 and L/4.
    fn three_gauges() -> (f64, f64, f64, [f64; 3]) {
        let (g, depth, period, s) = setup();
        (g, depth, period, [0.0, 0.4 * s, s])
    }

    /// A wave train 10 % longer than linear theory, with K_r 0.2 at f0 and 0.1 at 2 f0,
    /// is recovered by three gauges with k fitted; two gauges misread it.
    #[test]
    fn three_gauges_fit_the_wavenumber_of_a_wave_off_linear_theory() {
        let (g, depth, period, x) = three_gauges();
        let waves = [(1.0, 0.05, 0.01, 1.1), (2.0, 0.03, 0.003, 2.0)];
        let (t, e) = records_at(&waves, &x, 0.9, period, g, depth);
        let rec: Vec<&[f64]> = e.iter().map(Vec::as_slice).collect();
        let sep = separate(&t, &rec, &x, period, g, depth).unwrap();
        let f0 = sep.at_forcing().unwrap();
        assert_relative_eq!(f0.k_over_linear, 0.9, max_relative = 1e-4);
        assert_relative_eq!(f0.incident, 0.05, max_relative = 1e-3);
        assert_relative_eq!(f0.coefficient(), 0.2, max_relative = 2e-3);
        assert!((f0.phase - 1.1).abs() < 1e-3, "{}", f0.phase);
        let c2 = sep.at_harmonic(2).unwrap();
        assert_relative_eq!(c2.f_over_f0, 2.0);
        assert_relative_eq!(c2.incident, 0.03, max_relative = 1e-3);
        assert_relative_eq!(c2.k_over_linear, 0.9, max_relative = 1e-3);
        assert_relative_eq!(c2.coefficient(), 0.1, max_relative = 1e-2);
        assert!(!c2.bound && !f0.bound);
        // the first and last gauge alone, with the linear k, read another K_r
        let pair = separate(&t, &[rec[0], rec[2]], &[0.0, x[2]], period, g, depth).unwrap();
        let off = pair.kr_forcing();
        assert!((off - 0.2).abs() > 0.02, "{off}");
        assert_eq!(pair.at_forcing().unwrap().k_over_linear, 1.0);
    }

    /// A lone incident wave off linear theory reads K_r = 0 with three gauges, where two
    /// read |sin((k - k') s/2)| / |sin((k + k') s/2)| (the test above it).
    #[test]
    fn three_gauges_read_no_reflection_in_a_lone_wave_off_linear_theory() {
        let (g, depth, period, x) = three_gauges();
        for factor in [0.8, 0.87, 1.0, 1.2] {
            let (t, e) = records_at(&[(1.0, 0.05, 0.0, 0.0)], &x, factor, period, g, depth);
            let rec: Vec<&[f64]> = e.iter().map(Vec::as_slice).collect();
            let f0 = *separate(&t, &rec, &x, period, g, depth)
                .unwrap()
                .at_forcing()
                .unwrap();
            assert!(f0.coefficient() < 1e-3, "{factor}: {}", f0.coefficient());
            assert_relative_eq!(f0.k_over_linear, factor, max_relative = 1e-4);
            assert_relative_eq!(f0.apparent_k_over_linear, factor, max_relative = 1e-4);
        }
    }

    /// A second harmonic bound to the forcing wave (wavenumber 2 k_1, half the free one
    /// in this deep water) is marked bound, separated at 2 k_1 (no reflected part) and
    /// left out of the band, whose K_r is then that of f0; as free waves it would read
    /// a large K_r.
    #[test]
    fn three_gauges_tell_a_bound_harmonic_from_a_free_wave() {
        let (g, depth, period, x) = three_gauges();
        let w1 = LinearWave::of_period(period, g, depth).unwrap();
        let w2 = LinearWave::of_period(0.5 * period, g, depth).unwrap();
        let ratio = 2.0 * w1.k / w2.k;
        assert!(ratio < K_FIT_RANGE.0, "{ratio}");
        let (t, mut e) = records_at(&[(1.0, 0.05, 0.01, 1.1)], &x, 1.0, period, g, depth);
        for (em, &xm) in e.iter_mut().zip(&x) {
            for (v, &ti) in em.iter_mut().zip(&t) {
                *v += 0.01 * (2.0 * w1.k * xm - 2.0 * w1.omega * ti).cos();
            }
        }
        let rec: Vec<&[f64]> = e.iter().map(Vec::as_slice).collect();
        let sep = separate(&t, &rec, &x, period, g, depth).unwrap();
        let c2 = sep.at_harmonic(2).unwrap();
        assert!(c2.bound);
        assert_relative_eq!(c2.k_over_linear, ratio, max_relative = 1e-12);
        assert_relative_eq!(c2.incident, 0.01, max_relative = 1e-3);
        assert!(c2.coefficient() < 1e-3, "{}", c2.coefficient());
        assert!(!sep.at_forcing().unwrap().bound);
        assert_relative_eq!(sep.kr_band(), 0.2, max_relative = 2e-3);
        // read as free waves of the fitted k, the bound harmonic is mostly "reflected"
        let z: Vec<C> = x
            .iter()
            .map(|&xm| C::from_polar(0.01, -2.0 * w1.k * xm))
            .collect();
        let kf = fit_wavenumber(&x, &z, w2.k).unwrap();
        let (i, r, _) = least_squares(&x, &z, kf);
        assert!(r.norm() / i.norm() > 0.3, "{}", r.norm() / i.norm());
    }

    /// With two gauges the least squares is the exact solution, and the conditioning is
    /// sin^2 ks.
    #[test]
    fn two_gauge_least_squares_is_goda_and_suzukis_solution() {
        let (k, s) = (0.7, 2.1);
        let (i0, r0) = (C::new(0.3, -0.2), C::new(-0.05, 0.04));
        let z = [
            i0 + r0,
            i0 * C::from_polar(1.0, -k * s) + r0 * C::from_polar(1.0, k * s),
        ];
        let (i, r, res) = least_squares(&[0.0, s], &z, k);
        assert!((i - i0).norm() < 1e-12 && (r - r0).norm() < 1e-12 && res < 1e-24);
        // Goda & Suzuki's closed form
        let d = C::new(0.0, 2.0 * (k * s).sin());
        let gs = (z[0] * C::from_polar(1.0, k * s) - z[1]) / d;
        assert!((gs - i0).norm() < 1e-12);
        assert_relative_eq!(
            conditioning(&[0.0, s], k),
            (k * s).sin().powi(2),
            epsilon = 1e-12
        );
        // Mansard & Funke's layout is well conditioned where a pair 0.5 L apart is not
        let l = TAU / k;
        assert!(conditioning(&[0.0, 0.5 * l], k) < 1e-20);
        assert!(well_conditioned(conditioning(&[0.0, 0.2 * l, 0.5 * l], k)));
        // in wavelengths: the same as Goda & Suzuki's band for two gauges
        for s_over_l in [0.02, 0.05, 0.25, 0.45, 0.5, 0.55, 0.97] {
            assert_eq!(
                gauges_are_valid(&[0.0, s_over_l]),
                spacing_is_valid(s_over_l)
            );
        }
        assert!(gauges_are_valid(&[0.0, 0.1, 0.25]) && gauges_are_valid(&[0.0, 0.25, 0.5]));
        assert!(!gauges_are_valid(&[0.0, 0.5, 1.0]));
    }

    #[test]
    fn unordered_or_single_gauges_give_none() {
        let (g, depth, period, s) = setup();
        let (t, e1, e2) = records(&[(1.0, 0.1, 0.0, 0.0)], s, period, g, depth);
        assert!(separate(&t, &[&e1], &[0.0], period, g, depth).is_none());
        assert!(separate(&t, &[&e1, &e2], &[s, 0.0], period, g, depth).is_none());
        assert!(separate(&t, &[&e1, &e2], &[0.0, 0.0], period, g, depth).is_none());
    }
}

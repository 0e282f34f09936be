//! Linear (Airy) water waves: the dispersion relation omega^2 = g k tanh(k h) solved for
//! the wave number k, and the wavelength, phase speed and group speed that follow.
//!
//! In the case units (D = 1, U = 1) gravity is g = 1/Fr^2 and the forcing period is
//! T = KC, so a wave at the forcing frequency has omega = 2 pi / KC
//! (docs/method-notes.md, "Units").

use std::f64::consts::TAU;

/// One linear wave train: its frequency, the medium and what the dispersion relation gives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearWave {
    /// Angular frequency omega.
    pub omega: f64,
    /// Gravity g (positive).
    pub gravity: f64,
    /// Still-water depth h (may be infinite: deep water).
    pub depth: f64,
    /// Wave number k, the positive root of omega^2 = g k tanh(k h).
    pub k: f64,
    /// Wavelength 2 pi / k.
    pub wavelength: f64,
    /// Phase speed omega / k.
    pub phase_speed: f64,
    /// Group speed d omega / d k = (c / 2) (1 + 2 k h / sinh(2 k h)).
    pub group_speed: f64,
}

/// The spatial decay rate of a linear wave's amplitude, a in `a(x) = a(0) e^(-a x)`, from
/// the energy that viscosity takes out of it over a period against the energy flux
/// E c_g (E = rho g a^2 / 2) that carries it along (Lamb 1932, arts. 348-349; laminar
/// flow throughout, so a lower bound for a real tank's).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaminarDecay {
    /// By the irrotational motion in the body of the liquid, 2 mu |grad grad phi|^2 over
    /// the depth: the amplitude decays at 2 nu k^2 in time at any depth, 2 nu k^2 / c_g
    /// in space.
    pub interior: f64,
    /// By the Stokes layer at a no-slip bed, mu U_b^2 / (2 delta) per unit area with
    /// delta = sqrt(2 nu / omega) and U_b = a omega / sinh(k h) the velocity just above
    /// it: 2 k^2 sqrt(nu / (2 omega)) / (2 k h + sinh(2 k h)); 0 in deep water.
    pub bed: f64,
}

impl LaminarDecay {
    /// Both together.
    pub fn total(&self) -> f64 {
        self.interior + self.bed
    }
}

/// `x` with `x tanh x = y` (`y > 0`), by Newton's method from Eckart's (1952)
/// approximation `x = y / sqrt(tanh y)`, which is exact in both limits (x = sqrt(y) for
/// small y, x = y for large y) and within 5 % in between; F(x) = x tanh x - y is
/// increasing, and the iteration is kept positive.
fn dimensionless_root(y: f64) -> f64 {
    let mut x = y / y.tanh().sqrt();
    for _ in 0..60 {
        let t = x.tanh();
        let f = x * t - y;
        let df = t + x * (1.0 - t * t);
        let next = (x - f / df).max(0.5 * x);
        let done = (next - x).abs() <= 1e-15 * next;
        x = next;
        if done {
            break;
        }
    }
    x
}

impl LinearWave {
    /// The linear wave of angular frequency `omega` in water of depth `depth` under
    /// gravity `gravity`; `depth = f64::INFINITY` is deep water. None unless omega and
    /// gravity are positive and finite and the depth positive.
    pub fn new(omega: f64, gravity: f64, depth: f64) -> Option<LinearWave> {
        let finite_positive = |v: f64| v.is_finite() && v > 0.0;
        if !(finite_positive(omega) && finite_positive(gravity)) || depth.is_nan() || depth <= 0.0 {
            return None;
        }
        let deep_k = omega * omega / gravity;
        let k = if depth.is_infinite() {
            deep_k
        } else {
            dimensionless_root(deep_k * depth) / depth
        };
        let phase_speed = omega / k;
        let kh2 = 2.0 * k * depth;
        // 2kh / sinh(2kh): 1 at kh = 0, 0 in deep water (and for an infinite depth)
        let ratio = if depth.is_infinite() {
            0.0
        } else if kh2 < 1e-8 {
            1.0
        } else {
            kh2 / kh2.sinh()
        };
        Some(LinearWave {
            omega,
            gravity,
            depth,
            k,
            wavelength: TAU / k,
            phase_speed,
            group_speed: 0.5 * phase_speed * (1.0 + ratio),
        })
    }

    /// How fast this wave's amplitude falls off along its way in a liquid of kinematic
    /// viscosity `nu` over a no-slip bed, by linear theory's laminar dissipation
    /// ([`LaminarDecay`]).
    pub fn laminar_decay(&self, nu: f64) -> LaminarDecay {
        let k2 = self.k * self.k;
        let kh2 = 2.0 * self.k * self.depth;
        LaminarDecay {
            interior: 2.0 * nu * k2 / self.group_speed,
            // an infinite depth (or sinh overflowing) divides by infinity: 0 at the bed
            bed: 2.0 * k2 * (nu / (2.0 * self.omega)).sqrt() / (kh2 + kh2.sinh()),
        }
    }

    /// The linear wave of period `period` (see [`LinearWave::new`]).
    pub fn of_period(period: f64, gravity: f64, depth: f64) -> Option<LinearWave> {
        if !(period.is_finite() && period > 0.0) {
            return None;
        }
        LinearWave::new(TAU / period, gravity, depth)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn deep_water_wavelength_is_g_t_squared_over_two_pi() {
        let (g, t) = (9.81, 4.0);
        let deep = g * t * t / TAU;
        // infinite depth: exact
        let w = LinearWave::of_period(t, g, f64::INFINITY).unwrap();
        assert_relative_eq!(w.wavelength, deep, max_relative = 1e-15);
        assert_relative_eq!(w.group_speed, 0.5 * w.phase_speed, max_relative = 1e-15);
        // depth 10 wavelengths: tanh(kh) = 1 to rounding
        let w = LinearWave::of_period(t, g, 10.0 * deep).unwrap();
        assert_relative_eq!(w.wavelength, deep, max_relative = 1e-14);
        assert_relative_eq!(w.phase_speed, g * t / TAU, max_relative = 1e-14);
        assert_relative_eq!(w.group_speed, 0.5 * w.phase_speed, max_relative = 1e-12);
    }

    #[test]
    fn shallow_water_speed_is_sqrt_g_h() {
        let (g, h) = (9.81, 0.5);
        // a period of 20000 s in 0.5 m: kh = 7e-5, c = sqrt(gh) (1 - (kh)^2 / 6)
        let w = LinearWave::of_period(20000.0, g, h).unwrap();
        let c = (g * h).sqrt();
        assert_relative_eq!(w.phase_speed, c, max_relative = 1e-8);
        assert_relative_eq!(w.group_speed, c, max_relative = 1e-8);
        assert_relative_eq!(w.wavelength, c * 20000.0, max_relative = 1e-8);
    }

    /// The relation itself holds to rounding from very shallow to very deep water.
    #[test]
    fn the_root_satisfies_the_dispersion_relation_at_every_depth() {
        let g = 8.0;
        for e in -8..=4 {
            let h = 10f64.powi(e);
            for omega in [1e-3, 0.3, 1.0, 7.0, 300.0] {
                let w = LinearWave::new(omega, g, h).unwrap();
                let lhs = g * w.k * (w.k * h).tanh();
                assert_relative_eq!(lhs, omega * omega, max_relative = 1e-13);
                assert!(w.group_speed <= w.phase_speed * (1.0 + 1e-15));
                assert!(w.group_speed >= 0.5 * w.phase_speed * (1.0 - 1e-15));
            }
        }
    }

    /// Shore Protection Manual (CERC 1984), Table C-1: at d/L0 = 0.1 (L0 the deep-water
    /// wavelength) d/L = 0.1410 and tanh(2 pi d/L) = 0.7093.
    #[test]
    fn tabulated_intermediate_depth() {
        let (g, t) = (9.81, 8.0);
        let l0 = g * t * t / TAU;
        let w = LinearWave::of_period(t, g, 0.1 * l0).unwrap();
        let d_over_l = 0.1 * l0 / w.wavelength;
        assert!((d_over_l - 0.1410).abs() < 5e-5, "{d_over_l}");
        assert!(((w.k * w.depth).tanh() - 0.7093).abs() < 5e-5);
    }

    /// Deep water: nothing moves at the bed, and the interior's 2 nu k^2 in time over
    /// c_g = omega / (2 k) is 4 nu k^3 / omega in space (Lamb 1932, art. 348).
    #[test]
    fn deep_water_decays_at_four_nu_k_cubed_over_omega() {
        let (nu, g, omega) = (1e-2, 8.0, 2.0);
        let w = LinearWave::new(omega, g, f64::INFINITY).unwrap();
        let d = w.laminar_decay(nu);
        assert_eq!(d.bed, 0.0);
        let k = omega * omega / g;
        assert_relative_eq!(
            d.interior,
            4.0 * nu * k.powi(3) / omega,
            max_relative = 1e-14
        );
        // 30 wavelengths deep: the bed's share is below rounding of the interior's
        let w = LinearWave::new(omega, g, 30.0 * w.wavelength).unwrap();
        assert!(w.laminar_decay(nu).bed < 1e-16 * d.interior);
    }

    /// Shallow water: the bed's Stokes layer damps the amplitude at sqrt(nu omega / 2)
    /// / (2 h) in time (Lamb 1932, art. 348), over c = sqrt(g h) in space, far above
    /// the interior's 2 nu k^2 / c.
    #[test]
    fn shallow_water_decays_by_the_bed_layer() {
        let (nu, g, h) = (1e-6, 9.81, 0.5);
        let w = LinearWave::of_period(20000.0, g, h).unwrap();
        let d = w.laminar_decay(nu);
        let temporal = (nu * w.omega / 2.0).sqrt() / (2.0 * h);
        assert_relative_eq!(d.bed, temporal / (g * h).sqrt(), max_relative = 1e-7);
        assert_relative_eq!(
            d.interior,
            2.0 * nu * w.k * w.k / (g * h).sqrt(),
            max_relative = 1e-7
        );
        assert!(d.bed > 1e3 * d.interior);
        assert_relative_eq!(d.total(), d.bed + d.interior);
    }

    /// The closed forms against the energy balance done by quadrature at an intermediate
    /// depth (kh = 0.62, the study's KC = 10): the viscous dissipation of the potential
    /// flow phi = A cosh k(y + h) cos(kx - omega t), 2 nu <|grad grad phi|^2> over the
    /// depth, and of the Stokes layer u = U_b (cos(omega t) - e^(-z/delta) cos(omega t -
    /// z/delta)) at the bed, nu <(du/dz)^2> over its thickness, both averaged over a
    /// period, over twice the energy flux g a^2 / 2 c_g (a = A omega cosh(kh) / g).
    #[test]
    fn the_decay_is_the_dissipation_over_the_energy_flux() {
        let (nu, g, h) = (0.01, 1.0 / (0.35 * 0.35), 7.0);
        let w = LinearWave::of_period(10.0, g, h).unwrap();
        let (k, omega) = (w.k, w.omega);
        let big_a = 0.3;
        let a = big_a * omega * (k * h).cosh() / g;
        // the midpoint rule: exact in time for these squares of harmonics, to about
        // 1e-5 over the depth
        let (nt, ny) = (16, 4000);
        let mean_over_period = |f: &dyn Fn(f64) -> f64| {
            let dt = TAU / omega / nt as f64;
            (0..nt).map(|i| f((i as f64 + 0.5) * dt)).sum::<f64>() / nt as f64
        };
        let depth_integral = |f: &dyn Fn(f64) -> f64, from: f64, to: f64| {
            let dy = (to - from) / ny as f64;
            (0..ny)
                .map(|i| f(from + (i as f64 + 0.5) * dy))
                .sum::<f64>()
                * dy
        };
        // at x = 0: phi_xx = -k^2 C cos, phi_yy = k^2 C cos, phi_xy = k^2 S sin
        let interior = depth_integral(
            &|y| {
                let (c, s) = ((k * (y + h)).cosh(), (k * (y + h)).sinh());
                mean_over_period(&|t| {
                    let (ph_xx, ph_xy) = (
                        -k * k * c * (omega * t).cos(),
                        k * k * s * (omega * t).sin(),
                    );
                    2.0 * nu * big_a * big_a * (2.0 * ph_xx * ph_xx + 2.0 * ph_xy * ph_xy)
                })
            },
            -h,
            0.0,
        );
        let (u_b, delta) = (a * omega / (k * h).sinh(), (2.0 * nu / omega).sqrt());
        let bed = depth_integral(
            &|z| {
                let e = (-z / delta).exp();
                mean_over_period(&|t| {
                    let p = omega * t - z / delta;
                    let du_dz = u_b * e / delta * (p.cos() - p.sin());
                    nu * du_dz * du_dz
                })
            },
            0.0,
            30.0 * delta,
        );
        let flux = 0.5 * g * a * a * w.group_speed;
        let d = w.laminar_decay(nu);
        assert_relative_eq!(d.interior, interior / (2.0 * flux), max_relative = 1e-6);
        assert_relative_eq!(d.bed, bed / (2.0 * flux), max_relative = 1e-4);
    }

    #[test]
    fn bad_input_gives_none() {
        assert!(LinearWave::new(0.0, 9.81, 1.0).is_none());
        assert!(LinearWave::new(1.0, -9.81, 1.0).is_none());
        assert!(LinearWave::new(1.0, 9.81, 0.0).is_none());
        assert!(LinearWave::new(f64::NAN, 9.81, 1.0).is_none());
        assert!(LinearWave::of_period(-1.0, 9.81, 1.0).is_none());
    }

    /// The case units of the paper's free-surface study: g = 1/0.35^2, depth 7 D,
    /// T = KC D/U. The wavelengths are about 12, 47 and 71 D at KC = 3, 7, 10.
    #[test]
    fn study_wavelengths() {
        let g = 1.0 / (0.35 * 0.35);
        let l = |kc: f64| LinearWave::of_period(kc, g, 7.0).unwrap().wavelength;
        assert!((l(3.0) - 12.0).abs() < 0.5, "{}", l(3.0));
        assert!((l(7.0) - 47.0).abs() < 0.5, "{}", l(7.0));
        assert!((l(10.0) - 71.0).abs() < 0.5, "{}", l(10.0));
    }
}

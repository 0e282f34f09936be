//! Damping layers (Mayer et al. 1998, with the decay function of Fuhrman et al. 2006):
//! in a layer of width L_z in front of a vertical end wall, after every time step
//!   u <- Gamma(s) u,   Gamma(s) = 1 - (exp(s^3.5) - 1) / (exp(1) - 1),
//! with s = 0 at the layer's inner edge and s = 1 at the wall (far-field velocity zero).
//! That is the paper's form (`Strength::PerStep`). Its damping rate, -ln Gamma(s) / dt,
//! grows as the time step shrinks: at a few thousand steps per wave period most of the
//! layer holds the water still and reflects like a wall. `Strength::Rate(r)` makes the
//! layer a relaxation per unit time with the same profile,
//!   du/dt = -r (1 - Gamma(s)) u,   so per step  u <- exp(-r dt (1 - Gamma(s))) u,
//! the same whatever the time step (docs/method-notes.md, "Damping layers").
//! In a periodic cell the same layers, on both sides of each periodic seam, hold the far
//! field at rest and absorb the sound waves a closed periodic cell would keep.

use crate::particles::{Kind, Particles};
use rayon::prelude::*;

/// A damping layer between `inner` (s = 0) and `wall` (s = 1) along the coordinate
/// `axis` (0: x, 1: y); `wall` may be on either side of `inner`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct DampingLayer {
    pub axis: usize,
    pub inner: f64,
    pub wall: f64,
    pub strength: Strength,
}

/// How hard a layer damps.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub enum Strength {
    /// u <- Gamma(s) u after every step, whatever its length (the paper's form).
    PerStep,
    /// du/dt = -r (1 - Gamma(s)) u: relaxation at rate r (per unit time) at the wall.
    Rate(f64),
}

/// Gamma(s) of Fuhrman et al. (2006); 1 for s <= 0, 0 for s >= 1.
#[inline]
pub fn decay(s: f64) -> f64 {
    1.0 - ramp(s)
}

/// 1 - Gamma(s) = (exp(s^3.5) - 1) / (e - 1): the layer's profile, 0 at its inner edge,
/// 1 at the wall.
#[inline]
pub fn ramp(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    ((s.powf(3.5)).exp() - 1.0) / (std::f64::consts::E - 1.0)
}

impl DampingLayer {
    /// The two layers of width `width` at the ends [0, length] of `axis`.
    pub fn pair(axis: usize, length: f64, width: f64, strength: Strength) -> [DampingLayer; 2] {
        [
            DampingLayer {
                axis,
                inner: width,
                wall: 0.0,
                strength,
            },
            DampingLayer {
                axis,
                inner: length - width,
                wall: length,
                strength,
            },
        ]
    }

    /// A relaxation du/dt = -r u of every fluid particle, wherever it is: a layer whose
    /// inner edge and wall both lie below any coordinate (s > 1 everywhere, where the
    /// profile is 1). Used while the liquid settles (`Solver::step_with`).
    pub fn everywhere(rate: f64) -> DampingLayer {
        DampingLayer {
            axis: 0,
            inner: -3.0e30,
            wall: -1.0e30,
            strength: Strength::Rate(rate),
        }
    }

    /// The factor a step of length `dt` applies to the velocity of a fluid particle at
    /// `x` (its coordinate along the layer's axis); 1 outside the layer.
    #[inline]
    pub fn factor(&self, x: f64, dt: f64) -> f64 {
        let s = self.s(x);
        if s <= 0.0 {
            return 1.0;
        }
        match self.strength {
            Strength::PerStep => decay(s),
            Strength::Rate(r) => (-r * dt * ramp(s)).exp(),
        }
    }

    /// s for a coordinate along the layer's axis (negative outside the layer on the
    /// fluid side).
    #[inline]
    pub fn s(&self, x: f64) -> f64 {
        (x - self.inner) / (self.wall - self.inner)
    }
}

/// Apply every layer to the fluid particles, after a step of length `dt`.
pub fn apply_damping(particles: &mut Particles, layers: &[DampingLayer], dt: f64) {
    if layers.is_empty() {
        return;
    }
    let (x, kind) = (&particles.x, &particles.kind);
    particles.v.par_iter_mut().enumerate().for_each(|(i, v)| {
        if kind[i] != Kind::Fluid {
            return;
        }
        for l in layers {
            let f = l.factor(x[i][l.axis], dt);
            if f != 1.0 {
                *v *= f;
            }
        }
    });
}

/// The reflection coefficient of a layer for a linear long wave (shallow water, no
/// dispersion) at angular frequency omega, in units where the wavelength and the period
/// are 1: the layer is `width` wavelengths wide in front of a wall, and damps the
/// velocity at the rate `rate(s)` (in units of omega) at s in [0, 1]. It integrates
///   eta' = (lambda - i omega) q,   q' = -i omega eta   (q = -u/g; c = 1)
/// from the wall (q = 0) to the inner edge, and splits eta there into the wave going in
/// and the one coming back. A model of what the profile does, not of the SPH flow: it
/// leaves out dispersion and the layer's effect on the particles' spacing.
pub fn long_wave_reflection(rate: impl Fn(f64) -> f64, width: f64) -> f64 {
    use realfft::num_complex::Complex64 as C;
    let omega = std::f64::consts::TAU;
    let i = C::new(0.0, 1.0);
    let slope = |x: f64, eta: C, q: C| {
        let lambda = omega * rate((x / width).clamp(0.0, 1.0));
        ((lambda - i * omega) * q, -i * omega * eta)
    };
    // fine steps: the paper layer's rate grows like -ln(1 - s) at the wall
    let steps = (1e5 * width).ceil() as usize;
    let h = -width / steps as f64;
    let (mut eta, mut q) = (C::new(1.0, 0.0), C::new(0.0, 0.0));
    for k in 0..steps {
        let x = width + k as f64 * h;
        let k1 = slope(x, eta, q);
        let k2 = slope(x + 0.5 * h, eta + 0.5 * h * k1.0, q + 0.5 * h * k1.1);
        let k3 = slope(x + 0.5 * h, eta + 0.5 * h * k2.0, q + 0.5 * h * k2.1);
        let k4 = slope(x + h, eta + h * k3.0, q + h * k3.1);
        eta += h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
        q += h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
    }
    // outside the layer (lambda = 0): eta = a e^{ikx} + b e^{-ikx}, k = omega, and
    // eta' = -i omega q there, so a - b = eta' / (i k) = -q
    let along = -q;
    let (incoming, reflected) = (0.5 * (eta + along), 0.5 * (eta - along));
    reflected.norm() / incoming.norm()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decay_runs_from_one_to_zero_smoothly() {
        assert_eq!(decay(0.0), 1.0);
        assert!(decay(1.0).abs() < 1e-15);
        assert_eq!(decay(-0.5), 1.0);
        let mut last = 1.0;
        for k in 1..=100 {
            let g = decay(k as f64 / 100.0);
            assert!(g < last);
            last = g;
        }
        // slow start: 1 - Gamma ~ s^3.5/(e-1) near the inner edge
        assert!((1.0 - decay(0.1) - 0.1f64.powf(3.5) / (std::f64::consts::E - 1.0)).abs() < 1e-6);
    }

    #[test]
    fn layer_orientation_either_side() {
        let right = DampingLayer {
            axis: 0,
            inner: 8.0,
            wall: 10.0,
            strength: Strength::PerStep,
        };
        let left = DampingLayer {
            axis: 0,
            inner: 2.0,
            wall: 0.0,
            strength: Strength::PerStep,
        };
        assert!((right.s(9.0) - 0.5).abs() < 1e-15);
        assert!((left.s(1.0) - 0.5).abs() < 1e-15);
        assert!(right.s(5.0) < 0.0 && left.s(5.0) < 0.0);
    }

    #[test]
    fn pair_frames_both_ends_of_its_axis() {
        let [low, high] = DampingLayer::pair(1, 9.0, 1.5, Strength::PerStep);
        assert_eq!(low.axis, 1);
        assert!((low.s(0.75) - 0.5).abs() < 1e-15 && (high.s(8.25) - 0.5).abs() < 1e-15);
        assert!(low.s(4.5) < 0.0 && high.s(4.5) < 0.0);
        // a y layer leaves a particle alone whatever its x
        let mut p = Particles::default();
        p.push(
            Kind::Fluid,
            glam::DVec2::new(0.1, 4.5),
            glam::DVec2::ONE,
            1.0,
            1.0,
        );
        p.push(
            Kind::Fluid,
            glam::DVec2::new(4.5, 8.9),
            glam::DVec2::ONE,
            1.0,
            1.0,
        );
        apply_damping(&mut p, &[low, high], 1e-3);
        assert_eq!(p.v[0], glam::DVec2::ONE);
        assert_eq!(p.v[1], glam::DVec2::ONE * decay(high.s(8.9)));
        assert!(p.v[1].x < 0.5);
    }

    #[test]
    fn the_layer_everywhere_relaxes_every_coordinate_at_its_rate() {
        let l = DampingLayer::everywhere(2.5);
        for x in [-1.0e6, -3.0, 0.0, 0.7, 749.1, 1.0e9] {
            let f = l.factor(x, 4e-3);
            assert!((f - (-2.5f64 * 4e-3).exp()).abs() < 1e-16, "{x}: {f}");
        }
    }

    #[test]
    fn a_rate_layer_composes_over_steps_and_the_paper_layer_does_not() {
        let rate = DampingLayer::pair(0, 10.0, 2.0, Strength::Rate(3.0))[1];
        let step = DampingLayer::pair(0, 10.0, 2.0, Strength::PerStep)[1];
        for x in [8.1, 8.9, 9.5, 9.99] {
            let once = rate.factor(x, 2e-3);
            let twice = rate.factor(x, 1e-3).powi(2);
            assert!((once - twice).abs() < 1e-15, "{once} {twice}");
            // du/dt = -r (1 - Gamma) u over the step
            assert!((once - (-3.0 * 2e-3 * ramp(rate.s(x))).exp()).abs() < 1e-16);
            // the paper's layer damps twice as hard when the step is halved
            assert!(step.factor(x, 1e-3).powi(2) < step.factor(x, 2e-3) - 1e-6);
        }
        assert_eq!(rate.factor(7.9, 1.0), 1.0);
        assert_eq!(step.factor(7.9, 1.0), 1.0);
    }

    /// A uniform rate over the whole layer has an exact solution: eta = cos(kappa (W - x)),
    /// kappa^2 = omega (omega + i lambda) (c = 1).
    #[test]
    fn long_wave_reflection_of_a_uniform_layer_is_exact() {
        use realfft::num_complex::Complex64 as C;
        let omega = std::f64::consts::TAU;
        for (rate, width) in [(0.3, 0.5), (1.0, 1.0), (0.1, 1.5)] {
            let lambda = rate * omega;
            let kappa = (C::new(omega * omega, omega * lambda)).sqrt();
            let eta = (kappa * width).cos();
            // q (the velocity) is continuous at the edge; outside, eta' = -i omega q
            let q = kappa * (kappa * width).sin() / C::new(lambda, -omega);
            let along = -q;
            let exact = ((eta - along) / (eta + along)).norm();
            let got = long_wave_reflection(|_| rate, width);
            assert!((got - exact).abs() < 1e-9, "{got} {exact}");
        }
        // no damping: the wall sends everything back
        assert!((long_wave_reflection(|_| 0.0, 1.0) - 1.0).abs() < 1e-9);
    }

    /// The paper's layer applied once per step at the coarse study's 4787 steps per
    /// period (KC = 3, dx = 0.2 D) reflects about a quarter of the wave in this model
    /// (0.23-0.25 was measured in the SPH tank there), and more at finer spacings; the
    /// same profile as a rate of 4 omega reflects about 1 % (docs/method-notes.md,
    /// "Damping layers", prints this table with `-- --nocapture`).
    #[test]
    fn a_rate_layer_reflects_far_less_than_the_paper_layer_at_small_steps() {
        let per_step =
            |steps: f64| move |s: f64| -decay(s).max(1e-300).ln() * steps / std::f64::consts::TAU;
        let model = |name: &str, k: f64| eprintln!("{name}: K_r = {k:.3}");
        let coarse = long_wave_reflection(per_step(4787.0), 1.5);
        model("paper, 1.5 L, 4787 steps per period (dx = 0.2 D)", coarse);
        let fine = long_wave_reflection(per_step(5.0 * 4787.0), 1.5);
        model("paper, 1.5 L, 23935 steps per period (dx = 0.04 D)", fine);
        assert!(coarse > 0.2 && coarse < 0.35, "{coarse}");
        assert!(fine > coarse);
        for width in [1.0, 1.5, 3.0] {
            for r in [1.0, 2.0, 4.0, 8.0] {
                let k = long_wave_reflection(|s| r * ramp(s), width);
                model(&format!("rate {r} omega, {width} L"), k);
            }
        }
        let rate = long_wave_reflection(|s| 4.0 * ramp(s), 1.5);
        assert!(rate < 0.02, "{rate}");
    }
}

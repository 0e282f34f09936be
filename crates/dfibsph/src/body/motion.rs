//! Prescribed body motions.

use glam::DVec2;

/// A prescribed rigid translation: displacement from the initial position, velocity and
/// acceleration at time t.
pub trait Motion: Send + Sync + std::fmt::Debug {
    fn displacement(&self, t: f64) -> DVec2;
    fn velocity(&self, t: f64) -> DVec2;
    fn acceleration(&self, t: f64) -> DVec2;
    /// Largest speed over the motion, for the sound-speed rule.
    fn max_speed(&self) -> f64;
}

/// Harmonic oscillation along a unit direction e (paper Eq. 25), started smoothly:
///   x_s - x_s0 = -A sin(omega t) r(t) e,  A = U/omega,
/// with the start ramp r(t) = (1 - cos(pi t/t_r))/2 for t < t_r and r = 1 after. After the
/// ramp this is exactly the paper's motion, u_s = -U cos(omega t) e. The ramp starts the
/// body from rest with zero acceleration: the paper's impulsive start (t_r = 0) sends a
/// water-hammer pulse of amplitude rho c0 U (10 times the dynamic pressure at c0 = 10 U)
/// into a weakly compressible fluid, which a periodic cell never lets out.
/// With t_r a multiple of T/2 the acceleration is continuous at t_r as well.
#[derive(Clone, Copy, Debug)]
pub struct Oscillation {
    pub direction: DVec2,
    pub amplitude_velocity: f64,
    pub omega: f64,
    /// Length of the start ramp t_r (time units); 0: impulsive start.
    pub ramp_time: f64,
}

impl Oscillation {
    /// The paper's motion with an impulsive start (no ramp).
    pub fn impulsive(direction: DVec2, amplitude_velocity: f64, omega: f64) -> Self {
        Self {
            direction,
            amplitude_velocity,
            omega,
            ramp_time: 0.0,
        }
    }

    /// r(t), r'(t), r''(t) of the start ramp.
    fn ramp(&self, t: f64) -> (f64, f64, f64) {
        if t >= self.ramp_time || self.ramp_time <= 0.0 {
            return (1.0, 0.0, 0.0);
        }
        let k = std::f64::consts::PI / self.ramp_time;
        let (s, c) = (k * t).sin_cos();
        (0.5 * (1.0 - c), 0.5 * k * s, 0.5 * k * k * c)
    }

    /// Signed displacement, velocity and acceleration along the direction.
    fn along(&self, t: f64) -> (f64, f64, f64) {
        let (u, w) = (self.amplitude_velocity, self.omega);
        let a = u / w;
        let (s, c) = (w * t).sin_cos();
        let (r, r1, r2) = self.ramp(t);
        (
            -a * s * r,
            -u * c * r - a * s * r1,
            u * w * s * r - 2.0 * u * c * r1 - a * s * r2,
        )
    }
}

impl Motion for Oscillation {
    fn displacement(&self, t: f64) -> DVec2 {
        self.along(t).0 * self.direction
    }
    fn velocity(&self, t: f64) -> DVec2 {
        self.along(t).1 * self.direction
    }
    fn acceleration(&self, t: f64) -> DVec2 {
        self.along(t).2 * self.direction
    }
    /// U, or the largest speed during the ramp if that is larger (it can be for a ramp
    /// shorter than T/2); the ramp is sampled finely enough for the sound-speed rule.
    fn max_speed(&self) -> f64 {
        const SAMPLES: usize = 2000;
        let in_ramp = (0..=SAMPLES)
            .map(|k| {
                self.along(self.ramp_time * k as f64 / SAMPLES as f64)
                    .1
                    .abs()
            })
            .fold(0.0, f64::max);
        self.amplitude_velocity.max(in_ramp)
    }
}

/// A body held fixed.
#[derive(Clone, Copy, Debug)]
pub struct Stationary;

impl Motion for Stationary {
    fn displacement(&self, _t: f64) -> DVec2 {
        DVec2::ZERO
    }
    fn velocity(&self, _t: f64) -> DVec2 {
        DVec2::ZERO
    }
    fn acceleration(&self, _t: f64) -> DVec2 {
        DVec2::ZERO
    }
    fn max_speed(&self) -> f64 {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn oscillation_is_consistent_by_differentiation() {
        let m = Oscillation::impulsive(DVec2::X, 1.0, 2.0 * std::f64::consts::PI / 5.0);
        for t in [0.0, 0.7, 2.4, 4.9] {
            let e = 1e-6;
            let v = (m.displacement(t + e) - m.displacement(t - e)) / (2.0 * e);
            let a = (m.velocity(t + e) - m.velocity(t - e)) / (2.0 * e);
            assert!((v - m.velocity(t)).length() < 1e-8);
            assert!((a - m.acceleration(t)).length() < 1e-8);
        }
        assert_eq!(m.velocity(0.0), DVec2::new(-1.0, 0.0));
        // amplitude KC/(2 pi) = 0.796 D for KC = 5
        let amp = m.displacement(1.25).length();
        assert!((amp - 5.0 / (2.0 * std::f64::consts::PI)).abs() < 1e-12);
    }

    fn ramped(ramp_time: f64) -> Oscillation {
        Oscillation {
            ramp_time,
            ..Oscillation::impulsive(DVec2::new(0.6, 0.8), 1.0, 2.0 * std::f64::consts::PI / 5.0)
        }
    }

    #[test]
    fn ramped_oscillation_is_consistent_by_differentiation() {
        let m = ramped(2.5);
        for t in [0.1, 0.7, 1.3, 2.4, 2.6, 4.9, 7.3] {
            let e = 1e-6;
            let v = (m.displacement(t + e) - m.displacement(t - e)) / (2.0 * e);
            let a = (m.velocity(t + e) - m.velocity(t - e)) / (2.0 * e);
            assert!((v - m.velocity(t)).length() < 1e-8, "{t}");
            assert!((a - m.acceleration(t)).length() < 1e-7, "{t}");
        }
    }

    #[test]
    fn ramp_starts_from_rest_and_ends_on_the_paper_motion() {
        let m = ramped(2.5);
        assert_eq!(m.displacement(0.0), DVec2::ZERO);
        assert_eq!(m.velocity(0.0), DVec2::ZERO);
        assert!(m.acceleration(0.0).length() < 1e-15);
        let paper = Oscillation::impulsive(m.direction, 1.0, m.omega);
        for t in [2.5, 3.0, 6.1, 12.0] {
            assert!((m.displacement(t) - paper.displacement(t)).length() < 1e-15);
            assert!((m.velocity(t) - paper.velocity(t)).length() < 1e-15);
            assert!((m.acceleration(t) - paper.acceleration(t)).length() < 1e-15);
        }
        // a ramp of T/2 ends where sin(omega t) = 0: the acceleration is continuous
        let e = 1e-9;
        assert!((m.acceleration(2.5 - e) - m.acceleration(2.5 + e)).length() < 1e-6);
        // and never exceeds the paper's speed; a short ramp may, and max_speed says so
        for t_r in [2.5, 3.1, 3.75, 5.0, 12.5] {
            assert!(ramped(t_r).max_speed() <= 1.0 + 1e-12, "{t_r}");
        }
        assert!(ramped(1.5).max_speed() > 1.0);
    }
}

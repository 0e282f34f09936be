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

/// Harmonic oscillation along a unit direction e (paper Eq. 25):
///   u_s = -U cos(omega t) e,  x_s - x_s0 = -(U/omega) sin(omega t) e,  a_s = U omega sin(omega t) e.
#[derive(Clone, Copy, Debug)]
pub struct Oscillation {
    pub direction: DVec2,
    pub amplitude_velocity: f64,
    pub omega: f64,
}

impl Motion for Oscillation {
    fn displacement(&self, t: f64) -> DVec2 {
        -(self.amplitude_velocity / self.omega) * (self.omega * t).sin() * self.direction
    }
    fn velocity(&self, t: f64) -> DVec2 {
        -self.amplitude_velocity * (self.omega * t).cos() * self.direction
    }
    fn acceleration(&self, t: f64) -> DVec2 {
        self.amplitude_velocity * self.omega * (self.omega * t).sin() * self.direction
    }
    fn max_speed(&self) -> f64 {
        self.amplitude_velocity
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
        let m = Oscillation {
            direction: DVec2::X,
            amplitude_velocity: 1.0,
            omega: 2.0 * std::f64::consts::PI / 5.0,
        };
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
}

//! Linear equation of state (paper Eqs. 4, 17, 21) and the reference sound speed
//! (Eqs. 12-13), in units where rho0 = 1.

/// The equation of state of a run: p = c0^2 (rho - 1) + p_b. The background pressure p_b
/// is 0 in the paper; a positive p_b (only for domains without a free surface, where the
/// pressure level is arbitrary) keeps the pressure positive and so suppresses the tensile
/// instability of SPH in low-pressure regions such as a wake.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EquationOfState {
    pub c0: f64,
    pub background: f64,
}

impl EquationOfState {
    #[inline]
    pub fn pressure(&self, rho: f64) -> f64 {
        pressure(self.c0, rho) + self.background
    }
}

/// p = c0^2 (rho - 1).
#[inline]
pub fn pressure(c0: f64, rho: f64) -> f64 {
    c0 * c0 * (rho - 1.0)
}

/// The inverse: density for a given pressure.
#[inline]
pub fn density(c0: f64, p: f64) -> f64 {
    1.0 + p / (c0 * c0)
}

/// c0 = factor * U_max (Eq. 12, factor >= 10), with U_max = sqrt(g L) when gravity g acts
/// (Eq. 13: sqrt(L / Fr^2) in units of D and U, L the still-water depth) and the largest
/// body speed otherwise.
pub fn sound_speed(factor: f64, gravity: Option<f64>, depth: f64, max_body_speed: f64) -> f64 {
    let u_max = match gravity {
        Some(g) => (g * depth).sqrt().max(max_body_speed),
        None => max_body_speed,
    };
    factor * u_max
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pressure_and_density_are_inverse() {
        let c0 = 75.6;
        for rho in [0.98, 1.0, 1.013] {
            assert!((density(c0, pressure(c0, rho)) - rho).abs() < 1e-14);
        }
        assert_eq!(pressure(c0, 1.0), 0.0);
    }

    #[test]
    fn sound_speed_follows_the_papers_rule() {
        // Depth 7 D, Fr = 0.35: U_max = sqrt(7)/0.35 = 7.559...
        let c0 = sound_speed(10.0, Some(1.0 / (0.35 * 0.35)), 7.0, 1.0);
        assert!((c0 - 10.0 * 7f64.sqrt() / 0.35).abs() < 1e-12);
        assert_eq!(sound_speed(10.0, None, 0.0, 1.0), 10.0);
    }
}

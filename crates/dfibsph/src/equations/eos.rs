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

/// The lowest standing sound wave of a liquid column of depth `depth` over a rigid bottom
/// under a free surface: p = 0 at the surface and dp/dy = 0 at the bottom put a quarter
/// wavelength over the depth, f = c0 / (4 depth). A weakly compressible model (Eq. 4 with
/// the c0 of Eqs. 12-13) rings there; it is no part of the incompressible flow it stands
/// for. With c0 = 10 sqrt(g depth) it is 2.5 sqrt(g / depth): 2.70 per unit time at
/// Fr = 0.35 and depth 7 D, 18.9 f0 at KC = 7.
pub fn quarter_wave_sound_frequency(c0: f64, depth: f64) -> f64 {
    c0 / (4.0 * depth)
}

/// The deepest suction (magnitude of the lowest pressure, rho0 = 1) of potential flow on the
/// surface of a circular body of diameter `d` oscillating at speed amplitude `u` and
/// angular frequency `omega`. On the surface of a cylinder moving at U(t) with
/// acceleration a(t), p = rho a R cos(theta) + rho U^2 (cos 2 theta - 1/2) relative to
/// the far field (theta from the direction of motion); its minimum over theta and t is
/// bounded by rho (a_max R + 3 U^2 / 2) = rho u (omega d / 2 + 3 u / 2), returned here.
/// Without a free surface this is the background pressure that keeps the absolute
/// pressure near the body positive (docs/validation.md).
pub fn potential_flow_suction(u: f64, omega: f64, d: f64) -> f64 {
    u * (0.5 * omega * d + 1.5 * u)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The estimate bounds the potential-flow surface pressure of an oscillating cylinder
    /// from below (p >= -estimate everywhere on the surface, at every phase) and is not
    /// loose by more than a factor 2, at small and large KC.
    #[test]
    fn suction_estimate_bounds_the_potential_flow_surface_pressure() {
        for kc in [1.0, 5.0, 10.0] {
            let (u, d) = (1.0, 1.0);
            let omega = 2.0 * std::f64::consts::PI * u / (kc * d);
            let est = potential_flow_suction(u, omega, d);
            let mut p_min = f64::INFINITY;
            for it in 0..400 {
                let wt = 2.0 * std::f64::consts::PI * it as f64 / 400.0;
                let (vel, acc) = (-u * wt.cos(), u * omega * wt.sin());
                // theta from the x axis (the cos 2 theta term is the same either way)
                for ith in 0..360 {
                    let th = (ith as f64).to_radians();
                    let p = acc * 0.5 * d * th.cos() + vel * vel * ((2.0 * th).cos() - 0.5);
                    p_min = p_min.min(p);
                }
            }
            assert!(p_min >= -est - 1e-12, "KC {kc}: {p_min} below -{est}");
            assert!(p_min <= -0.5 * est, "KC {kc}: {p_min} vs {est}");
        }
    }

    /// The lowest eigenvalue of p'' = -(2 pi f / c0)^2 p on [0, d] with p'(0) = 0 and
    /// p(d) = 0, by second-order finite differences (the bottom as a mirror point), is
    /// the quarter-wave frequency to the scheme's O(dy^2).
    #[test]
    fn quarter_wave_frequency_is_the_lowest_mode_of_the_column() {
        let (c0, d, n) = (75.6, 7.0, 400usize);
        let dy = d / n as f64;
        // -p'' = lambda p on p_0 .. p_{n-1} (p_n = 0 at the surface), tridiagonal;
        // the bottom's mirror point p_{-1} = p_1 doubles row 0's coupling
        let e = 1.0 / (dy * dy);
        let diag = vec![2.0 * e; n];
        let below = vec![-e; n - 1];
        let mut above = vec![-e; n - 1];
        above[0] = -2.0 * e;
        // the smallest eigenvalue by inverse iteration, each solve by the Thomas algorithm
        let mut v = vec![1.0; n];
        let mut lambda = 0.0;
        for _ in 0..50 {
            let (mut c, mut r) = (vec![0.0; n], vec![0.0; n]);
            c[0] = above[0] / diag[0];
            r[0] = v[0] / diag[0];
            for i in 1..n {
                let m = diag[i] - below[i - 1] * c[i - 1];
                if i < n - 1 {
                    c[i] = above[i] / m;
                }
                r[i] = (v[i] - below[i - 1] * r[i - 1]) / m;
            }
            for i in (0..n - 1).rev() {
                r[i] -= c[i] * r[i + 1];
            }
            let vv: f64 = v.iter().map(|x| x * x).sum();
            let vw: f64 = v.iter().zip(&r).map(|(x, y)| x * y).sum();
            lambda = vv / vw;
            let norm = r.iter().map(|x| x * x).sum::<f64>().sqrt();
            v = r.iter().map(|x| x / norm).collect();
        }
        let f = c0 * lambda.sqrt() / (2.0 * std::f64::consts::PI);
        let exact = quarter_wave_sound_frequency(c0, d);
        assert!((f - exact).abs() < 1e-4 * exact, "{f} vs {exact}");
        assert!((exact - 2.7).abs() < 1e-12);
    }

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

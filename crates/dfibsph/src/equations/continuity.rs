//! Continuity equation with delta-SPH density diffusion (paper Eqs. 5-6):
//!   drho_i/dt = -rho_i sum_j (u_j - u_i) . grad~_i W_ij V_j
//!               + delta h c0 sum_j psi_ij . grad~_i W_ij V_j,
//!   psi_ij = 2 (rho_j - rho_i) x_ij / |x_ij|^2 - (<grad rho>_i + <grad rho>_j).

use crate::lanes::{Real, Vector};

/// The velocity-divergence term of Eq. 5 for one pair: -rho_i (u_j - u_i) . grad~W V_j.
#[inline]
pub fn divergence_term<V: Vector>(rho_i: V::S, u_ji: V, grad_w: V, v_j: V::S) -> V::S {
    -rho_i * u_ji.dot(grad_w) * v_j
}

/// psi_ij of Eq. 6. `x_over_r2` is x_ij / |x_ij|^2, with a tiny regularisation of
/// |x_ij|^2 against coincident particles.
#[inline]
pub fn psi<V: Vector>(rho_ji: V::S, x_over_r2: V, grad_rho_i: V, grad_rho_j: V) -> V {
    x_over_r2 * (V::S::splat(2.0) * rho_ji) - (grad_rho_i + grad_rho_j)
}

/// The diffusion term of Eq. 5 for one pair: delta h c0 psi_ij . grad~W V_j, with
/// `delta_h_c0` = delta h c0.
#[inline]
pub fn diffusion_term<V: Vector>(delta_h_c0: V::S, psi_ij: V, grad_w: V, v_j: V::S) -> V::S {
    delta_h_c0 * psi_ij.dot(grad_w) * v_j
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // index loops read like the equations
mod tests {
    use super::*;
    use crate::equations::correction::{correction_pass, CorrectionMode};
    use crate::equations::density_gradient::density_gradient_pass;
    use crate::equations::kernel_gradient;
    use crate::equations::testing::Lattice;
    use glam::DVec2;

    /// -rho sum (u_j - u_i).grad~W V_j = -rho div u, exact for a linear velocity field.
    #[test]
    fn divergence_of_linear_velocity_is_exact() {
        let mut lat = Lattice::new(25, 0.05, 0.25);
        for i in 0..lat.x.len() {
            let p = lat.x[i];
            lat.v[i] = DVec2::new(2.0 * p.x + 0.3 * p.y, -0.5 * p.y + p.x);
        }
        let f = lat.fields();
        let mut corr = Vec::new();
        correction_pass(&f, &lat.nl, 0.6, CorrectionMode::All, &mut corr);
        for i in 0..f.len() {
            if !corr[i].corrected {
                continue;
            }
            let mut d = 0.0;
            for nb in lat.nl.of(i) {
                let x_ij = f.x[nb.j] - f.x[i];
                let gw = corr[i].l * kernel_gradient(nb.f, x_ij);
                d += divergence_term(f.rho[i], f.v[nb.j] - f.v[i], gw, f.volume(nb.j));
            }
            assert!((d - (-1.5)).abs() < 1e-10, "{d}");
        }
    }

    /// The diffusion term vanishes pair by pair for a linear density field on a regular
    /// lattice, so a hydrostatic column is not diffused (the reason for the second part
    /// of psi). On a disordered set the corrected gradient is not parallel to x_ij and
    /// the cancellation is only approximate (Eq. 5 uses grad~W, as the paper writes it).
    #[test]
    fn diffusion_vanishes_for_linear_density() {
        let mut lat = Lattice::new(20, 0.04, 0.0);
        for i in 0..lat.x.len() {
            lat.rho[i] = 1.0 + 0.01 * (0.3 * lat.x[i].x - lat.x[i].y);
        }
        let f = lat.fields();
        let mut corr = Vec::new();
        correction_pass(&f, &lat.nl, 0.6, CorrectionMode::All, &mut corr);
        let mut g = Vec::new();
        density_gradient_pass(&f, &lat.nl, &corr, &mut g);
        for i in lat.interior(1.0) {
            for nb in lat.nl.of(i) {
                let x_ij = f.x[nb.j] - f.x[i];
                let gw = corr[i].l * kernel_gradient(nb.f, x_ij);
                let ps = psi(
                    f.rho[nb.j] - f.rho[i],
                    x_ij / x_ij.length_squared(),
                    g[i],
                    g[nb.j],
                );
                let t = diffusion_term(0.1 * 0.048 * 10.0, ps, gw, f.volume(nb.j));
                assert!(t.abs() < 1e-9, "{t}"); // individual parts are O(1e-1)
            }
        }
    }

    /// For a density bump the diffusion term is a Laplacian: it lowers a local maximum.
    #[test]
    fn diffusion_lowers_a_density_peak() {
        let mut lat = Lattice::new(21, 0.05, 0.0);
        let centre = 10 * 21 + 10;
        lat.rho[centre] = 1.01;
        let f = lat.fields();
        let mut corr = Vec::new();
        correction_pass(&f, &lat.nl, 0.6, CorrectionMode::All, &mut corr);
        let mut g = Vec::new();
        density_gradient_pass(&f, &lat.nl, &corr, &mut g);
        let mut rate = 0.0;
        for nb in lat.nl.of(centre) {
            let x_ij = f.x[nb.j] - f.x[centre];
            let gw = corr[centre].l * kernel_gradient(nb.f, x_ij);
            let ps = psi(
                f.rho[nb.j] - f.rho[centre],
                x_ij / x_ij.length_squared(),
                g[centre],
                g[nb.j],
            );
            rate += diffusion_term(1.0, ps, gw, f.volume(nb.j));
        }
        assert!(rate < 0.0, "{rate}");
    }
}

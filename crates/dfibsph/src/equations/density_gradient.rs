//! Renormalised density gradient used by the delta-SPH diffusion term (paper Eq. 6):
//!   <grad rho>_i = sum_j (rho_j - rho_i) grad~_i W_ij V_j.
//! With the renormalisation (`Correction::l_rho`) it is exact for a linear (e.g.
//! hydrostatic) density field, also on a free edge.

use super::correction::Correction;
use super::{kernel_gradient, Fields};
use crate::lanes::Vector;
use crate::neighbours::NeighbourList;
use glam::DVec2;
use rayon::prelude::*;

/// One pair's part of the raw sum of <grad rho>_i: (rho_j - rho_i) V_j grad_i W_ij
/// (renormalised by L_i after the sum).
#[inline]
pub fn density_gradient_term<V: Vector>(rho_ji: V::S, v_j: V::S, grad_w: V) -> V {
    grad_w * (rho_ji * v_j)
}

/// <grad rho>_i for one particle.
#[inline]
pub fn density_gradient_at(
    fields: &Fields,
    nl: &NeighbourList,
    corr: &[Correction],
    i: usize,
) -> DVec2 {
    let (xi, rho_i) = (fields.x[i], fields.rho[i]);
    let mut s = DVec2::ZERO;
    for nb in nl.of(i) {
        let x_ij = fields.x_ij(xi, nb.j);
        s += density_gradient_term(
            fields.rho[nb.j] - rho_i,
            fields.volume(nb.j),
            kernel_gradient(nb.f, x_ij),
        );
    }
    corr[i].l_rho * s
}

/// The pass over all particles.
pub fn density_gradient_pass(
    fields: &Fields,
    nl: &NeighbourList,
    corr: &[Correction],
    out: &mut Vec<DVec2>,
) {
    out.resize(fields.len(), DVec2::ZERO);
    out.par_iter_mut()
        .enumerate()
        .for_each(|(i, g)| *g = density_gradient_at(fields, nl, corr, i));
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // index loops read like the equations
mod tests {
    use super::*;
    use crate::equations::correction::{correction_pass, CorrectionMode};
    use crate::equations::testing::Lattice;

    #[test]
    fn hydrostatic_density_gradient_is_exact() {
        let mut lat = Lattice::new(25, 0.04, 0.2);
        // rho = 1 + (y_s - y)/(Fr^2 c0^2), a linear field
        let slope = 1.0 / (0.35f64.powi(2) * 75.6f64.powi(2));
        for i in 0..lat.x.len() {
            lat.rho[i] = 1.0 + (1.0 - lat.x[i].y) * slope;
            lat.mass[i] = lat.rho[i] * 0.04 * 0.04;
        }
        let f = lat.fields();
        let mut corr = Vec::new();
        correction_pass(&f, &lat.nl, 0.6, CorrectionMode::All, &mut corr);
        let mut g = Vec::new();
        density_gradient_pass(&f, &lat.nl, &corr, &mut g);
        for i in 0..f.len() {
            if corr[i].corrected {
                assert!((g[i] - DVec2::new(0.0, -slope)).length() < 1e-9 * slope);
            }
        }
    }
}

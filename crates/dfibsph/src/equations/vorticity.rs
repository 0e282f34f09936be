//! Vorticity for output: omega_i = dv/dx - du/dy from the corrected gradient
//!   grad u_i = sum_j (u_j - u_i) (x) grad~_i W_ij V_j.

use super::correction::Correction;
use super::{kernel_gradient, Fields};
use crate::neighbours::NeighbourList;
use rayon::prelude::*;

/// Vorticity of every particle.
pub fn vorticity(fields: &Fields, nl: &NeighbourList, corr: &[Correction]) -> Vec<f64> {
    (0..fields.len())
        .into_par_iter()
        .map(|i| {
            let xi = fields.x[i];
            let mut w = 0.0;
            for nb in nl.of(i) {
                let gw = corr[i].l * kernel_gradient(nb.f, fields.x_ij(xi, nb.j));
                let du = fields.v[nb.j] - fields.v[i];
                w += (gw.x * du.y - gw.y * du.x) * fields.volume(nb.j);
            }
            w
        })
        .collect()
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // index loops read like the equations
mod tests {
    use super::*;
    use crate::equations::correction::{correction_pass, CorrectionMode};
    use crate::equations::testing::Lattice;
    use glam::DVec2;

    #[test]
    fn solid_body_rotation_has_vorticity_two_omega() {
        let mut lat = Lattice::new(20, 0.05, 0.2);
        for i in 0..lat.x.len() {
            let p = lat.x[i];
            lat.v[i] = 1.5 * DVec2::new(-p.y, p.x);
        }
        let mut corr = Vec::new();
        correction_pass(&lat.fields(), &lat.nl, 0.6, CorrectionMode::All, &mut corr);
        let w = vorticity(&lat.fields(), &lat.nl, &corr);
        for i in 0..w.len() {
            if corr[i].corrected {
                assert!((w[i] - 3.0).abs() < 1e-9, "{}", w[i]);
            }
        }
    }
}

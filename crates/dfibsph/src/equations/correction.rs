//! Kernel gradient correction (paper Eq. 8, Chen et al. 1999):
//!   A_i = sum_j V_j grad_i W_ij (x) x_ij,   L_i = A_i^-1,   grad~_i W_ij = L_i grad_i W_ij.
//! Because grad_i W_ij is parallel to x_ij, A_i is symmetric and (for a non-degenerate
//! neighbourhood) positive definite; a full, uniform neighbourhood gives A_i close to I.
//!
//! Fallback: where the neighbourhood is truncated (free surface, splashes, the outer
//! layers of walls) A_i is near singular and its inverse would amplify noise. There
//! L_i = I is used. The test is on the smallest eigenvalue of A_i: the correction is
//! applied only when lambda_min(A_i) >= `min_eigenvalue` (default 0.3; see
//! `docs/method-notes.md`), which keeps |L_i| <= 1/0.3. A particle on the free edge of a
//! lattice has lambda_min = 0.48 and stays corrected; corners, thin splashes and lone
//! particles fall back.
//!
//! The same pass also returns the uncorrected kernel-gradient sum
//!   G_i = sum_k grad_i W_ik V_k,
//! used by the Schwaiger-type Laplacian of Eq. 7 (zero in a full, uniform neighbourhood).

use super::{kernel_gradient, Fields};
use crate::lanes::Vector;
use crate::neighbours::NeighbourList;
use crate::particles::Kind;
use glam::{DMat2, DVec2};
use rayon::prelude::*;

/// Per-particle output of the correction pass.
#[derive(Clone, Copy, Debug)]
pub struct Correction {
    /// L_i (the identity where the fallback applies).
    pub l: DMat2,
    /// G_i = sum_k grad_i W_ik V_k.
    pub g: DVec2,
    /// Whether L_i = A_i^-1 (true) or the fallback I (false).
    pub corrected: bool,
    /// The renormalisation used for the density gradient <grad rho>_i of the delta-SPH
    /// term (Eq. 6): A_i^-1 wherever A_i is safely invertible (lambda_min >=
    /// `RENORMALISATION_MIN_EIGENVALUE`), also at the free surface, where an
    /// unrenormalised gradient of a hydrostatic density would be about half its value and
    /// the diffusion term would then feed density into the surface particles.
    pub l_rho: DMat2,
}

/// Smallest eigenvalue of A_i for the density-gradient renormalisation (a free-surface
/// particle of a lattice has 0.48; a lone particle or a thin splash has far less).
pub const RENORMALISATION_MIN_EIGENVALUE: f64 = 0.25;

/// The smaller eigenvalue of a symmetric 2x2 matrix.
#[inline]
pub fn min_eigenvalue_sym(a: DMat2) -> f64 {
    let (p, q, s) = (a.x_axis.x, a.y_axis.y, 0.5 * (a.y_axis.x + a.x_axis.y));
    let mean = 0.5 * (p + q);
    let dev = (0.25 * (p - q) * (p - q) + s * s).sqrt();
    mean - dev
}

/// A_i and G_i for one particle.
#[inline]
pub fn moment_matrix(fields: &Fields, nl: &NeighbourList, i: usize) -> (DMat2, DVec2) {
    let xi = fields.x[i];
    let mut a = DMat2::ZERO;
    let mut g = DVec2::ZERO;
    for nb in nl.of(i) {
        let x_ij = fields.x_ij(xi, nb.j);
        let gw = kernel_gradient(nb.f, x_ij) * fields.volume(nb.j);
        a += moment_term(gw, x_ij);
        g += gw;
    }
    (a, g)
}

/// One pair's part of A_i (Eq. 8): the outer product grad_i W_ij V_j (x) x_ij, whose
/// column k holds `gw_v` * x_ij[k].
#[inline]
pub fn moment_term(gw_v: DVec2, x_ij: DVec2) -> DMat2 {
    let (c0, c1) = moment_columns(gw_v, x_ij);
    DMat2::from_cols(c0, c1)
}

/// The two columns of `moment_term`.
#[inline(always)]
pub fn moment_columns<V: Vector>(gw_v: V, x_ij: V) -> (V, V) {
    (gw_v * x_ij.x(), gw_v * x_ij.y())
}

/// L_i from A_i with the fallback described in the module documentation.
#[inline]
pub fn correction_from_moment(a: DMat2, min_eigenvalue: f64) -> (DMat2, bool) {
    let lam = min_eigenvalue_sym(a);
    if lam.is_finite() && lam >= min_eigenvalue {
        (a.inverse(), true)
    } else {
        (DMat2::IDENTITY, false)
    }
}

/// Where the correction is applied.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CorrectionMode {
    /// Every particle (the paper's Eqs. 5 and 7 as written).
    All,
    /// Every particle except the body-fitted ones, whose pair forces then stay
    /// antisymmetric among themselves, so the internal forces of the rigid set cancel.
    OutsideBodies,
    /// Every particle without a body particle within its support: the body and the
    /// fluid next to it keep plain gradients, so every pair across the outline stays
    /// antisymmetric, and the liquid elsewhere (the free surface, the walls, the bulk)
    /// has the corrected gradient of Eq. 8.
    AwayFromBodies,
    /// Nowhere (plain SPH gradients; conservative pressure term).
    None,
}

impl CorrectionMode {
    /// Whether the correction needs to know which particles have a body particle within
    /// their support.
    pub fn needs_body_neighbours(self) -> bool {
        self == CorrectionMode::AwayFromBodies
    }
}

/// Whether particle `i` is a body particle or has one within its support (in `nl`).
pub fn touches_body(fields: &Fields, nl: &NeighbourList, i: usize) -> bool {
    touches_body_among(fields.kind, i, nl.of(i).map(|n| n.j))
}

/// Whether particle `i` is a body particle or one of its neighbours `js` is.
#[inline]
pub fn touches_body_among(kind: &[Kind], i: usize, mut js: impl Iterator<Item = usize>) -> bool {
    kind[i] == Kind::Body || js.any(|j| kind[j] == Kind::Body)
}

/// The correction pass over all particles.
pub fn correction_pass(
    fields: &Fields,
    nl: &NeighbourList,
    min_eigenvalue: f64,
    mode: CorrectionMode,
    out: &mut Vec<Correction>,
) {
    out.resize(
        fields.len(),
        Correction {
            l: DMat2::IDENTITY,
            g: DVec2::ZERO,
            corrected: false,
            l_rho: DMat2::IDENTITY,
        },
    );
    out.par_iter_mut().enumerate().for_each(|(i, c)| {
        let (a, g) = moment_matrix(fields, nl, i);
        let near = mode.needs_body_neighbours() && touches_body(fields, nl, i);
        *c = correction_of(a, g, fields.kind[i], near, mode, min_eigenvalue);
    });
}

/// The correction of a particle of kind `kind` from its moment matrix A_i and Schwaiger
/// sum G_i: L_i where `mode` applies it and A_i is safely invertible, and the
/// renormalisation of the density gradient. `touches_body`: whether a body particle
/// lies within the particle's support (looked at only by `AwayFromBodies`).
#[inline]
pub fn correction_of(
    a: DMat2,
    g: DVec2,
    kind: Kind,
    touches_body: bool,
    mode: CorrectionMode,
    min_eigenvalue: f64,
) -> Correction {
    let applies = match mode {
        CorrectionMode::All => true,
        CorrectionMode::OutsideBodies => kind != Kind::Body,
        CorrectionMode::AwayFromBodies => !touches_body,
        CorrectionMode::None => false,
    };
    let (l, corrected) = if applies {
        correction_from_moment(a, min_eigenvalue)
    } else {
        (DMat2::IDENTITY, false)
    };
    let l_rho = if corrected {
        l
    } else {
        correction_from_moment(a, RENORMALISATION_MIN_EIGENVALUE).0
    };
    Correction {
        l,
        g,
        corrected,
        l_rho,
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // index loops read like the equations
mod tests {
    use super::*;
    use crate::equations::testing::Lattice;

    /// The corrected gradient of a linear field, sum_j (phi_j - phi_i) grad~_i W_ij V_j,
    /// is exact wherever the correction applies, even on a disordered particle set.
    #[test]
    fn corrected_gradient_of_linear_field_is_exact() {
        let lat = Lattice::new(30, 0.04, 0.3);
        let f = lat.fields();
        let mut corr = Vec::new();
        correction_pass(&f, &lat.nl, 0.6, CorrectionMode::All, &mut corr);
        let grad = DVec2::new(1.7, -0.4);
        let phi = |x: DVec2| 3.0 + grad.dot(x);
        let mut checked = 0;
        for i in 0..f.len() {
            if !corr[i].corrected {
                continue;
            }
            let mut s = DVec2::ZERO;
            for nb in lat.nl.of(i) {
                let x_ij = f.x[nb.j] - f.x[i];
                let gwc = corr[i].l * kernel_gradient(nb.f, x_ij);
                s += (phi(f.x[nb.j]) - phi(f.x[i])) * gwc * f.volume(nb.j);
            }
            assert!((s - grad).length() < 1e-10, "particle {i}: {s}");
            checked += 1;
        }
        assert!(checked > 700, "only {checked} particles corrected");
    }

    #[test]
    fn full_uniform_neighbourhood_gives_near_identity() {
        let lat = Lattice::new(20, 0.1, 0.0);
        let f = lat.fields();
        for i in lat.interior(1.0) {
            let (a, g) = moment_matrix(&f, &lat.nl, i);
            // the lattice sum differs from the continuum value 1 by a few per cent at h = 1.2 dx
            assert!(
                (a.x_axis.x - 1.0).abs() < 0.05 && (a.y_axis.y - 1.0).abs() < 0.05,
                "{a}"
            );
            assert!(a.x_axis.y.abs() < 1e-12 && g.length() < 1e-10);
        }
    }

    /// Truncated support (corner and edge particles) falls back to L = I; the threshold
    /// keeps the particle one row inside a free edge corrected.
    #[test]
    fn fallback_applies_at_truncated_edges_only() {
        let lat = Lattice::new(20, 0.1, 0.0);
        let f = lat.fields();
        let mut corr = Vec::new();
        correction_pass(&f, &lat.nl, 0.6, CorrectionMode::All, &mut corr);
        let at = |ix: usize, iy: usize| corr[iy * 20 + ix];
        assert!(!at(0, 10).corrected, "edge particle must fall back");
        assert!(!at(0, 0).corrected, "corner particle must fall back");
        assert!(at(10, 10).corrected);
        assert_eq!(at(0, 10).l, DMat2::IDENTITY);
        let (a_edge, _) = moment_matrix(&f, &lat.nl, 10 * 20);
        let (a_row1, _) = moment_matrix(&f, &lat.nl, 10 * 20 + 1);
        let (a_row2, _) = moment_matrix(&f, &lat.nl, 10 * 20 + 2);
        eprintln!(
            "lambda_min at edge rows 0,1,2: {:.3} {:.3} {:.3}",
            min_eigenvalue_sym(a_edge),
            min_eigenvalue_sym(a_row1),
            min_eigenvalue_sym(a_row2)
        );
        assert!(min_eigenvalue_sym(a_edge) < 0.6);
        assert!(min_eigenvalue_sym(a_row1) > 0.9 && min_eigenvalue_sym(a_row2) > 0.9);
    }

    #[test]
    fn min_eigenvalue_of_known_matrix() {
        let a = DMat2::from_cols(DVec2::new(2.0, 1.0), DVec2::new(1.0, 2.0));
        assert!((min_eigenvalue_sym(a) - 1.0).abs() < 1e-14);
    }
}

//! Momentum equation (paper Eq. 7), without the virtual force, which the integrator
//! applies separately (Eqs. 22-23):
//!   du_i/dt = - sum_j m_j (p_i/rho_i^2 + p_j/rho_j^2) grad~_i W_ij
//!             + (2/Re) sum_j (u_j - u_i) [x_ij/|x_ij|^2 - G_i] . grad~_i W_ij V_j + g,
//!   G_i = sum_k grad_i W_ik V_k (uncorrected).
//! The viscous term is the Schwaiger (2008)-type corrected Laplacian; in a full uniform
//! neighbourhood G_i = 0 and it reduces to the Morris et al. (1997) form.

use crate::lanes::Vector;
use glam::DVec2;

/// Symmetric pressure-gradient term for one pair: -m_j (p_i/rho_i^2 + p_j/rho_j^2) grad~W.
#[inline]
pub fn pressure_term<V: Vector>(
    m_j: V::S,
    p_over_rho2_i: V::S,
    p_over_rho2_j: V::S,
    grad_w: V,
) -> V {
    grad_w * (-m_j * (p_over_rho2_i + p_over_rho2_j))
}

/// Viscous term for one pair with `two_nu` = 2/Re:
/// 2 nu (u_j - u_i) [(x_ij/|x_ij|^2 - G_i) . grad~W] V_j. `x_over_r2` is
/// x_ij / |x_ij|^2, with a tiny regularisation of |x_ij|^2 against coincident particles.
#[inline]
pub fn viscous_term<V: Vector>(
    two_nu: V::S,
    u_ji: V,
    x_over_r2: V,
    g_i: V,
    grad_w: V,
    v_j: V::S,
) -> V {
    u_ji * (two_nu * (x_over_r2 - g_i).dot(grad_w) * v_j)
}

/// How body particles enter the viscous term of their fluid neighbours
/// (`numerics.body_no_slip`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BodyNoSlip {
    /// With the fluid's velocity continued linearly through the outline
    /// (`no_slip_factor`): exact for a velocity profile linear across the outline.
    Extrapolated,
    /// With the fluid's velocity continued quadratically through the outline: the linear
    /// continuation plus the wall curvature of the tangential velocity that the momentum
    /// balance at the wall requires (`wall_curvature`, `curvature_continuation`). Over a
    /// flat outline it reproduces a profile quadratic across it, with the curvature as
    /// accurate as the SPH pressure gradient (a unit test: 0.9 % of nu u'').
    #[default]
    Quadratic,
    /// With their own velocity, the body's (Eq. 7 as the paper writes it).
    Plain,
}

impl BodyNoSlip {
    /// The cap of the no-slip factor this setting uses with `max_factor` from the case,
    /// or None for plain body velocities (factor 1 everywhere).
    pub fn factor_cap(self, max_factor: f64) -> Option<f64> {
        match self {
            BodyNoSlip::Extrapolated | BodyNoSlip::Quadratic => Some(max_factor),
            BodyNoSlip::Plain => None,
        }
    }

    /// Whether the continuation carries the wall curvature (the quadratic term).
    pub fn uses_wall_curvature(self) -> bool {
        self == BodyNoSlip::Quadratic
    }
}

/// Half the second normal derivative at the wall, b = (1/2) d^2 w/dn^2, of the velocity
/// relative to the body, w = u - u_s, seen from a fluid particle near the outline.
/// At the wall the fluid moves with the body, Du/Dt = a_s, so the momentum balance there
/// (Eq. 7 at the wall) reads nu lap u = a_s - a_np, with a_np the non-viscous
/// acceleration (-grad p/rho + g). Along the outline of curvature kappa, for w tangential
/// and zero on the wall, lap w = w'' + kappa w' (polar form at r = R), so
///   b = t [ (a_s - a_np) . t / nu - kappa w'_t ] / 2,
/// with t the unit tangent and w'_t = (w . t)/d the linear estimate of the wall shear
/// from the fluid particle's relative velocity `w` at distance `d`. Only the tangential
/// part is kept: the normal part of the balance is carried by the pressure across the
/// layer and its SPH estimate is the noisier one.
#[inline]
pub fn wall_curvature(
    nu: f64,
    a_wall: DVec2,
    a_non_viscous: DVec2,
    w: DVec2,
    d: f64,
    normal: DVec2,
    kappa: f64,
) -> DVec2 {
    let t = normal.perp();
    let shear = w.dot(t) / d;
    0.5 * t * ((a_wall - a_non_viscous).dot(t) / nu - kappa * shear)
}

/// The part of the relative velocity, ghost minus fluid, that the wall curvature `b` adds
/// to the linear continuation for a fluid particle at distance `d_fluid` and a body
/// particle at depth `depth_body`: with w = a n + b n^2 through w(0) = 0 and the fluid
/// particle's value, w(-depth) = -(depth/d_fluid) w_f + b depth (d_fluid + depth).
#[inline]
pub fn curvature_continuation(b: DVec2, d_fluid: f64, depth_body: f64) -> DVec2 {
    let depth = depth_body.max(0.0);
    b * (depth * (d_fluid + depth))
}

/// No-slip factor of the viscous term for a pair of a fluid particle at distance
/// `d_fluid` outside a body outline and a body particle at depth `depth_body` inside it
/// (after Morris, Fox & Zhu 1997): the body particle takes, for this pair, the
/// velocity u_s - (u_f - u_s) depth_body / d_fluid, the linear continuation of the fluid's
/// velocity through the outline that vanishes relative to the body on the outline, so the
/// relative velocity is the plain one times beta = 1 + depth_body / d_fluid, capped at
/// `max_factor` (a fluid particle almost on the outline would make it unbounded).
/// Without it the body's interior holds the wall velocity at every depth and the viscous
/// term sees a kink at the outline: the wall shear of a Stokes layer a few spacings thick
/// comes out too small and too close to the velocity's phase (docs/validation.md).
#[inline]
pub fn no_slip_factor(d_fluid: f64, depth_body: f64, max_factor: f64) -> f64 {
    let depth = depth_body.max(0.0);
    if d_fluid * max_factor <= d_fluid + depth {
        return max_factor;
    }
    1.0 + depth / d_fluid
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // index loops read like the equations
mod tests {
    use super::*;
    use crate::equations::correction::{correction_pass, CorrectionMode};
    use crate::equations::kernel_gradient;
    use crate::equations::testing::Lattice;

    fn laplacian(
        lat: &Lattice,
        i: usize,
        corr: &[crate::equations::correction::Correction],
    ) -> DVec2 {
        let f = lat.fields();
        let mut s = DVec2::ZERO;
        for nb in lat.nl.of(i) {
            let x_ij = f.x[nb.j] - f.x[i];
            let gw = corr[i].l * kernel_gradient(nb.f, x_ij);
            s += viscous_term(
                1.0,
                f.v[nb.j] - f.v[i],
                x_ij / x_ij.length_squared(),
                corr[i].g,
                gw,
                f.volume(nb.j),
            );
        }
        // viscous_term(2nu = 1) is sum (u_j - u_i)(-F_ij) V_j = nabla^2 u / 2
        s * 2.0
    }

    /// nabla^2 of a quadratic field on a regular lattice: u = (x^2 + y^2, x y - 3 y^2)
    /// has nabla^2 u = (4, -6).
    #[test]
    fn laplacian_of_quadratic_field() {
        let mut lat = Lattice::new(30, 0.04, 0.0);
        for i in 0..lat.x.len() {
            let p = lat.x[i] - DVec2::splat(0.6);
            lat.v[i] = DVec2::new(p.x * p.x + p.y * p.y, p.x * p.y - 3.0 * p.y * p.y);
        }
        let mut corr = Vec::new();
        correction_pass(&lat.fields(), &lat.nl, 0.6, CorrectionMode::All, &mut corr);
        for i in lat.interior(1.0) {
            let l = laplacian(&lat, i, &corr);
            assert!(
                (l - DVec2::new(4.0, -6.0)).length() < 0.02 * 7.2,
                "{i}: {l}"
            );
        }
    }

    /// The Laplacian of a linear field vanishes, also on a disordered set (the G_i term
    /// removes the first-order error of the plain Morris form).
    #[test]
    fn laplacian_of_linear_field_is_small_on_disordered_particles() {
        let mut lat = Lattice::new(30, 0.04, 0.2);
        for i in 0..lat.x.len() {
            let p = lat.x[i];
            lat.v[i] = DVec2::new(3.0 * p.x - p.y, 2.0 * p.y);
        }
        let mut corr = Vec::new();
        correction_pass(&lat.fields(), &lat.nl, 0.6, CorrectionMode::All, &mut corr);
        // scale: |grad u| / dx ~ 3 / 0.04 = 75
        let worst = lat
            .interior(1.0)
            .into_iter()
            .map(|i| laplacian(&lat, i, &corr).length())
            .fold(0.0, f64::max);
        assert!(worst < 0.1 * 75.0, "worst {worst}");
    }

    /// Uniform pressure exerts no net force on an interior particle of a regular lattice,
    /// and a linear pressure field gives -grad p / rho.
    #[test]
    fn pressure_gradient_of_linear_field() {
        let mut lat = Lattice::new(30, 0.04, 0.0);
        for i in 0..lat.x.len() {
            lat.p[i] = 5.0 - 2.0 * lat.x[i].y + 0.5 * lat.x[i].x;
        }
        let mut corr = Vec::new();
        correction_pass(&lat.fields(), &lat.nl, 0.6, CorrectionMode::All, &mut corr);
        let f = lat.fields();
        for i in lat.interior(1.0) {
            let mut a = DVec2::ZERO;
            for nb in lat.nl.of(i) {
                let x_ij = f.x[nb.j] - f.x[i];
                let gw = corr[i].l * kernel_gradient(nb.f, x_ij);
                a += pressure_term(f.mass[nb.j], f.p[i], f.p[nb.j], gw);
            }
            assert!((a - DVec2::new(-0.5, 2.0)).length() < 1e-9, "{a}");
        }
    }
}

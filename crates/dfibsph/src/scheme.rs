//! The DFIB-SPH scheme: assembles the terms of `equations` into the rates of change
//! (a_i = du_i/dt without the virtual force, drho_i/dt) at one particle state.
//! One call is one force evaluation; a Beeman step makes two.
//!
//! Passes over the neighbour list:
//!   1. correction matrices L_i (Eq. 8) and Schwaiger sums G_i;
//!   2. renormalised density gradients <grad rho>_i (Eq. 6);
//!   3. with the quadratic no-slip only: the wall curvature seen by fluid particles
//!      next to a body (`momentum::wall_curvature`, from their pressure term);
//!   4. continuity (Eqs. 5-6) and momentum (Eq. 7) together, plus the Monaghan-Kos
//!      viscous time-step factor.
//!
//! Pair rules: wall particles get only the continuity divergence term (they do not
//! move); the delta-SPH diffusion acts between pairs of non-wall particles only, since
//! the renormalised gradient is not defined on the wall's outer layers.

use crate::equations::continuity::{diffusion_term, divergence_term, psi};
use crate::equations::correction::{correction_pass, Correction, CorrectionMode};
use crate::equations::density_gradient::density_gradient_pass;
use crate::equations::momentum::{
    curvature_continuation, no_slip_factor, pressure_term, viscous_term, wall_curvature, BodyNoSlip,
};
use crate::equations::{kernel_gradient, Fields};
use crate::kernel::Wendland;
use crate::neighbours::NeighbourList;
use crate::particles::Kind;
use glam::DVec2;
use rayon::prelude::*;

/// The physical and numerical constants of the scheme.
#[derive(Clone, Copy, Debug)]
pub struct Scheme {
    pub kernel: Wendland,
    /// Reference sound speed c0.
    pub c0: f64,
    /// delta-SPH coefficient delta.
    pub delta: f64,
    /// Kinematic viscosity nu = 1/Re.
    pub nu: f64,
    /// Gravity (0, -1/Fr^2), or zero.
    pub gravity: DVec2,
    /// Smallest eigenvalue of A_i for which the gradient correction is applied.
    pub correction_min_eigenvalue: f64,
    /// Where the kernel gradient correction applies.
    pub correction_mode: CorrectionMode,
    /// How body particles enter the viscous term of their fluid neighbours.
    pub body_no_slip: BodyNoSlip,
    /// Cap of the no-slip factor on fluid-body pairs (`momentum::no_slip_factor`);
    /// not used with plain body velocities.
    pub no_slip_max_factor: f64,
}

/// Rates of change from one evaluation, plus scratch that later passes and output reuse.
#[derive(Clone, Debug, Default)]
pub struct Rates {
    pub acc: Vec<DVec2>,
    pub drho: Vec<f64>,
    /// Largest |h u_ij . x_ij / (r_ij^2 + 0.01 h^2)| over all pairs (Monaghan & Kos).
    pub mu_max: f64,
    pub corrections: Vec<Correction>,
    pub grad_rho: Vec<DVec2>,
    /// p_j / rho_j^2 of every particle, computed once per evaluation for the pair loop.
    pub p_over_rho2: Vec<f64>,
    /// Wall curvature b_i (`momentum::wall_curvature`) of fluid particles within a kernel
    /// support of a body outline, zero elsewhere; empty without the quadratic no-slip.
    pub wall_curvature: Vec<DVec2>,
}

/// What the earlier passes of one evaluation computed, for the pair loop.
#[derive(Clone, Copy)]
struct Precomputed<'a> {
    corr: &'a [Correction],
    grad_rho: &'a [DVec2],
    p_rho2: &'a [f64],
    /// Wall curvature per particle; empty without the quadratic no-slip.
    curv: &'a [DVec2],
}

/// Regularisation of 1/|x_ij|^2 against coincident particles, as a fraction of h^2.
const R2_EPS: f64 = 1e-4;

impl Scheme {
    /// One force evaluation at the state `fields` with neighbour list `nl`.
    pub fn evaluate(&self, fields: &Fields, nl: &NeighbourList, out: &mut Rates) {
        correction_pass(
            fields,
            nl,
            self.correction_min_eigenvalue,
            self.correction_mode,
            &mut out.corrections,
        );
        density_gradient_pass(fields, nl, &out.corrections, &mut out.grad_rho);
        let n = fields.len();
        out.acc.resize(n, DVec2::ZERO);
        out.drho.resize(n, 0.0);
        out.p_over_rho2.resize(n, 0.0);
        out.p_over_rho2
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, q)| *q = fields.p[i] / (fields.rho[i] * fields.rho[i]));
        if self.body_no_slip.uses_wall_curvature() {
            self.wall_curvature_pass(
                fields,
                nl,
                &out.corrections,
                &out.p_over_rho2,
                &mut out.wall_curvature,
            );
        } else {
            out.wall_curvature.clear();
        }
        let pre = Precomputed {
            corr: &out.corrections,
            grad_rho: &out.grad_rho,
            p_rho2: &out.p_over_rho2,
            curv: &out.wall_curvature,
        };
        out.mu_max = out
            .acc
            .par_iter_mut()
            .zip(out.drho.par_iter_mut())
            .enumerate()
            .map(|(i, (acc, drho))| {
                let (a, d, mu) = self.rates_at(fields, nl, &pre, i);
                *acc = a;
                *drho = d;
                mu
            })
            .reduce(|| 0.0, f64::max);
    }

    /// Wall curvature b_i of every fluid particle within a kernel support of a body
    /// outline, from its non-viscous acceleration (pressure term plus gravity) at this
    /// state; zero for every other particle.
    fn wall_curvature_pass(
        &self,
        f: &Fields,
        nl: &NeighbourList,
        corr: &[Correction],
        p_rho2: &[f64],
        out: &mut Vec<DVec2>,
    ) {
        let (support, h) = (self.kernel.support(), self.kernel.h());
        out.resize(f.len(), DVec2::ZERO);
        out.par_iter_mut().enumerate().for_each(|(i, b)| {
            *b = DVec2::ZERO;
            let nb = &f.near_body[i];
            if f.kind[i] != Kind::Fluid || nb.distance >= support {
                return;
            }
            let xi = f.x[i];
            let mut a_np = self.gravity;
            for n in nl.of(i) {
                let gw = corr[i].l * kernel_gradient(n.f, f.x_ij(xi, n.j));
                a_np += pressure_term(f.mass[n.j], p_rho2[i], p_rho2[n.j], gw);
            }
            // a particle almost on the outline would make the shear estimate unbounded
            let d = nb.distance.max(0.25 * h);
            let w = f.v[i] - nb.velocity;
            *b = wall_curvature(
                self.nu,
                nb.acceleration,
                a_np,
                w,
                d,
                nb.normal,
                nb.curvature,
            );
        });
    }

    /// How pair (i, j) enters the viscous term: its plain relative velocity u_j - u_i
    /// times the returned factor, plus the returned extra relative velocity. For a
    /// fluid-body pair with the no-slip continuation on, the body particle's velocity is
    /// replaced by the fluid's continued through the outline: the factor is beta, and
    /// the extra part is the curvature term of the quadratic continuation (the same for
    /// (i, j) and (j, i) up to sign, so the pair forces stay equal and opposite).
    /// Otherwise (1, 0).
    #[inline]
    pub(crate) fn viscous_continuation(
        &self,
        f: &Fields,
        curv: &[DVec2],
        i: usize,
        j: usize,
    ) -> (f64, DVec2) {
        let Some(max) = self.body_no_slip.factor_cap(self.no_slip_max_factor) else {
            return (1.0, DVec2::ZERO);
        };
        let nb = f.near_body;
        let (fluid, body, sign) = match (f.kind[i], f.kind[j]) {
            (Kind::Fluid, Kind::Body) => (i, j, 1.0),
            (Kind::Body, Kind::Fluid) => (j, i, -1.0),
            _ => return (1.0, DVec2::ZERO),
        };
        let (d_f, depth) = (nb[fluid].distance, -nb[body].distance);
        let beta = no_slip_factor(d_f, depth, max);
        match curv.get(fluid) {
            Some(&b) => (beta, sign * curvature_continuation(b, d_f, depth)),
            None => (beta, DVec2::ZERO),
        }
    }

    /// a_i, drho_i/dt and the largest Monaghan-Kos factor over i's pairs.
    #[inline]
    fn rates_at(
        &self,
        f: &Fields,
        nl: &NeighbourList,
        pre: &Precomputed,
        i: usize,
    ) -> (DVec2, f64, f64) {
        let Precomputed {
            corr,
            grad_rho,
            p_rho2,
            curv,
        } = *pre;
        let h = self.kernel.h();
        let (xi, ui, rho_i) = (f.x[i], f.v[i], f.rho[i]);
        let l = corr[i].l;
        if f.kind[i] == Kind::Wall {
            let mut drho = 0.0;
            for nb in nl.of(i) {
                let gw = l * kernel_gradient(nb.f, f.x_ij(xi, nb.j));
                drho += divergence_term(rho_i, f.v[nb.j] - ui, gw, f.volume(nb.j));
            }
            return (DVec2::ZERO, drho, 0.0);
        }
        let delta_h_c0 = self.delta * h * self.c0;
        let two_nu = 2.0 * self.nu;
        let (g_i, grad_rho_i) = (corr[i].g, grad_rho[i]);
        let (eps2, mk_eps2) = (R2_EPS * h * h, 0.01 * h * h);
        let mut acc = DVec2::ZERO;
        let mut drho = 0.0;
        let mut mu_max: f64 = 0.0;
        for nb in nl.of(i) {
            let j = nb.j;
            let x_ij = f.x_ij(xi, j);
            let r2 = x_ij.length_squared();
            let gw = l * kernel_gradient(nb.f, x_ij);
            let rho_j = f.rho[j];
            let v_j = f.mass[j] / rho_j;
            let u_ji = f.v[j] - ui;
            drho += divergence_term(rho_i, u_ji, gw, v_j);
            let x_over_r2 = x_ij / (r2 + eps2);
            if f.kind[j] != Kind::Wall {
                let ps = psi(rho_j - rho_i, x_over_r2, grad_rho_i, grad_rho[j]);
                drho += diffusion_term(delta_h_c0, ps, gw, v_j);
            }
            acc += pressure_term(f.mass[j], p_rho2[i], p_rho2[j], gw);
            let (beta, extra) = self.viscous_continuation(f, curv, i, j);
            // the same value either way; the linear continuation keeps the order of
            // operations it was validated with (docs/validation.md), bit for bit
            acc += if curv.is_empty() {
                viscous_term(two_nu, u_ji, x_over_r2, g_i, gw, v_j) * beta
            } else {
                viscous_term(two_nu, u_ji * beta + extra, x_over_r2, g_i, gw, v_j)
            };
            mu_max = mu_max.max((h * u_ji.dot(x_ij) / (r2 + mk_eps2)).abs());
        }
        (acc + self.gravity, drho, mu_max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::equations::testing::Lattice;
    use crate::equations::NearBody;

    const NU: f64 = 0.01;
    const SHEAR: f64 = 2.0;

    /// A plane shear profile u = G n + B n^2 (n = y - y_w) over a flat body outline at
    /// y_w, midway between lattice rows 9 and 10: rows 0-9 are body particles at rest,
    /// the rest fluid. The pressure p = 1 + P x drives the plane Poiseuille part, P =
    /// 2 nu B, so the whole profile is a steady state of the Navier-Stokes equations.
    /// Returns the lattice, its surface distances and the rates at that state.
    fn shear_flow(cont: BodyNoSlip, curvature: f64) -> (Lattice, Vec<f64>, Rates) {
        let mut lat = Lattice::new(30, 0.04, 0.0);
        let y_w = 9.5 * lat.dx;
        let dist: Vec<f64> = lat.x.iter().map(|x| x.y - y_w).collect();
        for (i, &d) in dist.iter().enumerate() {
            lat.p[i] = 2.0 * NU * curvature * lat.x[i].x;
            if d < 0.0 {
                lat.kind[i] = Kind::Body;
            } else {
                lat.v[i] = DVec2::new(SHEAR * d + curvature * d * d, 0.0);
            }
        }
        let near: Vec<NearBody> = dist
            .iter()
            .map(|&d| NearBody {
                distance: d,
                normal: DVec2::Y,
                curvature: 0.0,
                ..NearBody::FAR
            })
            .collect();
        let rates = evaluate_with(&lat, &near, cont);
        (lat, dist, rates)
    }

    /// The rates of a lattice state with the given body proximities and continuation
    /// (no gravity, uncorrected kernel gradients as in the shipped cases).
    fn evaluate_with(lat: &Lattice, near: &[NearBody], cont: BodyNoSlip) -> Rates {
        let scheme = Scheme {
            kernel: lat.kernel,
            c0: 10.0,
            delta: 0.1,
            nu: NU,
            gravity: DVec2::ZERO,
            correction_min_eigenvalue: 0.3,
            correction_mode: CorrectionMode::None,
            body_no_slip: cont,
            no_slip_max_factor: 100.0,
        };
        let mut rates = Rates::default();
        let fields = Fields {
            near_body: near,
            ..lat.fields()
        };
        scheme.evaluate(&fields, &lat.nl, &mut rates);
        rates
    }

    fn couette(cont: BodyNoSlip) -> (Lattice, Vec<f64>, Rates) {
        shear_flow(cont, 0.0)
    }

    /// Columns far enough from the lattice's side edges that their kernels are full.
    fn central(lat: &Lattice, x: DVec2) -> bool {
        let s = lat.kernel.support() + 0.5 * lat.dx;
        let w = (lat.n - 1) as f64 * lat.dx;
        x.x > s && x.x < w - s
    }

    /// With the velocity continued linearly through the outline, the viscous
    /// acceleration of a linear profile vanishes next to the body as in the interior;
    /// with plain body velocities the first fluid rows see a kink.
    #[test]
    fn extrapolated_no_slip_keeps_a_linear_profile_at_rest() {
        let scale = NU * SHEAR / 0.04; // nu |grad u| / dx
        for (cont, expect_small) in [
            (BodyNoSlip::Extrapolated, true),
            (BodyNoSlip::Quadratic, true),
            (BodyNoSlip::Plain, false),
        ] {
            let (lat, dist, rates) = couette(cont);
            let worst = (0..lat.x.len())
                .filter(|&i| central(&lat, lat.x[i]))
                .filter(|&i| dist[i] > 0.0 && dist[i] < 3.0 * lat.dx)
                .map(|i| rates.acc[i].length())
                .fold(0.0, f64::max);
            if expect_small {
                assert!(worst < 1e-9 * scale, "{cont:?}: worst {worst}");
            } else {
                assert!(worst > 0.3 * scale, "{cont:?}: worst {worst}");
            }
        }
    }

    /// The viscous force on the body per unit outline length is the wall shear stress
    /// rho nu G of the Couette profile (rho = 1). With the extrapolation it comes within
    /// 5 % (measured 3.6 % low: the lattice sum of the Morris form at h = 1.2 dx); with
    /// plain body velocities every fluid-body pair sees only the fluid particle's part of
    /// the velocity difference, and the stress comes out half (measured 0.48).
    #[test]
    fn extrapolated_no_slip_gives_the_wall_shear_stress() {
        for (cont, expect) in [(BodyNoSlip::Extrapolated, 1.0), (BodyNoSlip::Plain, 0.5)] {
            let (lat, dist, rates) = couette(cont);
            // one column of body particles in the middle of the lattice
            let column = 15.0 * lat.dx;
            let f: DVec2 = (0..lat.x.len())
                .filter(|&i| dist[i] < 0.0 && (lat.x[i].x - column).abs() < 0.25 * lat.dx)
                .map(|i| lat.mass[i] * rates.acc[i])
                .sum();
            let stress = f / lat.dx;
            let ratio = stress.x / (NU * SHEAR);
            assert!((ratio - expect).abs() < 0.05 * expect, "{cont:?}: {ratio}");
            assert!(stress.y.abs() < 1e-9, "{stress}");
        }
    }

    /// A plane Couette-Poiseuille profile next to the body is a steady state: with the
    /// quadratic continuation the first fluid rows stay at rest (the viscous term carries
    /// the profile's curvature right up to the outline and balances the pressure
    /// gradient); with the linear one they see the kink in the continued curvature.
    #[test]
    fn quadratic_no_slip_keeps_a_poiseuille_profile_at_rest() {
        const B: f64 = 25.0;
        let scale = 2.0 * NU * B; // the pressure and viscous accelerations balanced
        let worst = |cont| {
            let (lat, dist, rates) = shear_flow(cont, B);
            (0..lat.x.len())
                .filter(|&i| central(&lat, lat.x[i]))
                .filter(|&i| dist[i] > 0.0 && dist[i] < 3.0 * lat.dx)
                .map(|i| rates.acc[i].length())
                .fold(0.0, f64::max)
        };
        let quadratic = worst(BodyNoSlip::Quadratic);
        let linear = worst(BodyNoSlip::Extrapolated);
        // measured 0.009 and 0.25 of the scale; what is left with the quadratic
        // continuation is the lattice error of the uncorrected pressure gradient
        assert!(
            quadratic < 0.02 * scale,
            "quadratic: {quadratic} (scale {scale})"
        );
        assert!(linear > 0.15 * scale, "linear: {linear} (scale {scale})");
    }

    /// Azimuthal flow round a fixed circle, u_theta = a (r - R^2/r), has lap u = 0 and a
    /// purely radial pressure gradient, so its tangential viscous acceleration vanishes;
    /// at the wall the profile's curvature is all the kappa w' term of the wall
    /// curvature (u'' = -2a/R = -kappa u'). With the quadratic continuation the first
    /// fluid rings see a smaller tangential viscous acceleration than with the linear
    /// one, which continues the profile without its curvature.
    #[test]
    fn quadratic_no_slip_carries_the_outline_curvature() {
        use crate::body::{Circle, Shape};
        let mut lat = Lattice::new(40, 0.04, 0.0);
        let centre = DVec2::splat(19.5 * lat.dx);
        let circle = Circle { radius: 0.3 };
        let a = 1.0;
        let near: Vec<NearBody> = lat
            .x
            .iter()
            .map(|x| {
                let local = *x - centre;
                NearBody {
                    distance: circle.signed_distance(local),
                    normal: circle.outward_normal(local),
                    curvature: circle.curvature(local),
                    ..NearBody::FAR
                }
            })
            .collect();
        let big_r = circle.radius;
        for (i, nb) in near.iter().enumerate() {
            let r = lat.x[i] - centre;
            if nb.distance < 0.0 {
                lat.kind[i] = Kind::Body;
            } else {
                let rl = r.length();
                lat.v[i] = a * (rl - big_r * big_r / rl) * r.perp() / rl;
            }
        }
        let scale = NU * 2.0 * a / big_r; // nu |u''| at the wall
        let support = lat.kernel.support();
        let rms = |cont| {
            let rates = evaluate_with(&lat, &near, cont);
            let e: Vec<f64> = (0..lat.x.len())
                .filter(|&i| near[i].distance > 0.0 && near[i].distance < 3.0 * lat.dx)
                .filter(|&i| (lat.x[i] - centre).length() < 19.5 * lat.dx - support)
                .map(|i| rates.acc[i].dot(near[i].normal.perp()))
                .collect();
            (e.iter().map(|v| v * v).sum::<f64>() / e.len() as f64).sqrt()
        };
        let quadratic = rms(BodyNoSlip::Quadratic);
        let linear = rms(BodyNoSlip::Extrapolated);
        // rms over the first rings, measured: quadratic 0.12, linear 0.18 of the scale,
        // and 0.26 with the sign of the curvature term reversed. What is left is the
        // staircase outline of lattice body particles and the pairs that do not lie
        // along the normal.
        assert!(
            quadratic < 0.8 * linear,
            "quadratic {quadratic}, linear {linear}"
        );
        assert!(
            quadratic < 0.2 * scale,
            "quadratic {quadratic}, scale {scale}"
        );
    }
}

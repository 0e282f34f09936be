//! The DFIB-SPH scheme: assembles the terms of `equations` into the rates of change
//! (a_i = du_i/dt without the virtual force, drho_i/dt) at one particle state.
//! One call is one force evaluation; a Beeman step makes two.
//!
//! Passes over the neighbour list:
//!   1. correction matrices L_i (Eq. 8) and Schwaiger sums G_i;
//!   2. renormalised density gradients <grad rho>_i (Eq. 6);
//!   3. continuity (Eqs. 5-6) and momentum (Eq. 7) together, plus the Monaghan-Kos
//!      viscous time-step factor.
//!
//! Pair rules: wall particles get only the continuity divergence term (they do not
//! move); the delta-SPH diffusion acts between pairs of non-wall particles only, since
//! the renormalised gradient is not defined on the wall's outer layers.

use crate::equations::continuity::{diffusion_term, divergence_term, psi};
use crate::equations::correction::{correction_pass, Correction, CorrectionMode};
use crate::equations::density_gradient::density_gradient_pass;
use crate::equations::momentum::{no_slip_factor, pressure_term, viscous_term};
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
    /// Cap of the no-slip factor on fluid-body pairs of the viscous term
    /// (`momentum::no_slip_factor`), or None for plain body velocities (the paper).
    pub no_slip_max_factor: Option<f64>,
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
        let (corr, grad_rho, p_rho2) = (&out.corrections, &out.grad_rho, &out.p_over_rho2);
        out.mu_max = out
            .acc
            .par_iter_mut()
            .zip(out.drho.par_iter_mut())
            .enumerate()
            .map(|(i, (acc, drho))| {
                let (a, d, mu) = self.rates_at(fields, nl, corr, grad_rho, p_rho2, i);
                *acc = a;
                *drho = d;
                mu
            })
            .reduce(|| 0.0, f64::max);
    }

    /// The no-slip factor of pair (i, j): beta for a fluid-body pair when the no-slip
    /// extrapolation is on (the same for (i, j) and (j, i), so the pair forces stay
    /// equal and opposite), 1 otherwise.
    #[inline]
    fn no_slip_factor_of(&self, f: &Fields, i: usize, j: usize) -> f64 {
        let Some(max) = self.no_slip_max_factor else {
            return 1.0;
        };
        let d = f.surface_distance;
        match (f.kind[i], f.kind[j]) {
            (Kind::Fluid, Kind::Body) => no_slip_factor(d[i], -d[j], max),
            (Kind::Body, Kind::Fluid) => no_slip_factor(d[j], -d[i], max),
            _ => 1.0,
        }
    }

    /// a_i, drho_i/dt and the largest Monaghan-Kos factor over i's pairs.
    #[inline]
    fn rates_at(
        &self,
        f: &Fields,
        nl: &NeighbourList,
        corr: &[Correction],
        grad_rho: &[DVec2],
        p_rho2: &[f64],
        i: usize,
    ) -> (DVec2, f64, f64) {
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
            if f.kind[j] != Kind::Wall {
                let ps = psi(rho_j - rho_i, x_ij, r2 + eps2, grad_rho_i, grad_rho[j]);
                drho += diffusion_term(delta_h_c0, ps, gw, v_j);
            }
            acc += pressure_term(f.mass[j], p_rho2[i], p_rho2[j], gw);
            let visc = viscous_term(two_nu, u_ji, x_ij, r2 + eps2, g_i, gw, v_j);
            acc += visc * self.no_slip_factor_of(f, i, j);
            mu_max = mu_max.max((h * u_ji.dot(x_ij) / (r2 + mk_eps2)).abs());
        }
        (acc + self.gravity, drho, mu_max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::equations::testing::Lattice;

    const NU: f64 = 0.01;
    const SHEAR: f64 = 2.0;

    /// A plane Couette profile u = G (y - y_w) over a flat body outline at y_w, midway
    /// between lattice rows 9 and 10: rows 0-9 are body particles at rest, the rest fluid.
    /// Returns the lattice, its surface distances and the rates at that state.
    fn couette(no_slip_max_factor: Option<f64>) -> (Lattice, Vec<f64>, Rates) {
        let mut lat = Lattice::new(30, 0.04, 0.0);
        let y_w = 9.5 * lat.dx;
        let dist: Vec<f64> = lat.x.iter().map(|x| x.y - y_w).collect();
        for (i, &d) in dist.iter().enumerate() {
            if d < 0.0 {
                lat.kind[i] = Kind::Body;
            } else {
                lat.v[i] = DVec2::new(SHEAR * d, 0.0);
            }
        }
        let scheme = Scheme {
            kernel: lat.kernel,
            c0: 10.0,
            delta: 0.1,
            nu: NU,
            gravity: DVec2::ZERO,
            correction_min_eigenvalue: 0.3,
            correction_mode: CorrectionMode::None,
            no_slip_max_factor,
        };
        let mut rates = Rates::default();
        let fields = Fields {
            surface_distance: &dist,
            ..lat.fields()
        };
        scheme.evaluate(&fields, &lat.nl, &mut rates);
        (lat, dist, rates)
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
        for (max, expect_small) in [(Some(100.0), true), (None, false)] {
            let (lat, dist, rates) = couette(max);
            let worst = (0..lat.x.len())
                .filter(|&i| central(&lat, lat.x[i]))
                .filter(|&i| dist[i] > 0.0 && dist[i] < 3.0 * lat.dx)
                .map(|i| rates.acc[i].length())
                .fold(0.0, f64::max);
            if expect_small {
                assert!(worst < 1e-9 * scale, "{max:?}: worst {worst}");
            } else {
                assert!(worst > 0.3 * scale, "{max:?}: worst {worst}");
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
        for (max, expect) in [(Some(100.0), 1.0), (None, 0.5)] {
            let (lat, dist, rates) = couette(max);
            // one column of body particles in the middle of the lattice
            let column = 15.0 * lat.dx;
            let f: DVec2 = (0..lat.x.len())
                .filter(|&i| dist[i] < 0.0 && (lat.x[i].x - column).abs() < 0.25 * lat.dx)
                .map(|i| lat.mass[i] * rates.acc[i])
                .sum();
            let stress = f / lat.dx;
            let ratio = stress.x / (NU * SHEAR);
            assert!((ratio - expect).abs() < 0.05 * expect, "{max:?}: {ratio}");
            assert!(stress.y.abs() < 1e-9, "{stress}");
        }
    }
}

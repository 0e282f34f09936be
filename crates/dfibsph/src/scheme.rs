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
use crate::equations::momentum::{pressure_term, viscous_term};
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
            acc += viscous_term(two_nu, u_ji, x_ij, r2 + eps2, g_i, gw, v_j);
            mu_max = mu_max.max((h * u_ji.dot(x_ij) / (r2 + mk_eps2)).abs());
        }
        (acc + self.gravity, drho, mu_max)
    }
}

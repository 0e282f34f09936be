//! The fast evaluator: the same terms as `scheme` (the functions of `equations`), with
//! the neighbour work arranged for speed.
//!
//! - Candidate lists with a skin: each particle's neighbours within support + skin,
//!   built from a cell list and reused over steps until some particle has moved more
//!   than half the skin since the build (checked before every evaluation, so a list is
//!   never used past its validity). Particles are sorted by cell when a list is built
//!   at the end of a step.
//! - Each evaluation first filters the candidates down to the pairs within the support;
//!   then two sweeps: (1) the moment matrix A_i and Schwaiger sum G_i (Eq. 8), the raw
//!   density-gradient sum (Eq. 6) and, next to a body with the quadratic no-slip, the
//!   raw pressure sum of the wall curvature, each corrected by L_i after its sum;
//!   (2) the rates (Eqs. 5-7) and the Monaghan-Kos factor.
//! - Canonical sums: every particle's candidates are kept in particle-id order (non-wall
//!   neighbours first, then wall neighbours), the filter keeps that order, and the
//!   non-wall pairs are summed in `LANES` interleaved partial sums added in a fixed
//!   order. A sum is then a function of the state alone: not of the thread count, of
//!   the particles' order in memory or of when the lists were built. `download` gives
//!   the particles in id order, so observers and checkpoints see the same arrays
//!   whatever the memory order, and a resumed run is bit-identical.
//! - The lanes hold no branch: padding entries point at the particle itself, whose
//!   kernel gradient is zero, and add exactly zero to every sum. Fluid-body pairs with
//!   the no-slip continuation, and wall pairs, go through scalar loops of their own.
//! - Scheme options that change the pair arithmetic (periodic axes, the kernel
//!   correction) are type parameters of the sweeps, fixed before the loops.

use super::host::{Evaluator, Reorder};
use super::profile::{Phase, Profile};
use super::Setting;
use crate::equations::continuity::{diffusion_term, divergence_term, psi};
use crate::equations::correction::{
    correction_of, moment_columns, moment_term, touches_body_among, Correction, CorrectionMode,
};
use crate::equations::density_gradient::density_gradient_term;
use crate::equations::momentum::{pressure_term, viscous_term, wall_curvature};
use crate::equations::{kernel_gradient, minimum_image, wrap_axis, Fields, NearBody};
use crate::lanes::{columns, components, Real, Vector, F4, V4};
use crate::neighbours::{CellGrid, CellList};
use crate::particles::{Kind, Particles};
use crate::scheme::{Rates, Scheme};
use glam::{DMat2, DVec2};
use rayon::prelude::*;
use std::time::Instant;

/// Number of interleaved partial sums over a particle's non-wall neighbours.
const LANES: usize = F4::LANES;

/// Skin of the candidate lists, in units of h.
pub const SKIN_OVER_H: f64 = 0.3;

/// Regularisation of 1/|x_ij|^2 against coincident particles, as a fraction of h^2
/// (as in `scheme`).
const R2_EPS: f64 = 1e-4;

/// Particles per rayon task in the sweeps.
const MIN_LEN: usize = 256;

/// What a particle's neighbours read of it in the sweeps, in one cache line of two
/// rows: sweep 1 reads the first, sweep 2 both, each row loaded whole for four
/// neighbours at a time and transposed into lanes (`lanes::columns`).
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(64))]
struct Payload {
    /// x, y, rho, volume.
    a: [f64; 4],
    /// v_x, v_y, mass, p / rho^2.
    b: [f64; 4],
}

impl Payload {
    #[inline(always)]
    fn x(&self) -> DVec2 {
        DVec2::new(self.a[0], self.a[1])
    }
    #[inline(always)]
    fn rho(&self) -> f64 {
        self.a[2]
    }
    #[inline(always)]
    fn volume(&self) -> f64 {
        self.a[3]
    }
    #[inline(always)]
    fn v(&self) -> DVec2 {
        DVec2::new(self.b[0], self.b[1])
    }
    #[inline(always)]
    fn mass(&self) -> f64 {
        self.b[2]
    }
    #[inline(always)]
    fn p_rho2(&self) -> f64 {
        self.b[3]
    }
}

/// Neighbour lists in one array: particle i owns the region `start[i]..start[i + 1]`,
/// of which the first `nonwall[i]` entries are its non-wall neighbours and the next
/// `wall[i]` its wall neighbours.
#[derive(Clone, Debug, Default)]
struct Lists {
    start: Vec<usize>,
    j: Vec<u32>,
    nonwall: Vec<u32>,
    wall: Vec<u32>,
}

impl Lists {
    /// Regions of `room(i)` entries for particles 0..n.
    fn lay_out(&mut self, n: usize, room: impl Fn(usize) -> usize) {
        self.start.clear();
        self.start.push(0);
        let mut end = 0;
        for i in 0..n {
            end += room(i);
            self.start.push(end);
        }
        self.j.resize(end, 0);
        self.nonwall.resize(n, 0);
        self.wall.resize(n, 0);
    }

    /// The room of particle i's region.
    #[inline]
    fn room(&self, i: usize) -> usize {
        self.start[i + 1] - self.start[i]
    }

    #[inline]
    fn nonwall_of(&self, i: usize) -> &[u32] {
        let s = self.start[i];
        &self.j[s..s + self.nonwall[i] as usize]
    }

    #[inline]
    fn wall_of(&self, i: usize) -> &[u32] {
        let s = self.start[i] + self.nonwall[i] as usize;
        &self.j[s..s + self.wall[i] as usize]
    }

    fn bytes(&self) -> usize {
        self.start.capacity() * 8
            + (self.j.capacity() + self.nonwall.capacity() + self.wall.capacity()) * 4
    }
}

/// Disjoint regions of one array, written by parallel workers: region i is
/// `start[i]..start[i + 1]`.
struct Regions<'a, T> {
    data: *mut T,
    start: &'a [usize],
    _borrow: std::marker::PhantomData<&'a mut [T]>,
}

// SAFETY: workers only reach the array through `region`, whose contract gives each
// region to one worker at a time.
unsafe impl<T: Send> Sync for Regions<'_, T> {}

impl<'a, T> Regions<'a, T> {
    fn new(data: &'a mut [T], start: &'a [usize]) -> Self {
        assert!(start.last().is_some_and(|&e| e <= data.len()));
        assert!(start.windows(2).all(|w| w[0] <= w[1]));
        Regions {
            data: data.as_mut_ptr(),
            start,
            _borrow: std::marker::PhantomData,
        }
    }

    /// Region i.
    ///
    /// # Safety
    /// No two live results may come from the same i (each worker takes its own i).
    #[allow(clippy::mut_from_ref)]
    #[inline]
    unsafe fn region(&self, i: usize) -> &mut [T] {
        let (s, e) = (self.start[i], self.start[i + 1]);
        // SAFETY: s <= e <= len (checked in `new`), regions are disjoint, and the
        // caller takes each region once.
        unsafe { std::slice::from_raw_parts_mut(self.data.add(s), e - s) }
    }
}

pub struct FastEvaluator {
    scheme: Scheme,
    period: DVec2,
    /// Cells of at least support + skin.
    grid: CellGrid,
    skin: f64,
    /// Positions at the last build of the candidate lists.
    x_built: Vec<DVec2>,
    candidates: Lists,
    /// The pairs within the support at this evaluation, non-wall part padded to LANES.
    pairs: Lists,
    /// Each pair's kernel factor (dW/dr)/r at this evaluation, beside `pairs.j`.
    factor: Vec<f64>,
    /// Whether a particle has a fluid-body pair that the no-slip continuation changes.
    continued: Vec<bool>,
    payload: Vec<Payload>,
    builds: u64,
    profile: Profile,
}

impl FastEvaluator {
    pub fn new(setting: &Setting) -> Self {
        let support = setting.scheme.kernel.support();
        // a periodic axis holds at least 3 cells of at least support + skin
        let per = setting.period;
        let room = |l: f64| {
            if l > 0.0 {
                l / 3.0 - support
            } else {
                f64::INFINITY
            }
        };
        let skin = (SKIN_OVER_H * setting.scheme.kernel.h())
            .min(room(per.x))
            .min(room(per.y))
            .max(0.0);
        let (lo, hi) = setting.domain;
        FastEvaluator {
            scheme: setting.scheme,
            period: per,
            grid: CellGrid::with_period(lo, hi, support + skin, per),
            skin,
            x_built: Vec::new(),
            candidates: Lists::default(),
            pairs: Lists::default(),
            factor: Vec::new(),
            continued: Vec::new(),
            payload: Vec::new(),
            builds: 0,
            profile: Profile::default(),
        }
    }

    /// How many times the candidate lists were built.
    pub fn builds(&self) -> u64 {
        self.builds
    }

    #[inline(always)]
    fn separation<const PERIODIC: bool>(&self, xi: DVec2, xj: DVec2) -> DVec2 {
        separation::<PERIODIC>(xi, xj, self.period)
    }

    /// `separation` in lanes.
    #[inline(always)]
    fn separation4<const PERIODIC: bool>(&self, xi: V4, xj: V4) -> V4 {
        let d = xj - xi;
        if PERIODIC {
            let per = self.period;
            V4::new(
                d.x.map(|v| wrap_axis(v, per.x)),
                d.y.map(|v| wrap_axis(v, per.y)),
            )
        } else {
            d
        }
    }

    /// Whether some particle moved more than half the skin since the last build.
    fn lists_expired(&self, x: &[DVec2]) -> bool {
        if x.len() != self.x_built.len() {
            return true;
        }
        let per = self.period;
        let max2 = x
            .par_iter()
            .zip(self.x_built.par_iter())
            .map(|(&a, &b)| minimum_image(a - b, per).length_squared())
            .reduce(|| 0.0, f64::max);
        4.0 * max2 > self.skin * self.skin || !max2.is_finite()
    }

    /// Build the candidate lists: every j within support + skin of i, non-wall then
    /// wall, each in id order. The pairs' regions get the same room plus LANES - 1 for
    /// the padding.
    fn build(&mut self, p: &Particles) {
        self.builds += 1;
        let radius = self.scheme.kernel.support() + self.skin;
        let cells = CellList::build(self.grid, &p.x);
        let n = p.len();
        let count: Vec<usize> = (0..n)
            .into_par_iter()
            .with_min_len(MIN_LEN)
            .map(|i| {
                let mut c = 0;
                cells.for_each_near(&p.x, p.x[i], radius, |j, _, _| c += usize::from(j != i));
                c
            })
            .collect();
        let lists = &mut self.candidates;
        lists.lay_out(n, |i| count[i]);
        let regions = Regions::new(&mut lists.j, &lists.start);
        lists
            .nonwall
            .par_iter_mut()
            .zip(lists.wall.par_iter_mut())
            .enumerate()
            .with_min_len(MIN_LEN)
            .for_each_init(
                || (Vec::new(), Vec::new()),
                |(nonwall, wall), (i, (n_nonwall, n_wall))| {
                    nonwall.clear();
                    wall.clear();
                    cells.for_each_near(&p.x, p.x[i], radius, |j, _, _| {
                        if j != i {
                            let e = (p.id[j], j as u32);
                            match p.kind[j] {
                                Kind::Wall => wall.push(e),
                                _ => nonwall.push(e),
                            }
                        }
                    });
                    nonwall.sort_unstable();
                    wall.sort_unstable();
                    // SAFETY: each i is visited once
                    let slot = unsafe { regions.region(i) };
                    let js = nonwall.iter().chain(wall.iter()).map(|e| e.1);
                    for (s, j) in slot.iter_mut().zip(js) {
                        *s = j;
                    }
                    *n_nonwall = nonwall.len() as u32;
                    *n_wall = wall.len() as u32;
                },
            );
        self.x_built.clone_from(&p.x);
        let cand = &self.candidates;
        self.pairs.lay_out(n, |i| cand.room(i) + LANES - 1);
        self.factor.resize(self.pairs.j.len(), 0.0);
    }

    /// The per-particle values the sweeps read of neighbours.
    fn fill_payload(&mut self, p: &Particles) {
        self.payload.resize(p.len(), Payload::default());
        self.payload
            .par_iter_mut()
            .enumerate()
            .with_min_len(MIN_LEN)
            .for_each(|(i, q)| {
                let rho = p.rho[i];
                let (x, v) = (p.x[i], p.v[i]);
                *q = Payload {
                    a: [x.x, x.y, rho, p.mass[i] / rho],
                    b: [v.x, v.y, p.mass[i], p.p[i] / (rho * rho)],
                };
            });
    }

    /// The pairs within the support and sweep 1, in one pass over the particles: for
    /// each particle i, keep its candidates within the support, in order (non-wall part
    /// padded to a multiple of LANES with i itself), store each pair's kernel factor
    /// (dW/dr)/r for sweep 2, flag a pair the no-slip continuation changes, and sum the
    /// moment matrix A_i and Schwaiger sum G_i (Eq. 8) and the raw density gradient
    /// (Eq. 6), corrected by L_i after the sum.
    fn pairs_and_moments<const PERIODIC: bool>(
        &mut self,
        kind: &[Kind],
        continuation: bool,
        out: &mut Rates,
    ) {
        let n = self.payload.len();
        self.continued.resize(n, false);
        out.corrections.resize(n, IDENTITY_CORRECTION);
        out.grad_rho.resize(n, DVec2::ZERO);
        // the outputs move out of self while the sweep reads the rest of it
        let (mut pairs, mut factor, mut continued) = (
            std::mem::take(&mut self.pairs),
            std::mem::take(&mut self.factor),
            std::mem::take(&mut self.continued),
        );
        let this = &*self;
        let slots = Regions::new(&mut pairs.j, &pairs.start);
        let factors = Regions::new(&mut factor, &pairs.start);
        pairs
            .nonwall
            .par_iter_mut()
            .zip(pairs.wall.par_iter_mut())
            .zip(continued.par_iter_mut())
            .zip(
                out.corrections
                    .par_iter_mut()
                    .zip(out.grad_rho.par_iter_mut()),
            )
            .enumerate()
            .with_min_len(MIN_LEN)
            .for_each(|(i, (((n_nonwall, n_wall), cont), (c, grad)))| {
                // SAFETY: each i is visited once
                let (slot, f) = unsafe { (slots.region(i), factors.region(i)) };
                let (k_nonwall, k_wall) = this.keep_within::<PERIODIC>(i, slot);
                let mine = &slot[..k_nonwall + k_wall];
                *n_nonwall = k_nonwall as u32;
                *n_wall = k_wall as u32;
                *cont = continuation
                    && mine[..k_nonwall]
                        .iter()
                        .any(|&j| crosses_outline(kind[i], kind[j as usize]));
                let (a, g, raw) = this.moment_sums::<PERIODIC>(i, mine, k_nonwall, f);
                let s = &this.scheme;
                let mode = s.correction_mode;
                let near = mode.needs_body_neighbours()
                    && touches_body_among(kind, i, mine[..k_nonwall].iter().map(|&j| j as usize));
                *c = correction_of(a, g, kind[i], near, mode, s.correction_min_eigenvalue);
                *grad = c.l_rho * raw;
            });
        (self.pairs, self.factor, self.continued) = (pairs, factor, continued);
    }

    /// Write into `slot` the candidates of particle i within the support, in order:
    /// the non-wall ones padded with i to a multiple of LANES, then the wall ones.
    /// Returns how many of each (padding included).
    #[inline(always)]
    fn keep_within<const PERIODIC: bool>(&self, i: usize, slot: &mut [u32]) -> (usize, usize) {
        let support2 = self.scheme.kernel.support().powi(2);
        let (pl, period) = (&self.payload, self.period);
        let xi = pl[i].x();
        let within = |j: u32| {
            separation::<PERIODIC>(xi, pl[j as usize].x(), period).length_squared() < support2
        };
        // branch-free: every candidate is written, only those within advance k
        let mut k = 0;
        for &j in self.candidates.nonwall_of(i) {
            slot[k] = j;
            k += usize::from(within(j));
        }
        while k % LANES != 0 {
            slot[k] = i as u32;
            k += 1;
        }
        let k_nonwall = k;
        for &j in self.candidates.wall_of(i) {
            slot[k] = j;
            k += usize::from(within(j));
        }
        (k_nonwall, k - k_nonwall)
    }

    /// A_i, G_i and the raw density-gradient sum of particle i over its pairs `js`
    /// (the first `k_nonwall` in lanes); stores each pair's kernel factor in `f`.
    #[inline(always)]
    fn moment_sums<const PERIODIC: bool>(
        &self,
        i: usize,
        js: &[u32],
        k_nonwall: usize,
        f: &mut [f64],
    ) -> (DMat2, DVec2, DVec2) {
        let k = &self.scheme.kernel;
        let pl = &self.payload;
        let me = &pl[i];
        let (xi, rho_i) = (me.x(), me.rho());
        let (xi4, rho_i4) = (V4::splat(xi), F4::splat(rho_i));
        let (mut c0, mut c1, mut g, mut raw) =
            (V4::default(), V4::default(), V4::default(), V4::default());
        let (nonwall, wall) = js.split_at(k_nonwall);
        let (f_nonwall, f_wall) = f.split_at_mut(k_nonwall);
        for (chunk, f4) in nonwall
            .chunks_exact(LANES)
            .zip(f_nonwall.chunks_exact_mut(LANES))
        {
            let [x, y, rho, vol] = columns(gather(pl, chunk).map(|p| &p.a));
            let x_ij = self.separation4::<PERIODIC>(xi4, V4::new(x, y));
            let factor = k.dwdr_over_r_within(x_ij.dot(x_ij).sqrt());
            f4.copy_from_slice(&factor.to_array());
            let gw = kernel_gradient(factor, x_ij);
            let gw_v = gw * vol;
            let (m0, m1) = moment_columns(gw_v, x_ij);
            c0 += m0;
            c1 += m1;
            g += gw_v;
            raw += density_gradient_term(rho - rho_i4, vol, gw);
        }
        let mut a = DMat2::from_cols(c0.sum(), c1.sum());
        let (mut g, mut raw) = (g.sum(), raw.sum());
        for (&j, fj) in wall.iter().zip(f_wall.iter_mut()) {
            let q = &pl[j as usize];
            let x_ij = self.separation::<PERIODIC>(xi, q.x());
            *fj = k.dwdr_over_r_within(x_ij.length());
            let gw = kernel_gradient(*fj, x_ij);
            let gw_v = gw * q.volume();
            a += moment_term(gw_v, x_ij);
            g += gw_v;
            raw += density_gradient_term(q.rho() - rho_i, q.volume(), gw);
        }
        (a, g, raw)
    }

    /// The wall curvature of every fluid particle within a support of a body outline
    /// (`wall_curvature_at`), once the corrections are known.
    fn sweep_curvature<const PERIODIC: bool>(
        &self,
        kind: &[Kind],
        v: &[DVec2],
        near_body: &[NearBody],
        out: &mut Rates,
    ) {
        let n = self.payload.len();
        let with_curvature =
            self.scheme.body_no_slip.uses_wall_curvature() && !near_body.is_empty();
        // the curvature's pressure sum visits only fluid particles within a support of
        // an outline (a few hundred), so it runs apart from sweep 1
        out.wall_curvature
            .resize(if with_curvature { n } else { 0 }, DVec2::ZERO);
        let corr = &out.corrections;
        out.wall_curvature
            .par_iter_mut()
            .enumerate()
            .with_min_len(MIN_LEN)
            .for_each(|(i, b)| {
                *b = self.wall_curvature_at::<PERIODIC>(i, kind[i], v[i], corr[i].l, &near_body[i]);
            });
    }

    /// The pairs of particle i with their stored kernel factors: non-wall, then wall.
    #[inline(always)]
    fn pairs_of(&self, i: usize) -> (&[u32], &[f64], &[u32], &[f64]) {
        let s = self.pairs.start[i];
        let (nw, w) = (self.pairs.nonwall[i] as usize, self.pairs.wall[i] as usize);
        (
            &self.pairs.j[s..s + nw],
            &self.factor[s..s + nw],
            &self.pairs.j[s + nw..s + nw + w],
            &self.factor[s + nw..s + nw + w],
        )
    }

    /// Wall curvature b_i (`momentum::wall_curvature`) of a fluid particle within a
    /// kernel support of a body outline, from its non-viscous acceleration (pressure
    /// term, corrected by L_i after the sum, plus gravity); zero elsewhere.
    #[inline]
    fn wall_curvature_at<const PERIODIC: bool>(
        &self,
        i: usize,
        kind: Kind,
        v: DVec2,
        l: DMat2,
        nb: &NearBody,
    ) -> DVec2 {
        let s = &self.scheme;
        let (support, h) = (s.kernel.support(), s.kernel.h());
        if kind != Kind::Fluid || nb.distance >= support {
            return DVec2::ZERO;
        }
        let me = &self.payload[i];
        let mut raw = DVec2::ZERO;
        let (nonwall, f_nonwall, wall, f_wall) = self.pairs_of(i);
        for (&j, &f) in nonwall.iter().zip(f_nonwall).chain(wall.iter().zip(f_wall)) {
            let q = &self.payload[j as usize];
            let x_ij = self.separation::<PERIODIC>(me.x(), q.x());
            raw += pressure_term(q.mass(), me.p_rho2(), q.p_rho2(), kernel_gradient(f, x_ij));
        }
        let a_np = s.gravity + l * raw;
        // a particle almost on the outline would make the shear estimate unbounded
        let d = nb.distance.max(0.25 * h);
        wall_curvature(
            s.nu,
            nb.acceleration,
            a_np,
            v - nb.velocity,
            d,
            nb.normal,
            nb.curvature,
        )
    }

    /// Sweep 2: a_i and drho_i/dt of every particle; returns the largest Monaghan-Kos
    /// factor.
    fn sweep_rates<const PERIODIC: bool, const CORRECTED: bool>(
        &self,
        fields: &Fields,
        out: &mut Rates,
    ) -> f64 {
        let n = self.payload.len();
        out.acc.resize(n, DVec2::ZERO);
        out.drho.resize(n, 0.0);
        let (corr, grad, curv) = (&out.corrections, &out.grad_rho, &out.wall_curvature);
        out.acc
            .par_iter_mut()
            .zip(out.drho.par_iter_mut())
            .enumerate()
            .with_min_len(MIN_LEN)
            .map(|(i, (acc, drho))| {
                let (a, d, mu) = if fields.kind[i] == Kind::Wall {
                    (
                        DVec2::ZERO,
                        self.wall_rates::<PERIODIC, CORRECTED>(i, &corr[i]),
                        0.0,
                    )
                } else if self.continued[i] {
                    self.continued_rates::<PERIODIC, CORRECTED>(fields, i, corr, grad, curv)
                } else {
                    self.rates_at::<PERIODIC, CORRECTED>(i, corr, grad)
                };
                *acc = a;
                *drho = d;
                mu
            })
            .reduce(|| 0.0, f64::max)
    }

    /// The pair geometry from the pair's kernel factor: x_ij, the (corrected) kernel
    /// gradient, x_ij/(|x_ij|^2 + eps) and the Monaghan-Kos denominator.
    #[inline(always)]
    fn pair<const PERIODIC: bool, const CORRECTED: bool>(
        &self,
        xi: DVec2,
        l: &DMat2,
        q: &Payload,
        factor: f64,
    ) -> (DVec2, DVec2, DVec2, f64) {
        let h = self.scheme.kernel.h();
        let x_ij = self.separation::<PERIODIC>(xi, q.x());
        let r2 = x_ij.length_squared();
        let raw = kernel_gradient(factor, x_ij);
        let gw = if CORRECTED { *l * raw } else { raw };
        let x_over_r2 = x_ij * (1.0 / (r2 + R2_EPS * h * h));
        (x_ij, gw, x_over_r2, r2 + 0.01 * h * h)
    }

    /// Rates of a fluid or body particle without a continued pair: the non-wall pairs
    /// in lanes, then the wall pairs (no delta-SPH diffusion across the wall).
    #[inline(always)]
    fn rates_at<const PERIODIC: bool, const CORRECTED: bool>(
        &self,
        i: usize,
        corr: &[Correction],
        grad: &[DVec2],
    ) -> (DVec2, f64, f64) {
        let s = &self.scheme;
        let h = s.kernel.h();
        let pl = &self.payload;
        let me = &pl[i];
        let (xi, ui, rho_i, pr_i) = (me.x(), me.v(), me.rho(), me.p_rho2());
        let (l, g_i, grad_i) = (corr[i].l, corr[i].g, grad[i]);
        let delta_h_c0 = s.delta * h * s.c0;
        let two_nu = 2.0 * s.nu;
        let (eps2, mk_eps2) = (R2_EPS * h * h, 0.01 * h * h);
        let (xi4, ui4, rho_i4, pr_i4) = (
            V4::splat(xi),
            V4::splat(ui),
            F4::splat(rho_i),
            F4::splat(pr_i),
        );
        let (g_i4, grad_i4) = (V4::splat(g_i), V4::splat(grad_i));
        let mut acc = V4::default();
        let mut drho = F4::default();
        let mut mu = F4::default();
        let (nonwall, f_nonwall, wall, f_wall) = self.pairs_of(i);
        for (chunk, f4) in nonwall
            .chunks_exact(LANES)
            .zip(f_nonwall.chunks_exact(LANES))
        {
            let q = gather(pl, chunk);
            let [x, y, rho, vol] = columns(q.map(|p| &p.a));
            let [vx, vy, mass, p_rho2] = columns(q.map(|p| &p.b));
            let x_ij = self.separation4::<PERIODIC>(xi4, V4::new(x, y));
            let r2 = x_ij.dot(x_ij);
            let raw = kernel_gradient(F4::new([f4[0], f4[1], f4[2], f4[3]]), x_ij);
            let gw = if CORRECTED { mat_vec4(&l, raw) } else { raw };
            let x_over_r2 = x_ij * (F4::splat(1.0) / (r2 + F4::splat(eps2)));
            let u_ji = V4::new(vx, vy) - ui4;
            let grad_j = components(std::array::from_fn(|k| &grad[chunk[k] as usize]));
            let ps = psi(rho - rho_i4, x_over_r2, grad_i4, grad_j);
            drho += divergence_term(rho_i4, u_ji, gw, vol)
                + diffusion_term(F4::splat(delta_h_c0), ps, gw, vol);
            acc += pressure_term(mass, pr_i4, p_rho2, gw)
                + viscous_term(F4::splat(two_nu), u_ji, x_over_r2, g_i4, gw, vol);
            mu = mu.max((F4::splat(h) * u_ji.dot(x_ij) / (r2 + F4::splat(mk_eps2))).abs());
        }
        let mut acc = acc.sum();
        let mut drho = drho.sum();
        let mut mu_max = mu.max_lane();
        for (&j, &f) in wall.iter().zip(f_wall) {
            let q = &pl[j as usize];
            let (x_ij, gw, x_over_r2, mk) = self.pair::<PERIODIC, CORRECTED>(xi, &l, q, f);
            let u_ji = q.v() - ui;
            drho += divergence_term(rho_i, u_ji, gw, q.volume());
            acc += pressure_term(q.mass(), pr_i, q.p_rho2(), gw)
                + viscous_term(two_nu, u_ji, x_over_r2, g_i, gw, q.volume());
            mu_max = mu_max.max((h * u_ji.dot(x_ij) / mk).abs());
        }
        (acc + s.gravity, drho, mu_max)
    }

    /// drho_i/dt of a wall particle: the continuity divergence term only.
    #[inline(never)]
    fn wall_rates<const PERIODIC: bool, const CORRECTED: bool>(
        &self,
        i: usize,
        c: &Correction,
    ) -> f64 {
        let me = &self.payload[i];
        let mut drho = 0.0;
        let (nonwall, f_nonwall, wall, f_wall) = self.pairs_of(i);
        let pairs = nonwall.iter().zip(f_nonwall).chain(wall.iter().zip(f_wall));
        for (&j, &f) in pairs {
            let q = &self.payload[j as usize];
            let (_, gw, _, _) = self.pair::<PERIODIC, CORRECTED>(me.x(), &c.l, q, f);
            drho += divergence_term(me.rho(), q.v() - me.v(), gw, q.volume());
        }
        drho
    }

    /// Rates of a particle with a fluid-body pair under the no-slip continuation
    /// (`Scheme::viscous_continuation`), one pair at a time.
    #[inline(never)]
    fn continued_rates<const PERIODIC: bool, const CORRECTED: bool>(
        &self,
        fields: &Fields,
        i: usize,
        corr: &[Correction],
        grad: &[DVec2],
        curv: &[DVec2],
    ) -> (DVec2, f64, f64) {
        let s = &self.scheme;
        let h = s.kernel.h();
        let me = &self.payload[i];
        let (xi, ui, rho_i, pr_i) = (me.x(), me.v(), me.rho(), me.p_rho2());
        let (l, g_i, grad_i) = (corr[i].l, corr[i].g, grad[i]);
        let delta_h_c0 = s.delta * h * s.c0;
        let two_nu = 2.0 * s.nu;
        let mut acc = DVec2::ZERO;
        let mut drho = 0.0;
        let mut mu_max: f64 = 0.0;
        let (nonwall, f_nonwall, wall, f_wall) = self.pairs_of(i);
        let nonwall = nonwall.iter().zip(f_nonwall).map(|(&j, &f)| (j, f, false));
        let wall = wall.iter().zip(f_wall).map(|(&j, &f)| (j, f, true));
        for (j, f, is_wall) in nonwall.chain(wall) {
            let j = j as usize;
            let q = &self.payload[j];
            let (x_ij, gw, x_over_r2, mk) = self.pair::<PERIODIC, CORRECTED>(xi, &l, q, f);
            let u_ji = q.v() - ui;
            drho += divergence_term(rho_i, u_ji, gw, q.volume());
            if !is_wall {
                let ps = psi(q.rho() - rho_i, x_over_r2, grad_i, grad[j]);
                drho += diffusion_term(delta_h_c0, ps, gw, q.volume());
            }
            let (beta, extra) = s.viscous_continuation(fields, curv, i, j);
            acc += pressure_term(q.mass(), pr_i, q.p_rho2(), gw)
                + viscous_term(two_nu, u_ji * beta + extra, x_over_r2, g_i, gw, q.volume());
            mu_max = mu_max.max((h * u_ji.dot(x_ij) / mk).abs());
        }
        (acc + s.gravity, drho, mu_max)
    }

    fn evaluate_with<const PERIODIC: bool>(
        &mut self,
        p: &Particles,
        near_body: &[NearBody],
        out: &mut Rates,
    ) {
        let t = Instant::now();
        let continuation =
            self.scheme.body_no_slip.factor_cap(1.0).is_some() && !near_body.is_empty();
        self.pairs_and_moments::<PERIODIC>(&p.kind, continuation, out);
        self.sweep_curvature::<PERIODIC>(&p.kind, &p.v, near_body, out);
        let t = self.profile.lap(Phase::Moments, t);
        let fields = Fields::of(p, near_body, self.period);
        out.mu_max = match self.scheme.correction_mode {
            CorrectionMode::None => self.sweep_rates::<PERIODIC, false>(&fields, out),
            _ => self.sweep_rates::<PERIODIC, true>(&fields, out),
        };
        self.profile.lap(Phase::Rates, t);
    }

    /// Pairs within the support that the lists of the last evaluation do not hold,
    /// and pairs they hold that are not within the support, against a brute-force
    /// search over all particles (for tests).
    #[doc(hidden)]
    pub fn list_errors(&self, p: &Particles) -> usize {
        let support2 = self.scheme.kernel.support().powi(2);
        let n = p.len();
        (0..n)
            .into_par_iter()
            .map(|i| {
                let mut want: Vec<u32> = (0..n as u32)
                    .filter(|&j| {
                        j as usize != i
                            && minimum_image(p.x[j as usize] - p.x[i], self.period).length_squared()
                                < support2
                    })
                    .collect();
                let mut got: Vec<u32> = self
                    .pairs
                    .nonwall_of(i)
                    .iter()
                    .chain(self.pairs.wall_of(i))
                    .copied()
                    .filter(|&j| j as usize != i)
                    .collect();
                want.sort_unstable();
                got.sort_unstable();
                let missing = want
                    .iter()
                    .filter(|j| got.binary_search(j).is_err())
                    .count();
                let extra = got
                    .iter()
                    .filter(|j| want.binary_search(j).is_err())
                    .count();
                missing + extra
            })
            .sum()
    }
}

const IDENTITY_CORRECTION: Correction = Correction {
    l: DMat2::IDENTITY,
    g: DVec2::ZERO,
    corrected: false,
    l_rho: DMat2::IDENTITY,
};

/// The separation x_j - x_i (minimum image on periodic axes).
#[inline(always)]
fn separation<const PERIODIC: bool>(xi: DVec2, xj: DVec2, period: DVec2) -> DVec2 {
    if PERIODIC {
        minimum_image(xj - xi, period)
    } else {
        xj - xi
    }
}

/// Whether a pair of these kinds is a fluid-body pair (the no-slip continuation).
#[inline]
fn crosses_outline(a: Kind, b: Kind) -> bool {
    matches!(
        (a, b),
        (Kind::Fluid, Kind::Body) | (Kind::Body, Kind::Fluid)
    )
}

/// The payloads of one chunk of LANES neighbours.
#[inline(always)]
fn gather<'a>(pl: &'a [Payload], chunk: &[u32]) -> [&'a Payload; LANES] {
    [
        &pl[chunk[0] as usize],
        &pl[chunk[1] as usize],
        &pl[chunk[2] as usize],
        &pl[chunk[3] as usize],
    ]
}

/// L v for one matrix and lanes of vectors, as `DMat2 * DVec2` computes it.
#[inline(always)]
fn mat_vec4(l: &DMat2, v: V4) -> V4 {
    V4::new(
        F4::splat(l.x_axis.x) * v.x + F4::splat(l.y_axis.x) * v.y,
        F4::splat(l.x_axis.y) * v.x + F4::splat(l.y_axis.y) * v.y,
    )
}

impl Evaluator for FastEvaluator {
    const NAME: &'static str = "fast";
    const DOWNLOAD_IN_ID_ORDER: bool = true;

    fn evaluate(&mut self, p: &Particles, near_body: &[NearBody], out: &mut Rates) {
        let t = Instant::now();
        if self.lists_expired(&p.x) {
            self.build(p);
        }
        let t = self.profile.lap(Phase::Lists, t);
        self.fill_payload(p);
        self.profile.lap(Phase::Pairs, t);
        out.p_over_rho2.clear();
        if self.period == DVec2::ZERO {
            self.evaluate_with::<false>(p, near_body, out);
        } else {
            self.evaluate_with::<true>(p, near_body, out);
        }
    }

    /// Sort by cell and rebuild the lists when they have expired (always on upload).
    fn reorder(&mut self, p: &mut Particles, when: Reorder) {
        if when == Reorder::Step && !self.lists_expired(&p.x) {
            return;
        }
        let cells = CellList::build(self.grid, &p.x);
        p.permute(cells.order());
        self.build(p);
    }

    fn profile(&self) -> Profile {
        self.profile
    }

    fn bytes(&self) -> usize {
        self.x_built.capacity() * 16
            + self.candidates.bytes()
            + self.pairs.bytes()
            + self.factor.capacity() * 8
            + self.continued.capacity()
            + self.payload.capacity() * std::mem::size_of::<Payload>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::testing::{body, particles, setting};
    use crate::body::near_bodies;
    use crate::equations::momentum::BodyNoSlip;
    use crate::neighbours::NeighbourList;

    /// The rates of the fast evaluator agree with the reference scheme's to rounding,
    /// for every correction mode and no-slip treatment.
    #[test]
    fn rates_agree_with_the_reference_scheme() {
        let (n, dx) = (30, 0.04);
        let p = particles(n, dx);
        for mode in [
            CorrectionMode::None,
            CorrectionMode::OutsideBodies,
            CorrectionMode::AwayFromBodies,
            CorrectionMode::All,
        ] {
            for no_slip in [
                BodyNoSlip::Plain,
                BodyNoSlip::Extrapolated,
                BodyNoSlip::Quadratic,
            ] {
                let set = setting(dx, n, mode, no_slip, DVec2::ZERO);
                let mut near = Vec::new();
                if no_slip != BodyNoSlip::Plain {
                    near_bodies(&p, &body(n, dx), DVec2::ZERO, &mut near);
                }
                let mut fast = FastEvaluator::new(&set);
                let mut got = Rates::default();
                fast.evaluate(&p, &near, &mut got);
                assert_eq!(fast.list_errors(&p), 0);
                let grid =
                    CellGrid::covering(set.domain.0, set.domain.1, set.scheme.kernel.support());
                let mut nl = NeighbourList::default();
                nl.rebuild(&CellList::build(grid, &p.x), &p.x, &set.scheme.kernel);
                let mut want = Rates::default();
                set.scheme
                    .evaluate(&Fields::of(&p, &near, DVec2::ZERO), &nl, &mut want);
                let (a_scale, d_scale) = (
                    want.acc.iter().map(|a| a.length()).fold(0.0, f64::max),
                    want.drho.iter().map(|d| d.abs()).fold(0.0, f64::max),
                );
                for i in 0..p.len() {
                    assert!(
                        (got.acc[i] - want.acc[i]).length() < 1e-12 * a_scale,
                        "{mode:?} {no_slip:?}: a at {i}: {} vs {}",
                        got.acc[i],
                        want.acc[i]
                    );
                    assert!(
                        (got.drho[i] - want.drho[i]).abs() < 1e-12 * d_scale,
                        "{mode:?} {no_slip:?}: drho at {i}: {} vs {}",
                        got.drho[i],
                        want.drho[i]
                    );
                }
                assert!((got.mu_max - want.mu_max).abs() < 1e-12 * want.mu_max);
            }
        }
    }

    /// Reused lists never miss a pair within the support: particles drift in random
    /// directions by up to a tenth of a spacing per evaluation, across the periodic ends,
    /// and every evaluation's pairs are checked against a brute-force search. The lists
    /// are rebuilt only when they must be.
    #[test]
    fn reused_lists_never_miss_a_pair() {
        let (n, dx) = (24, 0.04);
        let period = DVec2::new(n as f64 * dx, 0.0);
        let mut p = particles(n, dx);
        let set = setting(dx, n, CorrectionMode::None, BodyNoSlip::Plain, period);
        let mut fast = FastEvaluator::new(&set);
        fast.reorder(&mut p, Reorder::Start);
        let mut out = Rates::default();
        let mut rnd = crate::equations::testing::uniform(3);
        for step in 0..60 {
            for i in 0..p.len() {
                if p.kind[i] == Kind::Wall {
                    continue;
                }
                let a = rnd() * std::f64::consts::TAU;
                p.x[i] += 0.1 * dx * DVec2::new(a.cos(), a.sin());
                p.x[i].x = p.x[i].x.rem_euclid(period.x);
            }
            fast.evaluate(&p, &[], &mut out);
            assert_eq!(fast.list_errors(&p), 0, "evaluation {step}");
            if step % 5 == 4 {
                fast.reorder(&mut p, Reorder::Step);
            }
        }
        // 60 moves of up to 0.1 dx against a half skin of 0.18 dx
        assert!(
            fast.builds() > 5 && fast.builds() < 60,
            "{} builds",
            fast.builds()
        );
    }

    /// A permutation of the particles in memory changes no bit of any particle's rates.
    #[test]
    fn rates_do_not_depend_on_the_memory_order() {
        let (n, dx) = (24, 0.04);
        let p = particles(n, dx);
        let set = setting(
            dx,
            n,
            CorrectionMode::OutsideBodies,
            BodyNoSlip::Quadratic,
            DVec2::ZERO,
        );
        let rates = |p: &Particles| {
            let mut near = Vec::new();
            near_bodies(p, &body(n, dx), DVec2::ZERO, &mut near);
            let mut out = Rates::default();
            FastEvaluator::new(&set).evaluate(p, &near, &mut out);
            let mut by_id = vec![(DVec2::ZERO, 0.0); p.len()];
            for i in 0..p.len() {
                by_id[p.id[i] as usize] = (out.acc[i], out.drho[i]);
            }
            (by_id, out.mu_max)
        };
        let mut q = p.clone();
        let reversed: Vec<u32> = (0..q.len() as u32).rev().collect();
        q.permute(&reversed);
        assert_eq!(rates(&p), rates(&q));
    }
}

//! What the host backends share: the particle arrays in host memory and the stages that
//! visit each particle on its own (predictor, corrector, forcing, damping, removal,
//! volume of solid, checks). They differ only in how a force evaluation finds and sums
//! neighbours: their `Evaluator`.

use super::profile::{Phase, Profile};
use super::{Backend, BadParticle, BodyKinematics, FastestParticle, Reductions, Setting, Stage};
use crate::body::forcing::{
    apply_virtual_force, assign_volume_of_solid, capture_inside_fluid, impose_body_velocity,
    move_with_bodies, BodyForce, Forcing, PredictorBody,
};
use crate::body::near_bodies;
use crate::boundary::damping::{apply_damping, DampingLayer};
use crate::equations::NearBody;
use crate::integrate::{advance_history, correct, predict, StepStart};
use crate::particles::{Kind, Particles};
use crate::scheme::Rates;
use glam::DVec2;
use rayon::prelude::*;
use std::cell::Cell;
use std::time::Instant;

/// How a host backend finds neighbours and sums the terms of one force evaluation.
pub trait Evaluator: Send {
    const NAME: &'static str;
    /// Whether `download` gives the particles in id order (true) or in memory order.
    const DOWNLOAD_IN_ID_ORDER: bool;
    /// Rates of the state `p` into `out`; `near_body` is each particle's place relative
    /// to the nearest body outline (empty when the scheme does not use it).
    fn evaluate(&mut self, p: &Particles, near_body: &[NearBody], out: &mut Rates);
    /// Called after each step's elementwise stages, before the new state is evaluated,
    /// and on upload: the evaluator may reorder the particles for locality.
    fn reorder(&mut self, p: &mut Particles, when: Reorder);
    /// Bytes the evaluator holds, for the per-particle memory figure.
    fn bytes(&self) -> usize;
    /// Wall time of the evaluator's own phases (lists, pairs, sweeps).
    fn profile(&self) -> Profile;
}

/// When `Evaluator::reorder` is called.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reorder {
    /// The initial state of a run is uploaded.
    Start,
    /// A saved state is uploaded to continue a run.
    Resume,
    /// A step's elementwise stages are done.
    Step,
}

/// A backend whose state lives in host memory, with evaluator `E`.
pub struct HostBackend<E: Evaluator> {
    setting: Setting,
    particles: Particles,
    start: StepStart,
    rates: Rates,
    star: Rates,
    near_body: Vec<NearBody>,
    forced: Vec<(u32, u32)>,
    evaluator: E,
    /// Wall time of the stages the backend runs itself (the evaluator times its own).
    profile: Cell<Profile>,
}

impl<E: Evaluator> HostBackend<E> {
    pub fn new(setting: Setting, evaluator: E) -> Self {
        HostBackend {
            setting,
            particles: Particles::default(),
            start: StepStart::default(),
            rates: Rates::default(),
            star: Rates::default(),
            near_body: Vec::new(),
            forced: Vec::new(),
            evaluator,
            profile: Cell::new(Profile::default()),
        }
    }

    /// Add the time since `since` to `phase` of the backend's profile.
    fn lap(&self, phase: Phase, since: Instant) -> Instant {
        let mut p = self.profile.take();
        let now = p.lap(phase, since);
        self.profile.set(p);
        now
    }

    fn uses_near_body(&self) -> bool {
        self.setting.scheme.body_no_slip.factor_cap(1.0).is_some()
    }
}

/// Bytes of one particle's arrays in `Particles`.
fn particle_bytes() -> usize {
    4 + 1 + 8 + 16 + 16 + 8 + 8 + 8 + 4 + 16 + 16 + 8 + 8
}

impl<E: Evaluator> Backend for HostBackend<E> {
    fn name(&self) -> &'static str {
        E::NAME
    }

    fn upload(&mut self, particles: Particles, bodies: &[BodyKinematics], start: bool) {
        self.particles = particles;
        self.profile.set(Profile::default());
        let when = if start {
            Reorder::Start
        } else {
            Reorder::Resume
        };
        self.evaluator.reorder(&mut self.particles, when);
        self.evaluate(Stage::New, bodies);
        if start {
            let p = &mut self.particles;
            p.acc.clone_from(&self.rates.acc);
            p.drho.clone_from(&self.rates.drho);
            p.acc_prev.clone_from(&self.rates.acc);
            p.drho_prev.clone_from(&self.rates.drho);
        }
    }

    fn download(&self) -> Particles {
        let mut p = self.particles.clone();
        if E::DOWNLOAD_IN_ID_ORDER {
            let mut order: Vec<u32> = (0..p.len() as u32).collect();
            order.par_sort_unstable_by_key(|&i| p.id[i as usize]);
            p.permute(&order);
        }
        p
    }

    fn len(&self) -> usize {
        self.particles.len()
    }

    fn counts(&self) -> [usize; 3] {
        let p = &self.particles;
        [
            p.count(Kind::Fluid),
            p.count(Kind::Wall),
            p.count(Kind::Body),
        ]
    }

    fn predict(&mut self, dt: f64) {
        let t = Instant::now();
        self.start.save(&self.particles);
        predict(&mut self.particles, dt, &self.setting.eos);
        self.lap(Phase::Integrate, t);
    }

    fn predict_bodies(&mut self, mode: PredictorBody, u: &[DVec2], dx: &[DVec2]) {
        let t = Instant::now();
        if mode.imposes_velocity() {
            impose_body_velocity(&mut self.particles, u);
        }
        if mode.moves_rigidly() {
            move_with_bodies(&mut self.particles, dx);
        }
        self.lap(Phase::Elementwise, t);
    }

    fn evaluate(&mut self, stage: Stage, bodies: &[BodyKinematics]) {
        let t = Instant::now();
        if self.uses_near_body() {
            near_bodies(
                &self.particles,
                bodies,
                self.setting.period,
                &mut self.near_body,
            );
        } else {
            self.near_body.clear();
        }
        self.lap(Phase::NearBody, t);
        let out = match stage {
            Stage::Predicted => &mut self.star,
            Stage::New => &mut self.rates,
        };
        self.evaluator
            .evaluate(&self.particles, &self.near_body, out);
    }

    fn correct(&mut self, dt: f64) {
        let t = Instant::now();
        correct(
            &mut self.particles,
            &self.start,
            &self.star,
            dt,
            &self.setting.eos,
        );
        self.lap(Phase::Integrate, t);
    }

    fn force_bodies(&mut self, u: &[DVec2], dx: &[DVec2], dt: f64) -> Vec<BodyForce> {
        let t = Instant::now();
        let f = apply_virtual_force(&mut self.particles, u, dx, dt, &mut self.forced);
        self.lap(Phase::Elementwise, t);
        f
    }

    fn after_step(
        &mut self,
        damping: &[DampingLayer],
        dt: f64,
        bodies: &[BodyKinematics],
        forcing: Forcing,
    ) -> (usize, usize) {
        let t = Instant::now();
        apply_damping(&mut self.particles, damping, dt);
        let left = remove_escaped(
            &mut self.particles,
            self.setting.domain,
            self.setting.period,
        );
        assign_volume_of_solid(&mut self.particles, bodies, forcing);
        let captured = match forcing {
            Forcing::Volume => capture_inside_fluid(&mut self.particles),
            Forcing::BodyParticles => 0,
        };
        let t = self.lap(Phase::Elementwise, t);
        self.evaluator.reorder(&mut self.particles, Reorder::Step);
        self.lap(Phase::Lists, t);
        (left, captured)
    }

    fn advance_history(&mut self) {
        let t = Instant::now();
        advance_history(&mut self.particles, &self.rates);
        self.lap(Phase::Integrate, t);
    }

    fn reductions(&self) -> Reductions {
        let t = Instant::now();
        let p = &self.particles;
        let a_max = p
            .acc
            .par_iter()
            .zip(p.eta.par_iter())
            .zip(p.kind.par_iter())
            .filter(|((_, &e), k)| e < 1.0 && k.moves())
            .map(|((a, _), _)| a.length())
            .reduce(|| 0.0, f64::max);
        self.lap(Phase::Elementwise, t);
        Reductions {
            a_max,
            mu_max: self.rates.mu_max,
        }
    }

    fn check(&self, band: [f64; 2]) -> Option<BadParticle> {
        let t = Instant::now();
        let p = &self.particles;
        let [lo, hi] = band;
        let bad = |i: usize| {
            !(p.x[i].is_finite() && p.v[i].is_finite() && p.rho[i].is_finite())
                || p.rho[i] < lo
                || p.rho[i] > hi
        };
        let found = (0..p.len())
            .into_par_iter()
            .filter(|&i| bad(i))
            .min_by_key(|&i| p.id[i]);
        self.lap(Phase::Elementwise, t);
        let i = found?;
        let quantity = BadParticle::quantity(p.x[i], p.v[i], p.rho[i], p.kind[i], band);
        Some(BadParticle {
            id: p.id[i],
            x: p.x[i],
            quantity,
        })
    }

    fn fastest(&self) -> Option<FastestParticle> {
        fastest_of(&self.particles)
    }

    fn profile(&self) -> Profile {
        let mut p = self.profile.get();
        p.add(&self.evaluator.profile());
        p
    }

    fn bytes_per_particle(&self) -> f64 {
        let n = self.particles.len().max(1);
        let rates = |r: &Rates| {
            r.acc.capacity() * 16
                + r.drho.capacity() * 8
                + r.corrections.capacity()
                    * std::mem::size_of::<crate::equations::correction::Correction>()
                + r.grad_rho.capacity() * 16
                + r.p_over_rho2.capacity() * 8
                + r.wall_curvature.capacity() * 16
        };
        let total = n * particle_bytes()
            + self.start.x.capacity() * 16
            + self.start.v.capacity() * 16
            + self.start.rho.capacity() * 8
            + rates(&self.rates)
            + rates(&self.star)
            + self.near_body.capacity() * std::mem::size_of::<NearBody>()
            + self.evaluator.bytes();
        total as f64 / n as f64
    }
}

/// The freely moving particle with the largest acceleration (ties: the lowest id).
pub fn fastest_of(p: &Particles) -> Option<FastestParticle> {
    let i = (0..p.len())
        .filter(|&i| p.kind[i].moves() && p.eta[i] < 1.0)
        .max_by(|&a, &b| {
            p.acc[a]
                .length()
                .total_cmp(&p.acc[b].length())
                .then(p.id[b].cmp(&p.id[a]))
        })?;
    Some(FastestParticle {
        id: p.id[i],
        x: p.x[i],
        acceleration: p.acc[i].length(),
    })
}

/// Wrap positions into [0, period) along periodic axes and remove particles that left
/// the domain (splashes over the walls); returns how many were removed. A non-finite
/// position is not an escape: it is kept for the stability check.
pub fn remove_escaped(p: &mut Particles, domain: (DVec2, DVec2), per: DVec2) -> usize {
    let (lo, hi) = domain;
    if per != DVec2::ZERO {
        p.x.par_iter_mut().for_each(|x| {
            if per.x > 0.0 {
                x.x = x.x.rem_euclid(per.x);
            }
            if per.y > 0.0 {
                x.y = x.y.rem_euclid(per.y);
            }
        });
    }
    let inside = |x: DVec2| {
        !x.is_finite()
            || ((per.x > 0.0 || (x.x >= lo.x && x.x <= hi.x))
                && (per.y > 0.0 || (x.y >= lo.y && x.y <= hi.y)))
    };
    if p.x.par_iter().all(|&x| inside(x)) {
        return 0;
    }
    let keep: Vec<u32> = (0..p.len() as u32)
        .filter(|&i| inside(p.x[i as usize]))
        .collect();
    let removed = p.len() - keep.len();
    p.select(&keep);
    removed
}

//! The solver: particles, bodies and the scheme advanced one Beeman step at a time
//! (METHOD.md, "Time integration", steps 1-7). Observers (probes, output) read its state
//! between steps.

use crate::body::forcing::{
    apply_virtual_force, assign_volume_of_solid, capture_inside_fluid, impose_body_velocity,
    move_with_bodies, BodyForce, Forcing, PredictorBody,
};
use crate::body::{near_bodies, Body};
use crate::boundary::damping::{apply_damping, DampingLayer};
use crate::case::Case;
use crate::equations::eos::EquationOfState;
use crate::equations::momentum::BodyNoSlip;
use crate::equations::{Fields, NearBody};
use crate::integrate::{advance_history, correct, predict, StepStart, TimeStep, TimeStepRule};
use crate::kernel::Wendland;
use crate::neighbours::{CellGrid, CellList, NeighbourList};
use crate::particles::{Kind, Particles};
use crate::scheme::{Rates, Scheme};
use crate::setup;
use glam::DVec2;
use rayon::prelude::*;

/// Why a run stopped as unstable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("unstable at step {step}, t = {time:.6}: particle {id} at ({x:.4}, {y:.4}): {quantity}")]
pub struct Instability {
    pub step: u64,
    pub time: f64,
    pub id: u32,
    pub x: f64,
    pub y: f64,
    pub quantity: String,
}

/// Everything in a `Solver` that later steps depend on and that the case does not give:
/// the particle arrays in their current order (with both Beeman history levels), time,
/// step count, the last time step, the body samples and the counters. The rates are not
/// kept: they are a function of the particle arrays and are re-evaluated on restore.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SolverState {
    pub particles: Particles,
    pub time: f64,
    pub step: u64,
    pub last_dt: Option<TimeStep>,
    pub body_samples: Vec<BodySample>,
    pub left_domain: usize,
    pub captured: usize,
}

impl SolverState {
    /// Every particle array has one entry per particle, every id and owner is in range
    /// and there is one body sample per body.
    fn check(&self, bodies: usize) -> Result<(), String> {
        let p = &self.particles;
        let n = p.len();
        let lens = [
            p.id.len(),
            p.kind.len(),
            p.mass.len(),
            p.v.len(),
            p.rho.len(),
            p.p.len(),
            p.eta.len(),
            p.owner.len(),
            p.acc.len(),
            p.acc_prev.len(),
            p.drho.len(),
            p.drho_prev.len(),
        ];
        if lens.iter().any(|&l| l != n) {
            return Err(format!("particle arrays of unequal length ({n} positions)"));
        }
        if self.body_samples.len() != bodies {
            return Err(format!(
                "{} body samples for {bodies} bodies",
                self.body_samples.len()
            ));
        }
        let bad_owner = |o: u32| o != crate::particles::NO_BODY && o as usize >= bodies;
        if p.owner.iter().any(|&o| bad_owner(o)) {
            return Err("a particle is owned by a body that does not exist".into());
        }
        Ok(())
    }
}

/// The kinematics and force of one body after a step.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BodySample {
    pub centre: DVec2,
    pub velocity: DVec2,
    pub acceleration: DVec2,
    pub force: BodyForce,
    /// F = F_ib + M_in a_s.
    pub f: DVec2,
}

/// The equations' view of a particle set.
fn fields_of<'a>(p: &'a Particles, near_body: &'a [NearBody], period: DVec2) -> Fields<'a> {
    Fields {
        x: &p.x,
        v: &p.v,
        rho: &p.rho,
        p: &p.p,
        mass: &p.mass,
        kind: &p.kind,
        near_body,
        period,
    }
}

pub struct Solver {
    /// Everything later steps depend on that the case does not give (see `SolverState`).
    pub state: SolverState,
    pub bodies: Vec<Body>,
    pub scheme: Scheme,
    pub eos: EquationOfState,
    pub rule: TimeStepRule,
    pub damping: Vec<DampingLayer>,
    pub domain: (DVec2, DVec2),
    pub period: DVec2,
    pub density_band: [f64; 2],
    /// The time step below which the run stops as unstable (numerics.min_time_step).
    pub min_time_step: f64,
    pub forcing: Forcing,
    /// How the forced particles enter the predicted state (numerics.predictor_body).
    pub predictor_body: PredictorBody,
    grid: CellGrid,
    cells: CellList,
    nl: NeighbourList,
    /// Each particle's place relative to the nearest body outline at the evaluated state
    /// (`body::near_bodies`; empty with plain body velocities in the viscous term).
    near_body: Vec<NearBody>,
    rates: Rates,
    star: Rates,
    start: StepStart,
}

impl Solver {
    /// Set up the case's initial state and evaluate its rates (so a^(n-1) = a^n).
    pub fn new(case: &Case) -> Self {
        let init = setup::initial_state(case);
        let kernel = Wendland::new(case.derived.h);
        let scheme = Scheme {
            kernel,
            c0: case.derived.c0,
            delta: case.numerics.delta,
            nu: case.derived.nu,
            gravity: DVec2::from(case.derived.gravity),
            correction_min_eigenvalue: case.numerics.correction_min_eigenvalue,
            correction_mode: case.numerics.kernel_correction,
            body_no_slip: case.numerics.body_no_slip,
            no_slip_max_factor: case.numerics.no_slip_max_factor,
        };
        let rule = TimeStepRule {
            cfl: case.numerics.cfl,
            h: case.derived.h,
            c0: case.derived.c0,
            dt_viscous: case.derived.dt_viscous,
        };
        let grid =
            CellGrid::with_period(init.domain.0, init.domain.1, kernel.support(), init.period);
        let cells = CellList::build(grid, &init.particles.x);
        let mut s = Solver {
            state: SolverState {
                particles: init.particles,
                ..SolverState::default()
            },
            bodies: init.bodies,
            scheme,
            eos: EquationOfState {
                c0: case.derived.c0,
                background: case.numerics.background_pressure,
            },
            rule,
            damping: init.damping,
            domain: init.domain,
            period: init.period,
            density_band: case.numerics.density_ratio_band,
            min_time_step: case.numerics.min_time_step,
            forcing: case.numerics.forcing,
            predictor_body: case.numerics.predictor_body,
            grid,
            cells,
            nl: NeighbourList::default(),
            near_body: Vec::new(),
            rates: Rates::default(),
            star: Rates::default(),
            start: StepStart::default(),
        };
        assign_volume_of_solid(&mut s.state.particles, &s.bodies, 0.0, s.forcing);
        s.sort_by_cell();
        s.evaluate(false, 0.0);
        s.state.particles.acc.clone_from(&s.rates.acc);
        s.state.particles.drho.clone_from(&s.rates.drho);
        s.state.particles.acc_prev.clone_from(&s.rates.acc);
        s.state.particles.drho_prev.clone_from(&s.rates.drho);
        s.state.body_samples = s.sample_bodies(&vec![BodyForce::default(); s.bodies.len()]);
        s
    }

    pub fn fields(&self) -> Fields<'_> {
        fields_of(&self.state.particles, &self.near_body, self.period)
    }

    /// The neighbour list and corrections of the last evaluation (the current state).
    pub fn neighbours(&self) -> &NeighbourList {
        &self.nl
    }
    pub fn rates(&self) -> &Rates {
        &self.rates
    }
    pub fn cells(&self) -> &CellList {
        &self.cells
    }

    /// Reorder the particle arrays by cell for memory locality.
    fn sort_by_cell(&mut self) {
        let cells = CellList::build(self.grid, &self.state.particles.x);
        self.state.particles.permute(cells.order());
    }

    /// Rebuild the cell and neighbour lists for the current positions and evaluate the
    /// rates, into `self.star` (at the predicted state) or `self.rates` (at a new state).
    /// `t_body` is the time of the bodies' positions and motion in this state: the
    /// state's own time, except in the predicted state, where the body particles are
    /// still where the bodies were at the start of the step unless the predictor moves
    /// them (`PredictorBody`).
    fn evaluate(&mut self, predicted: bool, t_body: f64) {
        self.cells = CellList::build(self.grid, &self.state.particles.x);
        self.nl
            .rebuild(&self.cells, &self.state.particles.x, &self.scheme.kernel);
        if self.scheme.body_no_slip != BodyNoSlip::Plain {
            near_bodies(
                &self.state.particles,
                &self.bodies,
                t_body,
                self.period,
                &mut self.near_body,
            );
        }
        let fields = fields_of(&self.state.particles, &self.near_body, self.period);
        let out = if predicted {
            &mut self.star
        } else {
            &mut self.rates
        };
        self.scheme.evaluate(&fields, &self.nl, out);
    }

    /// Choose the next time step from the current state.
    pub fn next_time_step(&self) -> TimeStep {
        self.rule.choose(&self.state.particles, self.rates.mu_max)
    }

    /// Advance one Beeman step (two force evaluations). A time step below the floor
    /// `min_time_step` stops the run before the step, with the state left as it was.
    pub fn step(&mut self) -> Result<TimeStep, Instability> {
        let ts = self.next_time_step();
        self.check_time_step(&ts)?;
        self.step_with(ts)
    }

    /// Advance one step with a given time step.
    pub fn step_with(&mut self, ts: TimeStep) -> Result<TimeStep, Instability> {
        let dt = ts.dt;
        let eos = self.eos;
        // 1-2: predictor and the rates at the predicted state
        self.start.save(&self.state.particles);
        predict(&mut self.state.particles, dt, &eos);
        let t_new = self.state.time + dt;
        if self.predictor_body.imposes_velocity() {
            let u_pred: Vec<DVec2> = self
                .bodies
                .iter()
                .map(|b| b.motion.velocity(t_new))
                .collect();
            impose_body_velocity(&mut self.state.particles, &u_pred);
        }
        // where the body particles sit in the predicted state
        let t_body = if self.predictor_body.moves_rigidly() {
            let dx_s = self.body_displacements(t_new);
            move_with_bodies(&mut self.state.particles, &dx_s);
            t_new
        } else {
            self.state.time
        };
        self.evaluate(true, t_body);
        // 3: corrector
        correct(&mut self.state.particles, &self.start, &self.star, dt, &eos);
        // 4-5: move the bodies, apply the virtual force
        let u_s: Vec<DVec2> = self
            .bodies
            .iter()
            .map(|b| b.motion.velocity(t_new))
            .collect();
        let dx_s = self.body_displacements(t_new);
        let forces = apply_virtual_force(&mut self.state.particles, &u_s, &dx_s, dt);
        self.state.time = t_new;
        self.state.step += 1;
        self.state.last_dt = Some(ts);
        self.state.body_samples = self.sample_bodies(&forces);
        // 6: damping layers; volume of solid at the new body positions
        apply_damping(&mut self.state.particles, &self.damping);
        self.remove_escaped();
        assign_volume_of_solid(
            &mut self.state.particles,
            &self.bodies,
            self.state.time,
            self.forcing,
        );
        if self.forcing == Forcing::Volume {
            self.state.captured += capture_inside_fluid(&mut self.state.particles);
        }
        // 7: rates at the new state for the next step
        self.sort_by_cell();
        self.evaluate(false, self.state.time);
        advance_history(&mut self.state.particles, &self.rates);
        self.check_stability()?;
        Ok(ts)
    }

    /// Each body's displacement dx_s from the current time to `t_new`.
    fn body_displacements(&self, t_new: f64) -> Vec<DVec2> {
        self.bodies
            .iter()
            .map(|b| b.centre(t_new) - b.centre(self.state.time))
            .collect()
    }

    fn sample_bodies(&self, forces: &[BodyForce]) -> Vec<BodySample> {
        self.bodies
            .iter()
            .zip(forces)
            .map(|(b, f)| {
                let a = b.motion.acceleration(self.state.time);
                BodySample {
                    centre: b.centre(self.state.time),
                    velocity: b.motion.velocity(self.state.time),
                    acceleration: a,
                    force: *f,
                    f: f.force(a),
                }
            })
            .collect()
    }

    /// Remove particles that left the domain (splashes over the walls); counted.
    fn remove_escaped(&mut self) {
        let (lo, hi) = self.domain;
        let per = self.period;
        if per != DVec2::ZERO {
            // wrap positions back into [0, period) along periodic axes
            self.state.particles.x.par_iter_mut().for_each(|x| {
                if per.x > 0.0 {
                    x.x = x.x.rem_euclid(per.x);
                }
                if per.y > 0.0 {
                    x.y = x.y.rem_euclid(per.y);
                }
            });
        }
        // a non-finite position is not an escape: it is kept for `check_stability`
        let inside = |x: DVec2| {
            !x.is_finite()
                || ((per.x > 0.0 || (x.x >= lo.x && x.x <= hi.x))
                    && (per.y > 0.0 || (x.y >= lo.y && x.y <= hi.y)))
        };
        if self.state.particles.x.par_iter().all(|&x| inside(x)) {
            return;
        }
        let keep: Vec<u32> = (0..self.state.particles.len() as u32)
            .filter(|&i| inside(self.state.particles.x[i as usize]))
            .collect();
        self.state.left_domain += self.state.particles.len() - keep.len();
        self.state.particles.select(&keep);
    }

    /// NaN, infinite or out-of-band values stop the run, naming the first particle.
    fn check_stability(&self) -> Result<(), Instability> {
        let p = &self.state.particles;
        let [lo, hi] = self.density_band;
        let bad = (0..p.len()).into_par_iter().find_first(|&i| {
            !(p.x[i].is_finite() && p.v[i].is_finite() && p.rho[i].is_finite())
                || p.rho[i] < lo
                || p.rho[i] > hi
        });
        match bad {
            None => Ok(()),
            Some(i) => {
                let quantity = if !p.x[i].is_finite() {
                    "position is not finite".to_string()
                } else if !p.v[i].is_finite() {
                    "velocity is not finite".to_string()
                } else if !p.rho[i].is_finite() {
                    "density is not finite".to_string()
                } else {
                    format!(
                        "density ratio {:.4} outside numerics.density_ratio_band [{lo}, {hi}] ({:?})",
                        p.rho[i], p.kind[i]
                    )
                };
                Err(Instability {
                    step: self.state.step,
                    time: self.state.time,
                    id: p.id[i],
                    x: p.x[i].x,
                    y: p.x[i].y,
                    quantity,
                })
            }
        }
    }

    /// A time step that is not finite or below `min_time_step` stops the run. The
    /// particle named is the freely moving one with the largest acceleration (the one
    /// that sets dt_f).
    fn check_time_step(&self, ts: &TimeStep) -> Result<(), Instability> {
        if ts.dt.is_finite() && ts.dt >= self.min_time_step {
            return Ok(());
        }
        let p = &self.state.particles;
        let i = (0..p.len())
            .filter(|&i| p.kind[i].moves() && p.eta[i] < 1.0)
            .max_by(|&a, &b| p.acc[a].length().total_cmp(&p.acc[b].length()))
            .unwrap_or(0);
        let (id, at, a) = match p.len() {
            0 => (0, DVec2::NAN, f64::NAN),
            _ => (p.id[i], p.x[i], p.acc[i].length()),
        };
        Err(Instability {
            step: self.state.step,
            time: self.state.time,
            id,
            x: at.x,
            y: at.y,
            quantity: format!(
                "time step dt = {:.3e} below numerics.min_time_step = {:.3e} (dt_f = {:.3e}, dt_cv = {:.3e}); largest acceleration |a| = {a:.4e}",
                ts.dt, self.min_time_step, ts.dt_force, ts.dt_cv
            ),
        })
    }

    /// A copy of everything that later steps depend on (see `SolverState`).
    pub fn state(&self) -> SolverState {
        self.state.clone()
    }

    /// Copy the state into `s` (a checkpoint being filled in place).
    pub fn save_state_into(&self, s: &mut SolverState) {
        s.clone_from(&self.state);
    }

    /// Put a saved state back and re-evaluate its rates (without re-sorting, so the
    /// particle order and so every later sum is what it was). Refuses a state whose
    /// arrays disagree in length or whose bodies do not match this case.
    pub fn restore(&mut self, s: SolverState) -> Result<(), String> {
        s.check(self.bodies.len())?;
        self.state = s;
        self.evaluate(false, self.state.time);
        Ok(())
    }

    /// Number of particles of each kind (fluid, wall, body).
    pub fn counts(&self) -> [usize; 3] {
        [
            self.state.particles.count(Kind::Fluid),
            self.state.particles.count(Kind::Wall),
            self.state.particles.count(Kind::Body),
        ]
    }

    /// Vorticity of every particle at the current state.
    pub fn vorticity(&self) -> Vec<f64> {
        crate::equations::vorticity::vorticity(&self.fields(), &self.nl, &self.rates.corrections)
    }
}

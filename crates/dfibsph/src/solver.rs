//! The solver: particles, bodies and the scheme advanced one Beeman step at a time
//! (docs/method-notes.md, "Time integration", steps 1-7). Observers (probes, output) read its state
//! between steps.

use crate::backend::{Backend, BackendKind, Setting, Stage};
use crate::body::forcing::{assign_volume_of_solid, BodyForce, Forcing, PredictorBody};
use crate::body::{kinematics, Body};
use crate::boundary::damping::DampingLayer;
use crate::case::Case;
use crate::equations::correction::{correction_pass, CorrectionMode};
use crate::equations::eos::EquationOfState;
use crate::equations::Fields;
use crate::integrate::{TimeStep, TimeStepRule};
use crate::kernel::Wendland;
use crate::neighbours::{CellGrid, CellList, NeighbourList};
use crate::particles::Particles;
use crate::scheme::Scheme;
use crate::setup;
use glam::DVec2;
use std::sync::OnceLock;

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
/// the particle arrays in the backend's canonical order (with both Beeman history
/// levels) and the progress (time, step count, the last time step, the body samples and
/// the counters). The rates are not
/// kept: they are a function of the particle arrays and are re-evaluated on restore.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SolverState {
    pub particles: Particles,
    pub progress: Progress,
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
        if self.progress.body_samples.len() != bodies {
            return Err(format!(
                "{} body samples for {bodies} bodies",
                self.progress.body_samples.len()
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

/// Where a run stands, apart from the particles (which the backend holds).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Progress {
    pub time: f64,
    pub step: u64,
    pub last_dt: Option<TimeStep>,
    pub body_samples: Vec<BodySample>,
    pub left_domain: usize,
    pub captured: usize,
}

/// The state as observers see it: a copy of the particles in the backend's canonical
/// order, with a cell list of its own for interpolation at points. Observers (probes,
/// gauges, snapshots) never touch a backend's neighbour structures.
pub struct Observed {
    pub particles: Particles,
    pub cells: CellList,
    pub kernel: Wendland,
    pub period: DVec2,
    /// p_b of the equation of state (Eq. 6): the particles' `p` includes it.
    pub background_pressure: f64,
    correction_min_eigenvalue: f64,
    correction_mode: CorrectionMode,
}

impl Observed {
    fn new(
        particles: Particles,
        grid: CellGrid,
        scheme: &Scheme,
        period: DVec2,
        background_pressure: f64,
    ) -> Self {
        let cells = CellList::build(grid, &particles.x);
        Observed {
            particles,
            cells,
            kernel: scheme.kernel,
            period,
            background_pressure,
            correction_min_eigenvalue: scheme.correction_min_eigenvalue,
            correction_mode: scheme.correction_mode,
        }
    }

    pub fn fields(&self) -> Fields<'_> {
        Fields::of(&self.particles, &[], self.period)
    }

    /// The pressure a user reads: relative to the ambient state, p - p_b (zero at a free
    /// surface, and at rho = rho0 in a closed cell), for each particle.
    pub fn gauge_pressure(&self) -> Vec<f64> {
        let pb = self.background_pressure;
        self.particles.p.iter().map(|p| p - pb).collect()
    }

    /// Vorticity of every particle (with the scheme's kernel gradient correction).
    pub fn vorticity(&self) -> Vec<f64> {
        let fields = self.fields();
        let mut nl = NeighbourList::default();
        nl.rebuild(&self.cells, &self.particles.x, &self.kernel);
        let mut corr = Vec::new();
        correction_pass(
            &fields,
            &nl,
            self.correction_min_eigenvalue,
            self.correction_mode,
            &mut corr,
        );
        crate::equations::vorticity::vorticity(&fields, &nl, &corr)
    }
}

pub struct Solver {
    /// Where the run stands (time, step, body samples, counters).
    pub progress: Progress,
    pub bodies: Vec<Body>,
    pub scheme: Scheme,
    pub rule: TimeStepRule,
    pub damping: Vec<DampingLayer>,
    /// `run.settle_rate`: on the steps before t = 0, while the liquid settles with the
    /// bodies at rest, every fluid velocity relaxes at this rate besides the layers.
    settle_rate: f64,
    pub period: DVec2,
    pub density_band: [f64; 2],
    background_pressure: f64,
    /// The time step below which the run stops as unstable (numerics.min_time_step).
    pub min_time_step: f64,
    pub forcing: Forcing,
    /// How the forced particles enter the predicted state (numerics.predictor_body).
    pub predictor_body: PredictorBody,
    /// The particle state and the loops over it.
    backend: Box<dyn Backend>,
    backend_kind: BackendKind,
    /// The grid of the observers' cell lists.
    grid: CellGrid,
    observed: OnceLock<Observed>,
}

impl Solver {
    /// Set up the case's initial state on the default backend.
    pub fn new(case: &Case) -> Self {
        Self::with_backend(case, BackendKind::default()).expect("the fast backend always opens")
    }

    /// Set up the case's initial state on a backend and evaluate its rates (so
    /// a^(n-1) = a^n). An error says why the backend cannot run (no GPU adapter, or
    /// not enough device memory for the state).
    pub fn with_backend(case: &Case, kind: BackendKind) -> Result<Self, String> {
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
        let setting = Setting {
            scheme,
            eos: EquationOfState {
                c0: case.derived.c0,
                background: case.numerics.background_pressure,
            },
            domain: init.domain,
            period: init.period,
        };
        let grid =
            CellGrid::with_period(init.domain.0, init.domain.1, kernel.support(), init.period);
        let mut s = Solver {
            progress: Progress {
                time: setup::start_time(case),
                ..Progress::default()
            },
            bodies: init.bodies,
            scheme,
            rule,
            damping: init.damping,
            settle_rate: case.run.settle_rate,
            period: init.period,
            density_band: case.numerics.density_ratio_band,
            background_pressure: case.numerics.background_pressure,
            min_time_step: case.numerics.min_time_step,
            forcing: case.numerics.forcing,
            predictor_body: case.numerics.predictor_body,
            backend: kind.make(setting)?,
            backend_kind: kind,
            grid,
            observed: OnceLock::new(),
        };
        let mut particles = init.particles;
        let bodies = kinematics(&s.bodies, s.progress.time);
        assign_volume_of_solid(&mut particles, &bodies, s.forcing);
        s.backend.reserve(particles.len(), bodies.len())?;
        s.backend.upload(particles, &bodies, true);
        s.progress.body_samples = s.sample_bodies(&vec![BodyForce::default(); s.bodies.len()]);
        Ok(s)
    }

    /// The backend's name.
    pub fn backend_name(&self) -> &'static str {
        self.backend.name()
    }

    /// The kind of backend this solver runs on.
    pub fn backend_kind(&self) -> BackendKind {
        self.backend_kind
    }

    /// Wall time per phase of the backend's work since the state was uploaded.
    pub fn profile(&self) -> crate::backend::profile::Profile {
        self.backend.profile()
    }

    /// Bytes moved between host and device per step (None on a host backend).
    pub fn traffic_per_step(&self) -> Option<f64> {
        self.backend.traffic_per_step()
    }

    /// Bytes held per particle by the backend.
    pub fn bytes_per_particle(&self) -> f64 {
        self.backend.bytes_per_particle()
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.backend.len()
    }

    pub fn is_empty(&self) -> bool {
        self.backend.is_empty()
    }

    /// The current state as observers see it (built on first use after each step).
    pub fn observe(&self) -> &Observed {
        self.observed.get_or_init(|| {
            Observed::new(
                self.backend.download(),
                self.grid,
                &self.scheme,
                self.period,
                self.background_pressure,
            )
        })
    }

    /// Choose the next time step from the current state.
    pub fn next_time_step(&self) -> TimeStep {
        let r = self.backend.reductions();
        self.rule.choose(r.a_max, r.mu_max)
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
        self.observed = OnceLock::new();
        let dt = ts.dt;
        let t0 = self.progress.time;
        let t_new = t0 + dt;
        let u_s: Vec<DVec2> = self.bodies.iter().map(|b| b.velocity(t_new)).collect();
        let dx_s: Vec<DVec2> = self
            .bodies
            .iter()
            .map(|b| b.centre(t_new) - b.centre(t0))
            .collect();
        // 1-2: predictor and the rates at the predicted state, where the body particles
        // sit at t0 unless the predictor moves them with the bodies (`PredictorBody`)
        self.backend.predict(dt);
        self.backend
            .predict_bodies(self.predictor_body, &u_s, &dx_s);
        let t_body = if self.predictor_body.moves_rigidly() {
            t_new
        } else {
            t0
        };
        self.backend
            .evaluate(Stage::Predicted, &kinematics(&self.bodies, t_body));
        // 3: corrector
        self.backend.correct(dt);
        // 4-5: move the bodies, apply the virtual force
        let forces = self.backend.force_bodies(&u_s, &dx_s, dt);
        self.progress.time = t_new;
        self.progress.step += 1;
        self.progress.last_dt = Some(ts);
        self.progress.body_samples = self.sample_bodies(&forces);
        // 6: damping layers (and the settling relaxation before t = 0), escaped
        // particles; volume of solid at the new body positions
        let bodies = kinematics(&self.bodies, t_new);
        let settling: Vec<DampingLayer>;
        let layers = match t0 < 0.0 {
            true => {
                let everywhere = DampingLayer::everywhere(self.settle_rate);
                settling = self.damping.iter().copied().chain([everywhere]).collect();
                &settling
            }
            false => &self.damping,
        };
        let (left, captured) = self.backend.after_step(layers, dt, &bodies, self.forcing);
        self.progress.left_domain += left;
        self.progress.captured += captured;
        // 7: rates at the new state for the next step
        self.backend.evaluate(Stage::New, &bodies);
        self.backend.advance_history();
        self.check_stability()?;
        Ok(ts)
    }

    fn sample_bodies(&self, forces: &[BodyForce]) -> Vec<BodySample> {
        let t = self.progress.time;
        self.bodies
            .iter()
            .zip(forces)
            .map(|(b, f)| {
                let a = b.acceleration(t);
                BodySample {
                    centre: b.centre(t),
                    velocity: b.velocity(t),
                    acceleration: a,
                    force: *f,
                    f: f.force(a),
                }
            })
            .collect()
    }

    /// NaN, infinite or out-of-band values stop the run, naming the particle with the
    /// lowest id among them.
    fn check_stability(&self) -> Result<(), Instability> {
        match self.backend.check(self.density_band) {
            None => Ok(()),
            Some(bad) => Err(Instability {
                step: self.progress.step,
                time: self.progress.time,
                id: bad.id,
                x: bad.x.x,
                y: bad.x.y,
                quantity: bad.quantity,
            }),
        }
    }

    /// A time step that is not finite or below `min_time_step` stops the run. The
    /// particle named is the freely moving one with the largest acceleration (the one
    /// that sets dt_f).
    fn check_time_step(&self, ts: &TimeStep) -> Result<(), Instability> {
        if ts.dt.is_finite() && ts.dt >= self.min_time_step {
            return Ok(());
        }
        let (id, at, a) = match self.backend.fastest() {
            Some(f) => (f.id, f.x, f.acceleration),
            None => (0, DVec2::NAN, f64::NAN),
        };
        Err(Instability {
            step: self.progress.step,
            time: self.progress.time,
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
        SolverState {
            particles: self.backend.download(),
            progress: self.progress.clone(),
        }
    }

    /// Put a saved state back and re-evaluate its rates (the backend keeps the saved
    /// particle order where its sums depend on it). Refuses a state whose arrays
    /// disagree in length or whose bodies do not match this case.
    pub fn restore(&mut self, s: SolverState) -> Result<(), String> {
        s.check(self.bodies.len())?;
        self.observed = OnceLock::new();
        self.progress = s.progress;
        let bodies = kinematics(&self.bodies, self.progress.time);
        self.backend.reserve(s.particles.len(), bodies.len())?;
        self.backend.upload(s.particles, &bodies, false);
        Ok(())
    }

    /// Number of particles of each kind (fluid, wall, body).
    pub fn counts(&self) -> [usize; 3] {
        self.backend.counts()
    }
}

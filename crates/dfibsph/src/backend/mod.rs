//! The backend seam. The step schedule (Beeman stages, body motion, virtual forcing,
//! damping, stability check) is written once, in `solver`; a backend owns the particle
//! state, the neighbour structures and every scratch array between outputs, and runs the
//! loops over particles that the schedule asks for.
//!
//! Observers, output and checkpoints see the state only through `Backend::download`:
//! a copy of the particle arrays in the backend's canonical order. They build their own
//! neighbour index from it (`solver::Observed`) and never borrow a backend's lists.
//!
//! Bodies reach a backend as plain data (`BodyKinematics`: centre, velocity,
//! acceleration and an `Outline`), never as trait objects called per particle.
//!
//! Backends:
//! - `fast` (the default, `fast.rs`): neighbour lists with a skin, reused over steps;
//!   the neighbour work of an evaluation in two sweeps; sums over each particle's
//!   neighbours in a canonical order (by particle id), so results depend on the state
//!   alone, not on the particles' order in memory or on when the lists were built.
//! - `reference` (`reference.rs`): cell and neighbour lists rebuilt at every evaluation,
//!   the scheme's passes one by one (`scheme::Scheme::evaluate`); the plain reading of
//!   the equations, kept to test the fast backend against.
//!
//! - `gpu` (the crate `dfibsph-gpu`): the whole step on a GPU through wgpu, the state on
//!   the device between outputs. It lives in a crate of its own so that what does not
//!   run on a GPU does not link wgpu; a program offers it by calling `provide_gpu` once
//!   (`dfibsph_gpu::provide()`), and until then `gpu` answers that this build has none.
//!
//! The first two run on the host (`host::HostBackend`, which holds what they share: the particle
//! arrays and the elementwise stages); they differ in their `host::Evaluator`.

pub mod fast;
pub mod host;
pub mod profile;
pub mod reference;
#[cfg(any(test, feature = "testing"))]
#[doc(hidden)]
pub mod testing;

use crate::body::forcing::{BodyForce, Forcing, PredictorBody};
pub use crate::body::shape::Outline;
use crate::boundary::damping::DampingLayer;
use crate::equations::eos::EquationOfState;
use crate::particles::Particles;
use crate::scheme::Scheme;
use glam::DVec2;

/// Which state an evaluation is at: the Beeman predicted state (its rates feed the
/// corrector) or a new state at the end of a step (its rates become level n).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    Predicted,
    New,
}

/// One body at one instant, as the loops over particles see it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyKinematics {
    pub centre: DVec2,
    pub velocity: DVec2,
    pub acceleration: DVec2,
    pub outline: Outline,
}

/// What a backend needs to know of the case: the scheme and the domain.
#[derive(Clone, Copy, Debug)]
pub struct Setting {
    pub scheme: Scheme,
    pub eos: EquationOfState,
    pub domain: (DVec2, DVec2),
    /// Period along each axis (0: not periodic).
    pub period: DVec2,
}

/// The reductions of one evaluation that the time-step rule needs.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Reductions {
    /// Largest |a_i| over freely moving particles (eta < 1), at level n.
    pub a_max: f64,
    /// Largest Monaghan-Kos factor over all pairs of the last new-state evaluation.
    pub mu_max: f64,
}

/// A particle whose state is not finite or out of the density band, for the message.
#[derive(Clone, Debug, PartialEq)]
pub struct BadParticle {
    pub id: u32,
    pub x: DVec2,
    pub quantity: String,
}

impl BadParticle {
    /// What is wrong with a particle's state (position, velocity, density; density
    /// `band`), for the message.
    pub fn quantity(
        x: DVec2,
        v: DVec2,
        rho: f64,
        kind: crate::particles::Kind,
        band: [f64; 2],
    ) -> String {
        let [lo, hi] = band;
        if !x.is_finite() {
            "position is not finite".to_string()
        } else if !v.is_finite() {
            "velocity is not finite".to_string()
        } else if !rho.is_finite() {
            "density is not finite".to_string()
        } else {
            format!(
                "density ratio {rho:.4} outside numerics.density_ratio_band [{lo}, {hi}] ({kind:?})"
            )
        }
    }
}

/// The particle with the largest acceleration among the freely moving ones (the one that
/// sets dt_f), for the message of a time step below the floor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FastestParticle {
    pub id: u32,
    pub x: DVec2,
    pub acceleration: f64,
}

/// The seam between the step schedule and the loops over particles.
pub trait Backend: Send {
    /// The backend's name, as `--backend` takes it.
    fn name(&self) -> &'static str;
    /// Make room for `n` particles and `bodies` bodies before an upload: an error names
    /// what does not fit (device memory on a GPU). Host backends grow as they go.
    fn reserve(&mut self, n: usize, bodies: usize) -> Result<(), String> {
        let _ = (n, bodies);
        Ok(())
    }
    /// Take over a particle state and evaluate its rates. At the `start` of a run both
    /// Beeman history levels are set to them (a^(n-1) = a^n); a resumed state keeps its
    /// own history.
    fn upload(&mut self, particles: Particles, bodies: &[BodyKinematics], start: bool);
    /// A copy of the particle state in the backend's canonical order.
    fn download(&self) -> Particles;
    /// Number of particles.
    fn len(&self) -> usize;
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Number of particles of each kind (fluid, wall, body).
    fn counts(&self) -> [usize; 3];

    /// Beeman predictor (Eqs. 14-17), keeping the start-of-step state for the corrector.
    fn predict(&mut self, dt: f64);
    /// The forced particles in the predicted state (`PredictorBody`): body velocities
    /// `u` at t + dt and rigid displacements `dx` to t + dt.
    fn predict_bodies(&mut self, mode: PredictorBody, u: &[DVec2], dx: &[DVec2]);
    /// Rates at the current state; `bodies` as they stand in this state.
    fn evaluate(&mut self, stage: Stage, bodies: &[BodyKinematics]);
    /// Beeman corrector (Eqs. 18-21) from the start-of-step state and the predicted rates.
    fn correct(&mut self, dt: f64);
    /// Virtual force (Eqs. 22-24) with body velocities `u` and displacements `dx`; the
    /// force on each body (Eq. 11), summed in id order.
    fn force_bodies(&mut self, u: &[DVec2], dx: &[DVec2], dt: f64) -> Vec<BodyForce>;
    /// Damping layers (after a step of length `dt`), removal of escaped particles
    /// (returned: how many), volume of solid at the bodies' new positions and, with
    /// volume forcing, capture of the fluid inside them (returned: how many).
    fn after_step(
        &mut self,
        damping: &[DampingLayer],
        dt: f64,
        bodies: &[BodyKinematics],
        forcing: Forcing,
    ) -> (usize, usize);
    /// Shift the Beeman history: the rates of the new state become level n.
    fn advance_history(&mut self);
    /// The reductions the time-step rule needs.
    fn reductions(&self) -> Reductions;
    /// The first particle (lowest id) whose state is not finite or whose density is
    /// outside `band`.
    fn check(&self, band: [f64; 2]) -> Option<BadParticle>;
    /// The freely moving particle with the largest acceleration.
    fn fastest(&self) -> Option<FastestParticle>;
    /// Bytes held per particle (state, neighbour structures, scratch).
    fn bytes_per_particle(&self) -> f64;
    /// Wall time per phase since the state was uploaded.
    fn profile(&self) -> profile::Profile;
    /// Bytes moved between host and device memory per step, on average since the
    /// upload; None for a backend whose state lives in host memory.
    fn traffic_per_step(&self) -> Option<f64> {
        None
    }
}

/// The backends `--backend` offers.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BackendKind {
    #[default]
    Fast,
    Reference,
    /// The GPU backend (`gpu`).
    Gpu,
    /// The GPU backend when an adapter that can run it is present, else `fast`.
    Auto,
}

impl BackendKind {
    pub const NAMES: [&'static str; 4] = ["fast", "reference", "gpu", "auto"];

    pub fn name(self) -> &'static str {
        match self {
            BackendKind::Fast => "fast",
            BackendKind::Reference => "reference",
            BackendKind::Gpu => "gpu",
            BackendKind::Auto => "auto",
        }
    }

    /// A new backend of this kind for a case's setting; for `gpu`, the reason when no
    /// adapter can run it. `auto` gives the GPU backend when one can, else `fast`.
    pub fn make(self, setting: Setting) -> Result<Box<dyn Backend>, String> {
        Ok(match self {
            BackendKind::Fast => Box::new(host::HostBackend::new(
                setting,
                fast::FastEvaluator::new(&setting),
            )),
            BackendKind::Reference => Box::new(host::HostBackend::new(
                setting,
                reference::ReferenceEvaluator::new(&setting),
            )),
            BackendKind::Gpu => make_gpu(setting)?,
            BackendKind::Auto => match make_gpu(setting) {
                Ok(b) => b,
                Err(_) => BackendKind::Fast.make(setting)?,
            },
        })
    }
}

impl BackendKind {
    /// `auto` made definite (`gpu` when an adapter can run it, else `fast`), with a line
    /// that says which was chosen and why; `gpu` with a line naming its adapter.
    pub fn resolve(self) -> (BackendKind, Option<String>) {
        match self {
            BackendKind::Auto => match gpu_adapter() {
                Ok(a) => (BackendKind::Gpu, Some(format!("backend auto: gpu, on {a}"))),
                Err(e) => (BackendKind::Fast, Some(format!("backend auto: fast ({e})"))),
            },
            BackendKind::Gpu => (
                BackendKind::Gpu,
                gpu_adapter().ok().map(|a| format!("backend gpu: on {a}")),
            ),
            k => (k, None),
        }
    }
}

/// A GPU backend that another crate supplies: how to name the adapter it would run on,
/// and how to open one for a case's setting. Each says why, in one line, when it can't.
#[derive(Clone, Copy, Debug)]
pub struct GpuProvider {
    pub probe: fn() -> Result<String, String>,
    pub open: fn(Setting) -> Result<Box<dyn Backend>, String>,
}

static GPU_PROVIDER: std::sync::OnceLock<GpuProvider> = std::sync::OnceLock::new();

/// Offers a GPU backend to `BackendKind::Gpu` and `Auto` for the rest of the process.
/// The first provider stays; later calls change nothing.
pub fn provide_gpu(provider: GpuProvider) {
    let _ = GPU_PROVIDER.set(provider);
}

const NO_GPU_BACKEND: &str = "this build of dfibsph has no gpu backend (the crate dfibsph-gpu)";

fn gpu_provider() -> Result<&'static GpuProvider, String> {
    GPU_PROVIDER.get().ok_or_else(|| NO_GPU_BACKEND.to_string())
}

fn gpu_adapter() -> Result<String, String> {
    gpu_provider().and_then(|p| (p.probe)())
}

fn make_gpu(setting: Setting) -> Result<Box<dyn Backend>, String> {
    gpu_provider().and_then(|p| (p.open)(setting))
}

impl std::str::FromStr for BackendKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "fast" => Ok(BackendKind::Fast),
            "reference" => Ok(BackendKind::Reference),
            "gpu" => Ok(BackendKind::Gpu),
            "auto" => Ok(BackendKind::Auto),
            _ => Err(format!(
                "unknown backend `{s}`; expected one of: {}",
                Self::NAMES.join(", ")
            )),
        }
    }
}

impl std::fmt::Display for BackendKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

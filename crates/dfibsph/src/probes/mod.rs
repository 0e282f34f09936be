//! Probes: observers called after each step that record time series from the solver
//! state (force on each body, free-surface elevation, velocity and pressure on lines).

pub mod front;
pub mod gauge;
pub mod interpolate;
pub mod line;

use crate::case::Case;
use crate::solver::Solver;

pub use crate::records::{ForceRow, FORCE_HEADER};

/// Force samples of every body at the solver's current state. Coefficients are
/// C = F / (0.5 rho0 U^2 D) with rho0 = U = 1: in-line C_d from F_x, transverse C_l from F_y.
pub fn force_rows(solver: &Solver, case: &Case) -> Vec<ForceRow> {
    let q = 0.5 * case.derived.reference_length;
    solver
        .progress
        .body_samples
        .iter()
        .enumerate()
        .map(|(b, s)| ForceRow {
            body: case.bodies[b].name.clone(),
            t: solver.progress.time,
            x: s.centre.x,
            y: s.centre.y,
            u: s.velocity.x,
            v: s.velocity.y,
            ax: s.acceleration.x,
            ay: s.acceleration.y,
            fx_ib: s.force.f_ib.x,
            fy_ib: s.force.f_ib.y,
            fx: s.f.x,
            fy: s.f.y,
            cd: s.f.x / q,
            cl: s.f.y / q,
        })
        .collect()
}

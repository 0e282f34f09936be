//! Probes: observers called after each step that record time series from the solver
//! state (force on each body, free-surface elevation, velocity and pressure on lines).

pub mod gauge;
pub mod line;

use crate::solver::Solver;

/// One row of `forces.csv`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ForceRow {
    pub body: usize,
    pub t: f64,
    pub x: f64,
    pub y: f64,
    pub u: f64,
    pub v: f64,
    pub ax: f64,
    pub ay: f64,
    pub fx_ib: f64,
    pub fy_ib: f64,
    pub fx: f64,
    pub fy: f64,
    pub cd: f64,
    pub cl: f64,
}

pub const FORCE_HEADER: &str = "body,t,x,y,u,v,ax,ay,fx_ib,fy_ib,fx,fy,cd,cl";

/// Force samples of every body at the solver's current state. Coefficients are
/// C = F / (0.5 rho0 U^2 D) with rho0 = U = 1: in-line C_d from F_x, transverse C_l from F_y.
pub fn force_rows(solver: &Solver, reference_length: f64) -> Vec<ForceRow> {
    let q = 0.5 * reference_length;
    solver
        .progress
        .body_samples
        .iter()
        .enumerate()
        .map(|(b, s)| ForceRow {
            body: b,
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

impl ForceRow {
    pub fn csv_line(&self, body_name: &str) -> String {
        format!(
            "{},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?},{:?}",
            body_name,
            self.t,
            self.x,
            self.y,
            self.u,
            self.v,
            self.ax,
            self.ay,
            self.fx_ib,
            self.fy_ib,
            self.fx,
            self.fy,
            self.cd,
            self.cl
        )
    }
}

//! Time integration: the Beeman predictor-corrector of the paper (Eqs. 14-24) and the
//! variable time step of Monaghan & Kos (1999). The stepper knows no physics: it calls
//! `Scheme::evaluate` through the `Solver` for rates, and the body module for the
//! virtual force.

use crate::equations::eos::EquationOfState;
use crate::particles::Particles;
use crate::scheme::Rates;
use glam::DVec2;
use rayon::prelude::*;

/// The state at the start of a step (t^n), kept for the corrector.
#[derive(Clone, Debug, Default)]
pub struct StepStart {
    pub x: Vec<DVec2>,
    pub v: Vec<DVec2>,
    pub rho: Vec<f64>,
}

impl StepStart {
    pub fn save(&mut self, p: &Particles) {
        self.x.clone_from(&p.x);
        self.v.clone_from(&p.v);
        self.rho.clone_from(&p.rho);
    }
}

/// Beeman predictor (Eqs. 14-17): u*, rho*, x* (x moves only where 1 - eta > 0), p*.
pub fn predict(p: &mut Particles, dt: f64, eos: &EquationOfState) {
    let (acc, acc_prev, drho, drho_prev, eta, kind) =
        (&p.acc, &p.acc_prev, &p.drho, &p.drho_prev, &p.eta, &p.kind);
    p.x.par_iter_mut()
        .zip(p.v.par_iter_mut())
        .zip(p.rho.par_iter_mut().zip(p.p.par_iter_mut()))
        .enumerate()
        .for_each(|(i, ((x, v), (rho, pr)))| {
            *rho += 0.5 * dt * (3.0 * drho[i] - drho_prev[i]);
            *pr = eos.pressure(*rho);
            if !kind[i].moves() {
                return;
            }
            let (a, a1) = (acc[i], acc_prev[i]);
            *x += (dt * *v + dt * dt / 6.0 * (4.0 * a - a1)) * (1.0 - eta[i]);
            *v += 0.5 * dt * (3.0 * a - a1);
        });
}

/// Beeman corrector (Eqs. 18-21): u**, rho^(n+1), x**, p^(n+1) from the start-of-step
/// state `s` and the rates `star` at the predicted state.
pub fn correct(p: &mut Particles, s: &StepStart, star: &Rates, dt: f64, eos: &EquationOfState) {
    let (acc, acc_prev, drho, drho_prev, eta, kind) =
        (&p.acc, &p.acc_prev, &p.drho, &p.drho_prev, &p.eta, &p.kind);
    p.x.par_iter_mut()
        .zip(p.v.par_iter_mut())
        .zip(p.rho.par_iter_mut().zip(p.p.par_iter_mut()))
        .enumerate()
        .for_each(|(i, ((x, v), (rho, pr)))| {
            *rho = s.rho[i] + dt / 12.0 * (5.0 * star.drho[i] + 8.0 * drho[i] - drho_prev[i]);
            *pr = eos.pressure(*rho);
            if !kind[i].moves() {
                return;
            }
            let (a_star, a, a1) = (star.acc[i], acc[i], acc_prev[i]);
            *x = s.x[i] + (dt * s.v[i] + dt * dt / 6.0 * (a_star + 2.0 * a)) * (1.0 - eta[i]);
            *v = s.v[i] + dt / 12.0 * (5.0 * a_star + 8.0 * a - a1);
        });
}

/// Shift the Beeman history after a step: level n becomes n-1, and the rates of the new
/// state become level n.
pub fn advance_history(p: &mut Particles, new: &Rates) {
    std::mem::swap(&mut p.acc_prev, &mut p.acc);
    std::mem::swap(&mut p.drho_prev, &mut p.drho);
    p.acc.clone_from(&new.acc);
    p.drho.clone_from(&new.drho);
}

/// Limits on the time step.
#[derive(Clone, Copy, Debug)]
pub struct TimeStepRule {
    /// Courant factor C of dt = C min(dt_f, dt_cv).
    pub cfl: f64,
    pub h: f64,
    pub c0: f64,
    /// Viscous limit 0.125 h^2 / nu.
    pub dt_viscous: f64,
}

/// The parts of the time-step choice, for reporting.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TimeStep {
    pub dt: f64,
    pub dt_force: f64,
    pub dt_cv: f64,
}

impl TimeStepRule {
    /// dt = min(C min(dt_f, dt_cv), 0.125 h^2/nu), with dt_f = min_i sqrt(h/|a_i|) over
    /// freely moving particles and dt_cv = h / (c0 + max_ij |mu_ij|).
    /// `a_max` is the largest |a_i| over freely moving particles.
    pub fn choose(&self, a_max: f64, mu_max: f64) -> TimeStep {
        let dt_force = if a_max > 0.0 {
            (self.h / a_max).sqrt()
        } else {
            f64::INFINITY
        };
        let dt_cv = self.h / (self.c0 + mu_max);
        let dt = (self.cfl * dt_force.min(dt_cv)).min(self.dt_viscous);
        TimeStep {
            dt,
            dt_force,
            dt_cv,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::Kind;

    const EOS: EquationOfState = EquationOfState {
        c0: 10.0,
        background: 0.0,
    };

    /// With constant acceleration the Beeman predictor-corrector integrates a uniformly
    /// accelerated particle exactly (x = x0 + u0 t + a t^2/2).
    #[test]
    fn beeman_is_exact_for_constant_acceleration() {
        let mut p = Particles::default();
        p.push(Kind::Fluid, DVec2::ZERO, DVec2::new(1.0, 0.5), 1.0, 1.0);
        let a = DVec2::new(0.3, -2.0);
        p.acc[0] = a;
        p.acc_prev[0] = a;
        let rates = Rates {
            acc: vec![a],
            drho: vec![0.0],
            ..Default::default()
        };
        let dt = 0.01;
        let mut s = StepStart::default();
        for _ in 0..100 {
            s.save(&p);
            predict(&mut p, dt, &EOS);
            correct(&mut p, &s, &rates, dt, &EOS);
            advance_history(&mut p, &rates);
        }
        let t = 1.0;
        let want = DVec2::new(1.0, 0.5) * t + 0.5 * a * t * t;
        assert!((p.x[0] - want).length() < 1e-12, "{}", p.x[0]);
        assert!((p.v[0] - (DVec2::new(1.0, 0.5) + a * t)).length() < 1e-12);
    }

    #[test]
    fn particles_inside_the_body_are_not_moved_by_the_fluid_update() {
        let mut p = Particles::default();
        p.push(
            Kind::Body,
            DVec2::new(1.0, 1.0),
            DVec2::new(1.0, 0.0),
            1.0,
            1.0,
        );
        p.eta[0] = 1.0;
        p.acc[0] = DVec2::new(5.0, 5.0);
        let mut s = StepStart::default();
        s.save(&p);
        predict(&mut p, 0.1, &EOS);
        assert_eq!(p.x[0], DVec2::new(1.0, 1.0));
        let rates = Rates {
            acc: vec![DVec2::new(5.0, 5.0)],
            drho: vec![0.0],
            ..Default::default()
        };
        correct(&mut p, &s, &rates, 0.1, &EOS);
        assert_eq!(p.x[0], DVec2::new(1.0, 1.0));
    }

    #[test]
    fn time_step_takes_the_tightest_limit() {
        let rule = TimeStepRule {
            cfl: 0.2,
            h: 0.048,
            c0: 10.0,
            dt_viscous: 1.0,
        };
        let ts = rule.choose(100.0, 2.0);
        assert!((ts.dt_force - (0.048f64 / 100.0).sqrt()).abs() < 1e-15);
        assert!((ts.dt_cv - 0.048 / 12.0).abs() < 1e-15);
        assert!((ts.dt - 0.2 * 0.004).abs() < 1e-15);
        let tight = TimeStepRule {
            dt_viscous: 1e-4,
            ..rule
        };
        assert_eq!(tight.choose(100.0, 2.0).dt, 1e-4);
    }
}

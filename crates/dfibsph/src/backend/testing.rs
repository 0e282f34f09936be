//! Particle sets and settings the backends' tests share.

use super::{BodyKinematics, Outline, Setting};
use crate::equations::correction::CorrectionMode;
use crate::equations::eos::EquationOfState;
use crate::equations::momentum::BodyNoSlip;
use crate::kernel::Wendland;
use crate::particles::{Kind, Particles};
use crate::scheme::Scheme;
use glam::DVec2;

/// A jittered lattice of fluid particles with two rows of wall particles along the
/// bottom and a disc of body particles; pressure, density and velocity vary.
pub fn particles(n: usize, dx: f64) -> Particles {
    let mut p = Particles::default();
    let mut rnd = crate::equations::testing::uniform(7);
    let centre = DVec2::splat(0.5 * n as f64 * dx);
    for iy in 0..n {
        for ix in 0..n {
            let at = DVec2::new(ix as f64, iy as f64) * dx;
            let kind = if iy < 2 {
                Kind::Wall
            } else if (at - centre).length() < 0.2 * n as f64 * dx {
                Kind::Body
            } else {
                Kind::Fluid
            };
            let jitter = if kind == Kind::Wall {
                DVec2::ZERO
            } else {
                DVec2::new(rnd(), rnd()) * 0.3 * dx
            };
            let x = at + jitter;
            let v = DVec2::new((3.0 * x.y).sin(), 0.5 * (2.0 * x.x).cos());
            let rho = 1.0 + 0.01 * (x.x - 0.7 * x.y) + 0.002 * rnd();
            p.push(
                kind,
                x,
                if kind == Kind::Wall { DVec2::ZERO } else { v },
                dx * dx,
                rho,
            );
        }
    }
    let eos = EquationOfState {
        c0: 10.0,
        background: 0.0,
    };
    for i in 0..p.len() {
        p.p[i] = eos.pressure(p.rho[i]);
    }
    p
}

pub fn setting(
    dx: f64,
    n: usize,
    mode: CorrectionMode,
    no_slip: BodyNoSlip,
    period: DVec2,
) -> Setting {
    Setting {
        scheme: Scheme {
            kernel: Wendland::new(1.2 * dx),
            c0: 10.0,
            delta: 0.1,
            nu: 0.01,
            gravity: DVec2::new(0.0, -1.0),
            correction_min_eigenvalue: 0.3,
            correction_mode: mode,
            body_no_slip: no_slip,
            no_slip_max_factor: 3.0,
        },
        eos: EquationOfState {
            c0: 10.0,
            background: 0.0,
        },
        domain: (DVec2::splat(-dx), DVec2::splat(n as f64 * dx)),
        period,
    }
}

pub fn body(n: usize, dx: f64) -> Vec<BodyKinematics> {
    vec![BodyKinematics {
        centre: DVec2::splat(0.5 * n as f64 * dx),
        velocity: DVec2::new(0.3, 0.0),
        acceleration: DVec2::new(0.0, 0.2),
        outline: Outline::Circle {
            radius: 0.2 * n as f64 * dx,
        },
    }]
}

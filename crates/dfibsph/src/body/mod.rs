//! Immersed bodies for the direct-forcing immersed boundary (DFIB, Noor et al. 2009):
//! a shape (volume-of-solid function, body-fitted particles), a prescribed motion, and
//! the virtual force with the force it puts on the body (paper Eqs. 9-11, 22-24).

pub mod forcing;
pub mod motion;
pub mod shape;

use crate::backend::BodyKinematics;
use crate::equations::NearBody;
use glam::DVec2;
pub use motion::{Motion, Oscillation, Stationary};
pub use shape::{Circle, Shape};

/// One immersed body: its shape placed at a reference point that follows the motion.
#[derive(Debug)]
pub struct Body {
    pub name: String,
    pub shape: Box<dyn Shape>,
    pub motion: Box<dyn Motion>,
    /// Reference point (the centre for a circle) at t = 0.
    pub origin: DVec2,
}

impl Body {
    /// The motion, from t = 0 on: before it (while the liquid settles, `run.settle_time`)
    /// the body rests at its origin.
    fn moving(&self, t: f64) -> Option<&dyn Motion> {
        (t >= 0.0).then_some(&*self.motion)
    }

    /// Reference point at time t.
    pub fn centre(&self, t: f64) -> DVec2 {
        self.origin + self.moving(t).map_or(DVec2::ZERO, |m| m.displacement(t))
    }

    /// Velocity at time t (zero before t = 0).
    pub fn velocity(&self, t: f64) -> DVec2 {
        self.moving(t).map_or(DVec2::ZERO, |m| m.velocity(t))
    }

    /// Acceleration at time t (zero before t = 0).
    pub fn acceleration(&self, t: f64) -> DVec2 {
        self.moving(t).map_or(DVec2::ZERO, |m| m.acceleration(t))
    }

    /// The body at time t as plain data.
    pub fn kinematics(&self, t: f64) -> BodyKinematics {
        BodyKinematics {
            centre: self.centre(t),
            velocity: self.velocity(t),
            acceleration: self.acceleration(t),
            outline: self.shape.plain(),
        }
    }

    /// Volume of solid eta (Eq. 10) of a point x at time t.
    pub fn volume_of_solid(&self, x: DVec2, t: f64) -> f64 {
        self.shape.volume_of_solid(x - self.centre(t))
    }
}

/// Each body at time t as plain data for the loops over particles.
pub fn kinematics(bodies: &[Body], t: f64) -> Vec<BodyKinematics> {
    bodies.iter().map(|b| b.kinematics(t)).collect()
}

/// Where every particle stands relative to the nearest body outline (signed distance,
/// negative inside; normal, curvature; that body's velocity and acceleration), in a
/// domain with the given period (0: not periodic on that axis). Wall particles get
/// `NearBody::FAR`. Used by the no-slip continuation of the viscous term
/// (`equations::momentum`).
pub fn near_bodies(
    particles: &crate::particles::Particles,
    bodies: &[BodyKinematics],
    period: DVec2,
    out: &mut Vec<NearBody>,
) {
    use rayon::prelude::*;
    out.resize(particles.len(), NearBody::FAR);
    out.par_iter_mut()
        .zip(particles.x.par_iter().zip(particles.kind.par_iter()))
        .for_each(|(nb, (x, kind))| {
            *nb = NearBody::FAR;
            if !kind.moves() {
                return;
            }
            for b in bodies {
                let local = crate::equations::minimum_image(*x - b.centre, period);
                let d = b.outline.signed_distance(local);
                if d < nb.distance {
                    *nb = NearBody {
                        distance: d,
                        normal: b.outline.outward_normal(local),
                        curvature: b.outline.curvature(local),
                        velocity: b.velocity,
                        acceleration: b.acceleration,
                    };
                }
            }
        });
}

/// How a body's region is filled with particles at t = 0.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BodyLayout {
    /// Body-fitted particles (`Shape::fill`: rings for a circle, the outer one
    /// `body_outline_offset` dx inside the outline), as the paper describes.
    #[default]
    Fitted,
    /// The points of the fluid's square lattice that fall inside the outline (the
    /// staircase body of grid-based immersed boundaries), each of area dx^2.
    Lattice,
}

//! Immersed bodies for the direct-forcing immersed boundary (DFIB, Noor et al. 2009):
//! a shape (volume-of-solid function, body-fitted particles), a prescribed motion, and
//! the virtual force with the force it puts on the body (paper Eqs. 9-11, 22-24).

pub mod forcing;
pub mod motion;
pub mod shape;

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
    /// Reference point at time t.
    pub fn centre(&self, t: f64) -> DVec2 {
        self.origin + self.motion.displacement(t)
    }

    /// Volume of solid eta (Eq. 10) of a point x at time t.
    pub fn volume_of_solid(&self, x: DVec2, t: f64) -> f64 {
        self.shape.volume_of_solid(x - self.centre(t))
    }
}

/// Signed distance of every particle to the nearest body outline at time t (negative
/// inside a body), in a domain with the given period (0: not periodic on that axis).
/// Wall particles get +infinity. Used by the no-slip extrapolation of the viscous term
/// (`equations::momentum::no_slip_factor`).
pub fn surface_distances(
    particles: &crate::particles::Particles,
    bodies: &[Body],
    t: f64,
    period: DVec2,
    out: &mut Vec<f64>,
) {
    use rayon::prelude::*;
    let centres: Vec<DVec2> = bodies.iter().map(|b| b.centre(t)).collect();
    out.resize(particles.len(), f64::INFINITY);
    out.par_iter_mut()
        .zip(particles.x.par_iter().zip(particles.kind.par_iter()))
        .for_each(|(d, (x, kind))| {
            *d = f64::INFINITY;
            if kind.moves() {
                for (b, c) in bodies.iter().zip(&centres) {
                    let local = crate::equations::minimum_image(*x - *c, period);
                    *d = d.min(b.shape.signed_distance(local));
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

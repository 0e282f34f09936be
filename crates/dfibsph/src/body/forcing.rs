//! The virtual force of the direct-forcing immersed boundary and the force it puts on
//! each body (paper Eqs. 9-11, 22-24; docs/method-notes.md, "Force on the body").

use crate::backend::BodyKinematics;
use crate::particles::{Kind, Particles, NO_BODY};
use glam::DVec2;
use rayon::prelude::*;

/// Which particles the virtual force acts on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Forcing {
    /// The body-fitted particles only: eta is 1 for them and 0 for every fluid particle.
    /// The forced particle set, and so M_in, stays exactly the body's.
    BodyParticles,
    /// Every moving particle by position (Eq. 10 applied to all particles): a fluid
    /// particle that crosses the outline is captured: it becomes a body particle and
    /// moves with the body from then on (Eq. 24 moves it rigidly, so it never leaves).
    Volume,
}

/// Under `Forcing::Volume`, turn every fluid particle that lies inside a body into a body
/// particle (it is captured: forced to the body's velocity and moved rigidly with it).
/// Returns the number captured.
pub fn capture_inside_fluid(particles: &mut Particles) -> usize {
    let mut n = 0;
    for (k, o) in particles.kind.iter_mut().zip(&particles.owner) {
        if *k == Kind::Fluid && *o != NO_BODY {
            *k = Kind::Body;
            n += 1;
        }
    }
    n
}

/// Set eta_i (Eq. 10) and the owning body of every moving particle for the bodies at
/// their present positions, for the particles `forcing` selects. Where bodies overlap
/// the first one listed wins.
pub fn assign_volume_of_solid(
    particles: &mut Particles,
    bodies: &[BodyKinematics],
    forcing: Forcing,
) {
    let (x, kind) = (&particles.x, &particles.kind);
    particles
        .eta
        .par_iter_mut()
        .zip(particles.owner.par_iter_mut())
        .enumerate()
        .for_each(|(i, (eta, owner))| {
            *eta = 0.0;
            *owner = NO_BODY;
            if !kind[i].moves() || (forcing == Forcing::BodyParticles && kind[i] != Kind::Body) {
                return;
            }
            for (bi, b) in bodies.iter().enumerate() {
                let local = x[i] - b.centre;
                let r = b.outline.bounding_radius();
                if local.length_squared() > r * r * 1.0001 {
                    continue;
                }
                let e = b.outline.volume_of_solid(local);
                if e > 0.0 {
                    *eta = e;
                    *owner = bi as u32;
                    return;
                }
            }
        });
}

/// Give the forced particles the body velocity at the predicted state:
/// u*_i <- eta_i u_s + (1 - eta_i) u*_i. Without it the Beeman predictor (Eq. 14) moves
/// the body particles with their own, unforced accelerations, which for the outer ring
/// carry the whole surface force of the body (of order p / dx), so the fluid would see a
/// body surface moving at the wrong velocity during the predicted evaluation.
pub fn impose_body_velocity(particles: &mut Particles, body_velocity: &[DVec2]) {
    let (eta, owner) = (&particles.eta, &particles.owner);
    particles.v.par_iter_mut().enumerate().for_each(|(i, v)| {
        let b = owner[i];
        if b != NO_BODY {
            *v = eta[i] * body_velocity[b as usize] + (1.0 - eta[i]) * *v;
        }
    });
}

/// How the forced particles enter the Beeman predicted state (the first force
/// evaluation of a step), `numerics.predictor_body`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PredictorBody {
    /// As the paper writes Eqs. 14-16: the forced particles keep their start-of-step
    /// positions (Eq. 16 moves only where 1 - eta > 0) and take their own unforced
    /// accelerations.
    #[default]
    Paper,
    /// As the paper for positions, but with the body velocity u_s(t + dt).
    Velocity,
    /// Moved rigidly with the body to x_s(t + dt) and given u_s(t + dt): the predicted
    /// state is then the body's at t + dt, as the fluid's is. The corrector (Eq. 20)
    /// starts again from the start-of-step positions, so the step's result is still
    /// x** + dx_s eta (Eq. 24).
    Rigid,
}

impl PredictorBody {
    /// Whether the forced particles take the body velocity in the predicted state.
    pub fn imposes_velocity(self) -> bool {
        self != PredictorBody::Paper
    }

    /// Whether the forced particles move with the body in the predicted state.
    pub fn moves_rigidly(self) -> bool {
        self == PredictorBody::Rigid
    }
}

/// Move the forced particles with their bodies: x_i <- x_i + eta_i dx_s of the owning
/// body (the rigid part of Eq. 24).
pub fn move_with_bodies(particles: &mut Particles, body_displacement: &[DVec2]) {
    let (eta, owner) = (&particles.eta, &particles.owner);
    particles.x.par_iter_mut().enumerate().for_each(|(i, x)| {
        let b = owner[i];
        if b != NO_BODY {
            *x += body_displacement[b as usize] * eta[i];
        }
    });
}

/// The force on one body at one instant.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BodyForce {
    /// F_ib = -sum_i m_i f_i over the particles with eta_i > 0 (Eq. 11).
    pub f_ib: DVec2,
    /// Mass of the fluid carried inside the body, M_in = sum_i m_i eta_i.
    pub inside_mass: f64,
    /// Number of particles with eta_i > 0.
    pub inside_count: usize,
}

impl BodyForce {
    /// F = F_ib + M_in a_s: the hydrodynamic force less hydrostatic buoyancy.
    pub fn force(&self, body_acceleration: DVec2) -> DVec2 {
        self.f_ib + self.inside_mass * body_acceleration
    }
}

/// Apply the virtual force (Eqs. 22-24) to the corrected state `v` (u**) and `x` (x**):
///   f_i = eta_i (u_s - u_i**)/dt,  u_i = u_i** + dt f_i,  x_i = x_i** + dx_s eta_i,
/// and return the force on each body. `body_velocity[b]` is u_s^(n+1) and
/// `body_displacement[b]` is dx_s^(n+1) of body b. The sums over the forced particles
/// run in id order, so the force does not depend on the particles' order in memory;
/// `forced` is scratch (id, index) for that order.
pub fn apply_virtual_force(
    particles: &mut Particles,
    body_velocity: &[DVec2],
    body_displacement: &[DVec2],
    dt: f64,
    forced: &mut Vec<(u32, u32)>,
) -> Vec<BodyForce> {
    let nb = body_velocity.len();
    if nb == 0 {
        return Vec::new();
    }
    let (id, owner) = (&particles.id, &particles.owner);
    forced.clear();
    forced.par_extend(
        (0..owner.len() as u32)
            .into_par_iter()
            .filter(|&i| owner[i as usize] != NO_BODY)
            .map(|i| (id[i as usize], i)),
    );
    forced.par_sort_unstable();
    let mut total = vec![BodyForce::default(); nb];
    for &(_, i) in forced.iter() {
        let i = i as usize;
        let (b, eta, m) = (
            particles.owner[i] as usize,
            particles.eta[i],
            particles.mass[i],
        );
        let f = eta * (body_velocity[b] - particles.v[i]) / dt;
        particles.v[i] += dt * f;
        particles.x[i] += body_displacement[b] * eta;
        total[b].f_ib -= m * f;
        total[b].inside_mass += m * eta;
        total[b].inside_count += 1;
    }
    total
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::{Body, Circle, Oscillation};

    fn one_body() -> Vec<Body> {
        vec![Body {
            name: "c".into(),
            shape: Box::new(Circle { radius: 0.5 }),
            motion: Box::new(Oscillation::impulsive(DVec2::X, 1.0, 1.0)),
            origin: DVec2::ZERO,
        }]
    }

    /// Force bookkeeping on a body moving through fluid at rest: if the particles inside
    /// had reached u** = u_n + dt a with a = 0 (no fluid force), F_ib is minus the mass
    /// times the change of body velocity, and F = F_ib + M_in a_s is zero for a constant
    /// acceleration.
    #[test]
    fn virtual_force_bookkeeping() {
        let mut p = Particles::default();
        let dt = 1e-3;
        let u_old = DVec2::new(-0.3, 0.0);
        for k in 0..10 {
            p.push(
                Kind::Body,
                DVec2::new(0.04 * k as f64, 0.0),
                u_old,
                0.0016,
                1.0,
            );
        }
        p.push(
            Kind::Fluid,
            DVec2::new(2.0, 0.0),
            DVec2::new(0.1, 0.0),
            0.0016,
            1.0,
        );
        let bodies = one_body();
        assign_volume_of_solid(
            &mut p,
            &crate::body::kinematics(&bodies, 0.0),
            Forcing::Volume,
        );
        assert_eq!(p.owner[10], NO_BODY);
        let a_s = DVec2::new(2.0, 0.0);
        let u_new = u_old + dt * a_s;
        let forces = apply_virtual_force(
            &mut p,
            &[u_new],
            &[DVec2::new(1e-4, 0.0)],
            dt,
            &mut Vec::new(),
        );
        let m_in = 10.0 * 0.0016;
        assert!((forces[0].inside_mass - m_in).abs() < 1e-15);
        assert_eq!(forces[0].inside_count, 10);
        assert!((forces[0].f_ib - (-m_in * a_s)).length() < 1e-12);
        assert!(forces[0].force(a_s).length() < 1e-12);
        // the inside particles now move with the body; the outside one is untouched
        assert!((p.v[3] - u_new).length() < 1e-15);
        assert!((p.x[3].x - (0.12 + 1e-4)).abs() < 1e-15);
        assert_eq!(p.v[10], DVec2::new(0.1, 0.0));
        assert_eq!(p.x[10], DVec2::new(2.0, 0.0));
    }

    /// The rigid predictor move shifts the forced particles by eta dx_s of their own body
    /// and leaves every other particle where it was.
    #[test]
    fn move_with_bodies_moves_only_forced_particles() {
        let mut p = Particles::default();
        p.push(Kind::Body, DVec2::new(0.1, 0.0), DVec2::ZERO, 1e-3, 1.0);
        p.push(Kind::Fluid, DVec2::new(2.0, 0.0), DVec2::ZERO, 1e-3, 1.0);
        assign_volume_of_solid(
            &mut p,
            &crate::body::kinematics(&one_body(), 0.0),
            Forcing::Volume,
        );
        let dx_s = DVec2::new(3e-3, -1e-3);
        move_with_bodies(&mut p, &[dx_s]);
        assert_eq!(p.x[0], DVec2::new(0.1, 0.0) + dx_s);
        assert_eq!(p.x[1], DVec2::new(2.0, 0.0));
    }

    #[test]
    fn force_sum_does_not_depend_on_thread_count() {
        let mut p = Particles::default();
        for k in 0..20000 {
            let th = k as f64 * 0.37;
            let r = 0.5 * ((k % 97) as f64 / 97.0);
            p.push(
                Kind::Body,
                r * DVec2::new(th.cos(), th.sin()),
                DVec2::new((k as f64).sin(), (k as f64 * 0.3).cos()),
                1e-3 * (1.0 + (k % 7) as f64),
                1.0,
            );
        }
        let bodies = one_body();
        assign_volume_of_solid(
            &mut p,
            &crate::body::kinematics(&bodies, 0.0),
            Forcing::Volume,
        );
        let run = |threads: usize| {
            let mut q = p.clone();
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| {
                    apply_virtual_force(&mut q, &[DVec2::X], &[DVec2::ZERO], 1e-3, &mut Vec::new())
                })
        };
        assert_eq!(run(1), run(3));
        // nor on the particles' order in memory
        let mut q = p.clone();
        let reversed: Vec<u32> = (0..q.len() as u32).rev().collect();
        q.permute(&reversed);
        let f = apply_virtual_force(&mut q, &[DVec2::X], &[DVec2::ZERO], 1e-3, &mut Vec::new());
        assert_eq!(f, run(2));
    }
}

//! Particle storage: one array per property (structure of arrays), every array indexed by
//! the same particle index. Particles are reordered by cell between steps for memory
//! locality; `id` keeps each particle's original number for output.

use glam::DVec2;

/// What a particle is. Fluid and body particles obey the same SPH equations; the virtual
/// force ties the particles inside a body to its motion. Wall particles are dynamic
/// boundary particles: fixed, zero velocity, density from the continuity equation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[repr(u8)]
pub enum Kind {
    Fluid = 0,
    Wall = 1,
    Body = 2,
}

impl Kind {
    /// Whether the particle moves (integrated in time): fluid and body particles.
    #[inline]
    pub fn moves(self) -> bool {
        self != Kind::Wall
    }
}

/// No body covers this particle.
pub const NO_BODY: u32 = u32::MAX;

#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Particles {
    pub id: Vec<u32>,
    pub kind: Vec<Kind>,
    pub mass: Vec<f64>,
    pub x: Vec<DVec2>,
    pub v: Vec<DVec2>,
    pub rho: Vec<f64>,
    pub p: Vec<f64>,
    /// Volume of solid eta_i (paper Eq. 10) for the current body positions.
    pub eta: Vec<f64>,
    /// Which body the particle lies in (NO_BODY when eta = 0).
    pub owner: Vec<u32>,
    /// Beeman history: a^n and a^(n-1) (accelerations without the virtual force).
    pub acc: Vec<DVec2>,
    pub acc_prev: Vec<DVec2>,
    /// Beeman history: drho/dt at n and n-1.
    pub drho: Vec<f64>,
    pub drho_prev: Vec<f64>,
}

impl Particles {
    pub fn len(&self) -> usize {
        self.x.len()
    }

    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Append one particle at rest-state history.
    pub fn push(&mut self, kind: Kind, x: DVec2, v: DVec2, mass: f64, rho: f64) {
        self.id.push(self.x.len() as u32);
        self.kind.push(kind);
        self.mass.push(mass);
        self.x.push(x);
        self.v.push(v);
        self.rho.push(rho);
        self.p.push(0.0);
        self.eta.push(0.0);
        self.owner.push(NO_BODY);
        self.acc.push(DVec2::ZERO);
        self.acc_prev.push(DVec2::ZERO);
        self.drho.push(0.0);
        self.drho_prev.push(0.0);
    }

    /// Number of particles of one kind.
    pub fn count(&self, kind: Kind) -> usize {
        self.kind.iter().filter(|&&k| k == kind).count()
    }

    /// Reorder every array so that new index n holds old particle `order[n]`.
    pub fn permute(&mut self, order: &[u32]) {
        assert_eq!(order.len(), self.len());
        self.select(order);
    }

    /// Keep only the particles `keep` (old indices), in that order.
    pub fn select(&mut self, order: &[u32]) {
        fn apply<T: Copy>(v: &mut Vec<T>, order: &[u32]) {
            let reordered: Vec<T> = order.iter().map(|&o| v[o as usize]).collect();
            *v = reordered;
        }
        apply(&mut self.id, order);
        apply(&mut self.kind, order);
        apply(&mut self.mass, order);
        apply(&mut self.x, order);
        apply(&mut self.v, order);
        apply(&mut self.rho, order);
        apply(&mut self.p, order);
        apply(&mut self.eta, order);
        apply(&mut self.owner, order);
        apply(&mut self.acc, order);
        apply(&mut self.acc_prev, order);
        apply(&mut self.drho, order);
        apply(&mut self.drho_prev, order);
    }

    /// The permutation that sorts particles back into their original (id) order.
    pub fn id_order(&self) -> Vec<u32> {
        let mut order = vec![0u32; self.len()];
        for (n, &id) in self.id.iter().enumerate() {
            order[id as usize] = n as u32;
        }
        order
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn permute_and_restore_id_order() {
        let mut p = Particles::default();
        for k in 0..5 {
            p.push(
                Kind::Fluid,
                DVec2::new(k as f64, 0.0),
                DVec2::ZERO,
                1.0,
                1.0,
            );
        }
        p.permute(&[3, 1, 4, 0, 2]);
        assert_eq!(p.id, vec![3, 1, 4, 0, 2]);
        assert_eq!(p.x[0].x, 3.0);
        let back = p.id_order();
        p.permute(&back);
        assert_eq!(p.id, vec![0, 1, 2, 3, 4]);
        assert_eq!(p.x[4].x, 4.0);
    }
}

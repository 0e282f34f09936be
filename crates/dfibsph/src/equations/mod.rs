//! The semi-discrete equations of the paper's Section 2, one small unit per term.
//!
//! Each term is a pure function of one particle pair (i, j) written in the paper's
//! notation, with x_ij = x_j - x_i and the corrected kernel gradient grad~_i W_ij
//! (Eq. 8). `scheme` assembles the terms into the rates of change used by the time
//! integrator; nothing here knows about time stepping.

pub mod continuity;
pub mod correction;
pub mod density_gradient;
pub mod eos;
pub mod momentum;
pub mod vorticity;

use crate::lanes::Vector;
use crate::particles::Kind;
use glam::DVec2;

/// Read-only view of the particle state that the equations need.
#[derive(Clone, Copy)]
pub struct Fields<'a> {
    pub x: &'a [DVec2],
    pub v: &'a [DVec2],
    pub rho: &'a [f64],
    pub p: &'a [f64],
    pub mass: &'a [f64],
    pub kind: &'a [Kind],
    /// Each particle's place relative to the nearest body outline, for the no-slip
    /// continuation of the viscous term; empty when it is not used.
    pub near_body: &'a [NearBody],
    /// Period of a periodic domain along x and y (0: not periodic along that axis).
    pub period: DVec2,
}

/// A particle's place relative to the nearest body outline and that body's motion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NearBody {
    /// Signed distance to the outline (negative inside); +infinity for wall particles
    /// and where there is no body.
    pub distance: f64,
    /// Unit outward normal of the outline at the nearest point.
    pub normal: DVec2,
    /// Curvature of the outline there (1/R for a circle).
    pub curvature: f64,
    /// The body's velocity and acceleration (rigid translation).
    pub velocity: DVec2,
    pub acceleration: DVec2,
}

impl NearBody {
    /// No body in reach.
    pub const FAR: NearBody = NearBody {
        distance: f64::INFINITY,
        normal: DVec2::X,
        curvature: 0.0,
        velocity: DVec2::ZERO,
        acceleration: DVec2::ZERO,
    };
}

/// The minimum-image form of a separation in a domain with the given period
/// (0 on an axis that is not periodic).
#[inline]
pub fn minimum_image(d: DVec2, period: DVec2) -> DVec2 {
    DVec2::new(wrap_axis(d.x, period.x), wrap_axis(d.y, period.y))
}

/// One component of `minimum_image` along an axis of period `l` (0: not periodic).
#[inline(always)]
pub fn wrap_axis(v: f64, l: f64) -> f64 {
    // positions are kept in [0, period), so one shift suffices (and is cheaper than round)
    if l > 0.0 {
        if v > 0.5 * l {
            return v - l;
        }
        if v < -0.5 * l {
            return v + l;
        }
    }
    v
}

impl<'a> Fields<'a> {
    /// The equations' view of a particle set.
    pub fn of(
        p: &'a crate::particles::Particles,
        near_body: &'a [NearBody],
        period: DVec2,
    ) -> Self {
        Fields {
            x: &p.x,
            v: &p.v,
            rho: &p.rho,
            p: &p.p,
            mass: &p.mass,
            kind: &p.kind,
            near_body,
            period,
        }
    }

    /// x_ij = x_j - x_i (minimum image in a periodic domain).
    #[inline]
    pub fn x_ij(&self, xi: DVec2, j: usize) -> DVec2 {
        minimum_image(self.x[j] - xi, self.period)
    }

    /// Particle volume V_j = m_j / rho_j.
    #[inline]
    pub fn volume(&self, j: usize) -> f64 {
        self.mass[j] / self.rho[j]
    }

    pub fn len(&self) -> usize {
        self.x.len()
    }

    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
}

/// The uncorrected kernel gradient grad_i W_ij from the stored factor
/// f = (dW/dr)/r and x_ij = x_j - x_i: grad_i W_ij = f (x_i - x_j).
#[inline]
pub fn kernel_gradient<V: Vector>(f: V::S, x_ij: V) -> V {
    x_ij * -f
}

#[cfg(any(test, feature = "testing"))]
#[doc(hidden)]
pub mod testing {
    //! Hand-made particle sets for the equations' exact-result tests.
    use crate::kernel::Wendland;
    use crate::neighbours::{CellGrid, CellList, NeighbourList};
    use crate::particles::Kind;
    use glam::DVec2;

    /// A deterministic pseudo-random sequence, uniform in [-0.5, 0.5).
    pub fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 33) as f64 / (1u64 << 31) as f64) - 0.5
        }
    }

    pub struct Lattice {
        pub x: Vec<DVec2>,
        pub v: Vec<DVec2>,
        pub rho: Vec<f64>,
        pub p: Vec<f64>,
        pub mass: Vec<f64>,
        pub kind: Vec<Kind>,
        pub kernel: Wendland,
        pub nl: NeighbourList,
        pub dx: f64,
        pub n: usize,
    }

    impl Lattice {
        /// An n x n square lattice of spacing dx, h = 1.2 dx, optionally jittered by a
        /// deterministic pseudo-random offset of up to `jitter` dx.
        pub fn new(n: usize, dx: f64, jitter: f64) -> Self {
            let mut x = Vec::new();
            let mut rnd = uniform(12345);
            for iy in 0..n {
                for ix in 0..n {
                    let j = DVec2::new(rnd(), rnd()) * jitter * dx;
                    x.push(DVec2::new(ix as f64 * dx, iy as f64 * dx) + j);
                }
            }
            let m = x.len();
            let kernel = Wendland::new(1.2 * dx);
            let mut l = Lattice {
                v: vec![DVec2::ZERO; m],
                rho: vec![1.0; m],
                p: vec![0.0; m],
                mass: vec![dx * dx; m],
                kind: vec![Kind::Fluid; m],
                x,
                kernel,
                nl: NeighbourList::default(),
                dx,
                n,
            };
            l.rebuild();
            l
        }

        pub fn rebuild(&mut self) {
            let extent = DVec2::splat(self.n as f64 * self.dx);
            let grid = CellGrid::covering(DVec2::splat(-self.dx), extent, self.kernel.support());
            let cells = CellList::build(grid, &self.x);
            self.nl.rebuild(&cells, &self.x, &self.kernel);
        }

        pub fn fields(&self) -> super::Fields<'_> {
            super::Fields {
                x: &self.x,
                v: &self.v,
                rho: &self.rho,
                p: &self.p,
                mass: &self.mass,
                kind: &self.kind,
                near_body: &[],
                period: DVec2::ZERO,
            }
        }

        /// Particles at least `margin` kernel supports from every edge.
        pub fn interior(&self, margin: f64) -> Vec<usize> {
            let lo = margin * self.kernel.support();
            let hi = (self.n - 1) as f64 * self.dx - lo;
            (0..self.x.len())
                .filter(|&i| {
                    let p = self.x[i];
                    p.x > lo && p.y > lo && p.x < hi && p.y < hi
                })
                .collect()
        }
    }
}

//! Interpolation at a point by kernel sums, the one used by every observer (line probes,
//! wave gauges, the surge front, the vorticity figure):
//!
//!   phi(x) = sum_j V_j W(|x - x_j|, h)            (the liquid fraction; 1 inside the liquid)
//!   q(x)   = sum_j q_j V_j W(|x - x_j|, h) / phi(x)  (Shepard-normalised value)
//!
//! over the particles the caller includes. A point is in the liquid where
//! phi >= [`IN_LIQUID`] = 1/2: phi falls from 1 to 0 across a free surface over one
//! kernel support and crosses 1/2 at the surface of a still liquid (to a tenth of a
//! spacing, `gauge` tests), and a lone splashed particle gives phi <= V W(0) ~ 0.39
//! (h = 1.2 dx), so it is never taken for liquid.

use crate::kernel::Wendland;
use crate::neighbours::CellList;
use glam::DVec2;

/// The liquid fraction phi at and above which a point is in the liquid.
pub const IN_LIQUID: f64 = 0.5;

/// Kernel sums at one point: phi and sum_j V_j W q_j for each of `N` quantities.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KernelSums<const N: usize> {
    pub phi: f64,
    pub sums: [f64; N],
}

impl<const N: usize> KernelSums<N> {
    /// Whether the point is in the liquid (phi >= [`IN_LIQUID`]).
    pub fn in_liquid(&self) -> bool {
        self.phi >= IN_LIQUID
    }

    /// The Shepard-normalised quantities, where the point is in the liquid.
    pub fn values(&self) -> Option<[f64; N]> {
        self.in_liquid()
            .then(|| std::array::from_fn(|k| self.sums[k] / self.phi))
    }
}

/// The kernel sums at `at` over the particles at `x` (listed in `cells`). `particle(j)`
/// gives particle j's volume V_j and its `N` quantities, or None to leave it out.
pub fn kernel_sums<const N: usize>(
    cells: &CellList,
    x: &[DVec2],
    kernel: &Wendland,
    at: DVec2,
    mut particle: impl FnMut(usize) -> Option<(f64, [f64; N])>,
) -> KernelSums<N> {
    let mut s = KernelSums {
        phi: 0.0,
        sums: [0.0; N],
    };
    cells.for_each_near(x, at, kernel.support(), |j, _d, r2| {
        if let Some((volume, q)) = particle(j) {
            let w = volume * kernel.w(r2.sqrt());
            s.phi += w;
            for (sum, q) in s.sums.iter_mut().zip(q) {
                *sum += w * q;
            }
        }
    });
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::neighbours::CellGrid;

    /// Inside a lattice the liquid fraction is 1 to the kernel's discretisation, a
    /// linear field is reproduced, a point one support outside has phi = 0, and a lone
    /// particle never counts as liquid.
    #[test]
    fn lattice_interior_edge_and_lone_particle() {
        let dx = 0.1;
        let kernel = Wendland::new(1.2 * dx);
        let mut x = Vec::new();
        for i in 0..40 {
            for j in 0..40 {
                x.push(DVec2::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx));
            }
        }
        let grid = CellGrid::covering(DVec2::splat(-1.0), DVec2::splat(5.0), kernel.support());
        let cells = CellList::build(grid, &x);
        let field = |p: DVec2| 2.0 * p.x - 3.0 * p.y + 1.0;
        let at = DVec2::new(2.03, 1.97);
        let s = kernel_sums(&cells, &x, &kernel, at, |j| Some((dx * dx, [field(x[j])])));
        assert!((s.phi - 1.0).abs() < 0.01, "{s:?}");
        // Shepard's normalisation reproduces a linear field exactly where the lattice is
        // symmetric about the point, and to a small part of dx |grad| elsewhere
        let [v] = s.values().unwrap();
        assert!((v - field(at)).abs() < 0.02 * dx * 13f64.sqrt(), "{v}");
        let mid = DVec2::new(2.0, 2.0);
        let [v] = kernel_sums(&cells, &x, &kernel, mid, |j| Some((dx * dx, [field(x[j])])))
            .values()
            .unwrap();
        assert!((v - field(mid)).abs() < 1e-12, "{v}");
        // on the lattice's edge phi is about 1/2; one support beyond it is 0
        let edge = kernel_sums(&cells, &x, &kernel, DVec2::new(2.0, 4.0), |_| {
            Some((dx * dx, []))
        });
        assert!((edge.phi - 0.5).abs() < 0.05, "{edge:?}");
        let out = kernel_sums(
            &cells,
            &x,
            &kernel,
            DVec2::new(2.0, 4.0 + kernel.support()),
            |_| Some((dx * dx, [])),
        );
        assert_eq!(out.phi, 0.0);
        assert!(out.values().is_none());
        let lone = [DVec2::new(1.0, 1.0)];
        let cells = CellList::build(grid, &lone);
        let s = kernel_sums(&cells, &lone, &kernel, lone[0], |_| Some((dx * dx, [])));
        assert!(s.phi > 0.3 && !s.in_liquid(), "{s:?}");
    }
}

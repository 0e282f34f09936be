//! Neighbour search: a cell-linked list on a uniform grid of cells of the kernel support
//! size, rebuilt at every force evaluation, and per-particle neighbour lists with the
//! kernel gradient factor stored once for the passes of one evaluation.
//!
//! Everything here is deterministic: the cell list is a stable counting sort and each
//! particle's neighbours are visited in a fixed cell order, whatever the thread count.

use crate::kernel::Wendland;
use glam::DVec2;
use rayon::prelude::*;

/// A uniform grid of square cells covering a rectangle.
#[derive(Clone, Copy, Debug)]
pub struct CellGrid {
    pub origin: DVec2,
    pub cell: f64,
    pub nx: usize,
    pub ny: usize,
}

impl CellGrid {
    /// A grid of cells of side `cell` covering [min, max], with one spare cell each side.
    pub fn covering(min: DVec2, max: DVec2, cell: f64) -> Self {
        let origin = min - DVec2::splat(cell);
        let span = max - origin + DVec2::splat(cell);
        CellGrid {
            origin,
            cell,
            nx: ((span.x / cell).ceil() as usize).max(1),
            ny: ((span.y / cell).ceil() as usize).max(1),
        }
    }

    pub fn n_cells(&self) -> usize {
        self.nx * self.ny
    }

    /// Cell coordinates of a point, clamped to the grid (a point outside lands in an edge cell).
    #[inline]
    pub fn cell_of(&self, x: DVec2) -> (usize, usize) {
        let c = (x - self.origin) / self.cell;
        let cx = (c.x.max(0.0) as usize).min(self.nx - 1);
        let cy = (c.y.max(0.0) as usize).min(self.ny - 1);
        (cx, cy)
    }

    #[inline]
    pub fn index(&self, cx: usize, cy: usize) -> usize {
        cy * self.nx + cx
    }

    /// Whether a point lies inside the grid's rectangle.
    pub fn contains(&self, x: DVec2) -> bool {
        let c = (x - self.origin) / self.cell;
        c.x >= 0.0 && c.y >= 0.0 && c.x < self.nx as f64 && c.y < self.ny as f64
    }
}

/// Particles binned by cell: `sorted[start[c]..start[c+1]]` are the particles in cell c.
#[derive(Clone, Debug)]
pub struct CellList {
    pub grid: CellGrid,
    pub start: Vec<u32>,
    pub sorted: Vec<u32>,
    cell_of_particle: Vec<u32>,
}

impl CellList {
    /// Bin the particles (a stable counting sort by cell index).
    pub fn build(grid: CellGrid, x: &[DVec2]) -> Self {
        let n_cells = grid.n_cells();
        let cell_of_particle: Vec<u32> = x
            .par_iter()
            .map(|&p| {
                let (cx, cy) = grid.cell_of(p);
                grid.index(cx, cy) as u32
            })
            .collect();
        let mut start = vec![0u32; n_cells + 1];
        for &c in &cell_of_particle {
            start[c as usize + 1] += 1;
        }
        for c in 0..n_cells {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut sorted = vec![0u32; x.len()];
        for (i, &c) in cell_of_particle.iter().enumerate() {
            sorted[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
        CellList {
            grid,
            start,
            sorted,
            cell_of_particle,
        }
    }

    /// The particles of one cell.
    #[inline]
    pub fn cell(&self, c: usize) -> &[u32] {
        &self.sorted[self.start[c] as usize..self.start[c + 1] as usize]
    }

    /// Visit every particle j within `radius` of point `x` (radius <= cell size), in a
    /// fixed order; `f(j, x_j - x, r^2)`.
    #[inline]
    pub fn for_each_near(
        &self,
        positions: &[DVec2],
        x: DVec2,
        radius: f64,
        mut f: impl FnMut(usize, DVec2, f64),
    ) {
        let (cx, cy) = self.grid.cell_of(x);
        let r2max = radius * radius;
        for ny in cy.saturating_sub(1)..=(cy + 1).min(self.grid.ny - 1) {
            for nx in cx.saturating_sub(1)..=(cx + 1).min(self.grid.nx - 1) {
                for &j in self.cell(self.grid.index(nx, ny)) {
                    let d = positions[j as usize] - x;
                    let r2 = d.length_squared();
                    if r2 < r2max {
                        f(j as usize, d, r2);
                    }
                }
            }
        }
    }

    /// The cell-sorted order of particles, for reordering the particle arrays.
    pub fn order(&self) -> &[u32] {
        &self.sorted
    }

    /// Cell index of particle i.
    pub fn cell_index(&self, i: usize) -> usize {
        self.cell_of_particle[i] as usize
    }
}

/// Neighbours j != i within the kernel support of every particle i, with the kernel
/// gradient factor F_ij = (dW/dr)/r so that grad_i W_ij = F_ij (x_i - x_j).
/// Fixed stride per particle: entries `i*stride .. i*stride + count[i]`.
#[derive(Clone, Debug, Default)]
pub struct NeighbourList {
    pub stride: usize,
    pub count: Vec<u32>,
    pub j: Vec<u32>,
    pub f: Vec<f64>,
}

/// One neighbour of particle i as seen from i.
#[derive(Clone, Copy, Debug)]
pub struct Neighbour {
    pub j: usize,
    /// (dW/dr)/r; grad_i W_ij = -f * dx.
    pub f: f64,
}

impl NeighbourList {
    /// Rebuild for the given positions, growing the stride if a particle has more
    /// neighbours than fit.
    pub fn rebuild(&mut self, cells: &CellList, x: &[DVec2], kernel: &Wendland) {
        if self.stride == 0 {
            self.stride = 40;
        }
        loop {
            let n = x.len();
            self.count.resize(n, 0);
            self.j.resize(n * self.stride, 0);
            self.f.resize(n * self.stride, 0.0);
            let stride = self.stride;
            let support = kernel.support();
            let max_count = self
                .j
                .par_chunks_mut(stride)
                .zip(self.f.par_chunks_mut(stride))
                .zip(self.count.par_iter_mut())
                .enumerate()
                .map(|(i, ((js, fs), count))| {
                    let mut k = 0usize;
                    let xi = x[i];
                    cells.for_each_near(x, xi, support, |j, _d, r2| {
                        if j != i {
                            if k < stride {
                                js[k] = j as u32;
                                fs[k] = kernel.dwdr_over_r(r2.sqrt());
                            }
                            k += 1;
                        }
                    });
                    *count = k.min(stride) as u32;
                    k
                })
                .max()
                .unwrap_or(0);
            if max_count <= stride {
                return;
            }
            self.stride = max_count + max_count / 4 + 1;
        }
    }

    /// The neighbours of particle i.
    #[inline]
    pub fn of(&self, i: usize) -> impl Iterator<Item = Neighbour> + '_ {
        let s = i * self.stride;
        let n = self.count[i] as usize;
        self.j[s..s + n]
            .iter()
            .zip(&self.f[s..s + n])
            .map(|(&j, &f)| Neighbour { j: j as usize, f })
    }

    pub fn total_pairs(&self) -> usize {
        self.count.iter().map(|&c| c as usize).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lattice(n: usize, dx: f64) -> Vec<DVec2> {
        let mut x = Vec::new();
        for iy in 0..n {
            for ix in 0..n {
                // a slight deterministic jitter so distances are not all equal
                let jx = ((ix * 7 + iy * 13) % 11) as f64 / 11.0 - 0.5;
                x.push(DVec2::new((ix as f64 + 0.1 * jx) * dx, iy as f64 * dx));
            }
        }
        x
    }

    #[test]
    fn neighbour_lists_match_brute_force() {
        let dx = 0.1;
        let x = lattice(20, dx);
        let k = Wendland::new(1.2 * dx);
        let grid = CellGrid::covering(DVec2::ZERO, DVec2::splat(2.0), k.support());
        let cells = CellList::build(grid, &x);
        let mut nl = NeighbourList {
            stride: 4, // deliberately too small: must grow
            ..Default::default()
        };
        nl.rebuild(&cells, &x, &k);
        for i in 0..x.len() {
            let mut got: Vec<usize> = nl.of(i).map(|n| n.j).collect();
            got.sort();
            let want: Vec<usize> = (0..x.len())
                .filter(|&j| j != i && (x[j] - x[i]).length() < k.support())
                .collect();
            assert_eq!(got, want, "particle {i}");
        }
    }

    #[test]
    fn cell_list_is_a_stable_sort() {
        let x = lattice(10, 0.3);
        let grid = CellGrid::covering(DVec2::ZERO, DVec2::splat(3.0), 0.72);
        let cells = CellList::build(grid, &x);
        let mut seen = vec![false; x.len()];
        for c in 0..grid.n_cells() {
            let members = cells.cell(c);
            assert!(members.windows(2).all(|w| w[0] < w[1]));
            for &j in members {
                assert_eq!(cells.cell_index(j as usize), c);
                seen[j as usize] = true;
            }
        }
        assert!(seen.iter().all(|&s| s));
    }
}

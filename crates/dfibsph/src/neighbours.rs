//! Neighbour search: a cell-linked list on a uniform grid of cells of the kernel support
//! size, rebuilt at every force evaluation, and per-particle neighbour lists with the
//! kernel gradient factor stored once for the passes of one evaluation.
//!
//! Everything here is deterministic: the cell list is a stable counting sort and each
//! particle's neighbours are visited in a fixed cell order, whatever the thread count.

use crate::kernel::Wendland;
use glam::DVec2;
use rayon::prelude::*;

/// A uniform grid of cells covering a rectangle, optionally periodic along x and/or y.
#[derive(Clone, Copy, Debug)]
pub struct CellGrid {
    pub origin: DVec2,
    pub cell: DVec2,
    pub nx: usize,
    pub ny: usize,
    /// Period along each axis (0: not periodic).
    pub period: DVec2,
}

impl CellGrid {
    /// A grid of cells of side `cell` covering [min, max], with one spare cell each side.
    pub fn covering(min: DVec2, max: DVec2, cell: f64) -> Self {
        Self::with_period(min, max, cell, DVec2::ZERO)
    }

    /// As `covering`, but an axis with a positive period spans exactly [0, period) with
    /// at least 3 cells of at least `cell` (callers check the period is long enough).
    pub fn with_period(min: DVec2, max: DVec2, cell: f64, period: DVec2) -> Self {
        let axis = |lo: f64, hi: f64, per: f64| -> (f64, f64, usize) {
            if per > 0.0 {
                let n = ((per / cell).floor() as usize).max(3);
                (0.0, per / n as f64, n)
            } else {
                let o = lo - cell;
                (o, cell, (((hi - o + cell) / cell).ceil() as usize).max(1))
            }
        };
        let (ox, cx, nx) = axis(min.x, max.x, period.x);
        let (oy, cy, ny) = axis(min.y, max.y, period.y);
        CellGrid {
            origin: DVec2::new(ox, oy),
            cell: DVec2::new(cx, cy),
            nx,
            ny,
            period,
        }
    }

    pub fn n_cells(&self) -> usize {
        self.nx * self.ny
    }

    /// Cell coordinates of a point: wrapped on a periodic axis, clamped to the grid
    /// otherwise (a point outside lands in an edge cell).
    #[inline]
    pub fn cell_of(&self, x: DVec2) -> (usize, usize) {
        let axis = |v: f64, o: f64, c: f64, n: usize, per: f64| -> usize {
            let v = if per > 0.0 { v.rem_euclid(per) } else { v };
            (((v - o) / c).max(0.0) as usize).min(n - 1)
        };
        (
            axis(x.x, self.origin.x, self.cell.x, self.nx, self.period.x),
            axis(x.y, self.origin.y, self.cell.y, self.ny, self.period.y),
        )
    }

    #[inline]
    pub fn index(&self, cx: usize, cy: usize) -> usize {
        cy * self.nx + cx
    }

    /// The cells next to c along one axis (c itself included), in increasing order
    /// of offset: wrapped if periodic, clipped at the edges otherwise.
    #[inline]
    pub(crate) fn adjacent(c: usize, n: usize, periodic: bool) -> ([usize; 3], usize) {
        if periodic {
            ([(c + n - 1) % n, c, (c + 1) % n], 3)
        } else if c == 0 {
            ([0, (1).min(n - 1), 0], n.min(2))
        } else if c + 1 >= n {
            ([c - 1, c, 0], 2)
        } else {
            ([c - 1, c, c + 1], 3)
        }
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
        let g = &self.grid;
        let (cx, cy) = g.cell_of(x);
        let r2max = radius * radius;
        let (ys, ny) = CellGrid::adjacent(cy, g.ny, g.period.y > 0.0);
        let (xs, nx) = CellGrid::adjacent(cx, g.nx, g.period.x > 0.0);
        let periodic = g.period != DVec2::ZERO;
        for &yy in &ys[..ny] {
            for &xx in &xs[..nx] {
                for &j in self.cell(g.index(xx, yy)) {
                    let mut d = positions[j as usize] - x;
                    if periodic {
                        d = crate::equations::minimum_image(d, g.period);
                    }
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
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // index loops read like the equations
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
    fn periodic_neighbours_wrap_around() {
        let dx = 0.1;
        let x = lattice(20, dx); // spans [0, 2) in x (jittered) and [0, 1.9] in y
        let k = Wendland::new(1.2 * dx);
        let period = DVec2::new(2.0, 0.0);
        let grid = CellGrid::with_period(DVec2::ZERO, DVec2::splat(2.0), k.support(), period);
        let cells = CellList::build(grid, &x);
        let mut nl = NeighbourList::default();
        nl.rebuild(&cells, &x, &k);
        for i in 0..x.len() {
            let mut got: Vec<usize> = nl.of(i).map(|n| n.j).collect();
            got.sort();
            let want: Vec<usize> = (0..x.len())
                .filter(|&j| {
                    let d = crate::equations::minimum_image(x[j] - x[i], period);
                    j != i && d.length() < k.support()
                })
                .collect();
            assert_eq!(got, want, "particle {i}");
        }
        // a particle on the left edge sees particles on the right edge
        let left = (0..x.len())
            .find(|&i| x[i].x < 0.05 && x[i].y > 0.5)
            .unwrap();
        assert!(nl.of(left).any(|n| x[n.j].x > 1.8));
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

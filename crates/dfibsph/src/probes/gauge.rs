//! Wave gauges: the free-surface elevation above the still-water level at a given x,
//! from the SPH-interpolated fluid fraction phi(x, y) = sum_j V_j W(|x - x_j|) along the
//! vertical: the highest point where phi >= [`IN_LIQUID`] (`interpolate`;
//! docs/method-notes.md, "Free-surface elevation"). A lone splashed particle gives
//! phi <= V W(0) ~ 0.39 (h = 1.2 dx), so it is not taken for the surface.

use crate::equations::{minimum_image, Fields};
use crate::kernel::Wendland;
use crate::neighbours::{CellGrid, CellList};
use crate::particles::Kind;
use glam::DVec2;

use super::interpolate::kernel_sums;
pub use super::interpolate::IN_LIQUID;

/// Height of the free surface at `x`, or None where no liquid lies under it.
pub fn surface_height(
    fields: &Fields,
    cells: &CellList,
    kernel: &Wendland,
    x: f64,
    dx: f64,
) -> Option<f64> {
    let support = kernel.support();
    let grid = cells.grid;
    let (cx0, _) = grid.cell_of(DVec2::new(x, 0.0));
    let (xs, nxs) = CellGrid::adjacent(cx0, grid.nx, grid.period.x > 0.0);
    // heights of the liquid particles within one support of the vertical line
    let mut column: Vec<f64> = Vec::new();
    for cy in 0..grid.ny {
        for &cx in &xs[..nxs] {
            for &j in cells.cell(grid.index(cx, cy)) {
                let j = j as usize;
                if fields.kind[j] == Kind::Wall {
                    continue;
                }
                let p = fields.x[j];
                let d = minimum_image(DVec2::new(p.x - x, 0.0), fields.period).x;
                if d.abs() < support {
                    column.push(p.y);
                }
            }
        }
    }
    if column.is_empty() {
        return None;
    }
    column.sort_by(|a, b| b.total_cmp(a));
    let phi = |y: f64| -> f64 {
        kernel_sums::<0>(cells, fields.x, kernel, DVec2::new(x, y), |j| {
            (fields.kind[j] != Kind::Wall).then(|| (fields.volume(j), []))
        })
        .phi
    };
    // march down from above the highest particle; jump over empty gaps
    let step = 0.1 * dx;
    let mut y = column[0] + support;
    let bottom = column[column.len() - 1] - support;
    let mut prev = (y, phi(y));
    let mut next_particle = 0;
    while y > bottom {
        y -= step;
        while next_particle < column.len() && column[next_particle] > y + support {
            next_particle += 1;
        }
        if next_particle < column.len() && column[next_particle] < y - support {
            // nothing within one support of y: skip down to the next particle's reach
            y = column[next_particle] + support;
            prev = (y, phi(y));
            continue;
        }
        let f = phi(y);
        if f >= IN_LIQUID {
            // linear interpolation between the last two samples
            let (y0, f0) = prev;
            let s = if (f - f0).abs() > 0.0 {
                (IN_LIQUID - f0) / (f - f0)
            } else {
                1.0
            };
            return Some(y0 + s * (y - y0));
        }
        prev = (y, f);
    }
    None
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // index loops read like the equations
mod tests {
    use super::*;

    fn column_of_water(
        depth: f64,
        dx: f64,
        surface: impl Fn(f64) -> f64,
    ) -> (Vec<DVec2>, Vec<Kind>) {
        let mut x = Vec::new();
        let n = (4.0 / dx) as usize;
        for i in 0..n {
            let px = (i as f64 + 0.5) * dx;
            let top = depth + surface(px);
            let mut j = 0;
            while (j as f64 + 0.5) * dx < top {
                x.push(DVec2::new(px, (j as f64 + 0.5) * dx));
                j += 1;
            }
        }
        let kind = vec![Kind::Fluid; x.len()];
        (x, kind)
    }

    fn measure(x: &[DVec2], kind: &[Kind], dx: f64, at: f64) -> Option<f64> {
        let n = x.len();
        let (v, rho, p, m) = (
            vec![DVec2::ZERO; n],
            vec![1.0; n],
            vec![0.0; n],
            vec![dx * dx; n],
        );
        let f = Fields {
            x,
            v: &v,
            rho: &rho,
            p: &p,
            mass: &m,
            kind,
            near_body: &[],
            period: DVec2::ZERO,
        };
        let k = Wendland::new(1.2 * dx);
        let grid = CellGrid::covering(DVec2::ZERO, DVec2::new(4.0, 4.0), k.support());
        let cells = CellList::build(grid, x);
        surface_height(&f, &cells, &k, at, dx)
    }

    #[test]
    fn still_tank_surface_within_a_quarter_spacing() {
        let dx = 0.04;
        let (x, kind) = column_of_water(2.0, dx, |_| 0.0);
        for at in [1.0, 2.02, 3.3] {
            let y = measure(&x, &kind, dx, at).unwrap();
            assert!((y - 2.0).abs() < 0.25 * dx, "at {at}: {y}");
        }
    }

    #[test]
    fn sloped_surface_is_followed() {
        let dx = 0.02;
        // a linear surface: depth 2 + 0.1 (x - 2)
        let (x, kind) = column_of_water(2.0, dx, |px| 0.1 * (px - 2.0));
        for at in [1.0, 2.0, 3.0] {
            let y = measure(&x, &kind, dx, at).unwrap();
            let want = 2.0 + 0.1 * (at - 2.0);
            assert!((y - want).abs() < 0.5 * dx, "at {at}: {y} vs {want}");
        }
    }

    #[test]
    fn lone_splash_particle_is_not_the_surface() {
        let dx = 0.04;
        let (mut x, mut kind) = column_of_water(2.0, dx, |_| 0.0);
        x.push(DVec2::new(2.0, 3.0));
        kind.push(Kind::Fluid);
        let y = measure(&x, &kind, dx, 2.0).unwrap();
        assert!((y - 2.0).abs() < 0.25 * dx, "{y}");
    }

    #[test]
    fn sinusoidal_surface_is_followed() {
        // a known surface: depth 2 + 0.15 sin(2 pi x / 2), a wavelength of 50 spacings
        let dx = 0.04;
        let shape = |px: f64| 0.15 * (std::f64::consts::PI * px).sin();
        let (x, kind) = column_of_water(2.0, dx, shape);
        for at in [0.5, 1.0, 1.5, 2.25, 3.1] {
            let y = measure(&x, &kind, dx, at).unwrap();
            let want = 2.0 + shape(at);
            assert!((y - want).abs() < 0.5 * dx, "at {at}: {y} vs {want}");
        }
    }
}

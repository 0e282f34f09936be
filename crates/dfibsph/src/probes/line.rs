//! Line probes: u, v and p interpolated along a vertical line in the fixed frame, by the
//! Shepard-normalised SPH interpolation of `interpolate` over fluid and body particles
//! (walls excluded).

use super::interpolate::kernel_sums;
use crate::equations::Fields;
use crate::kernel::Wendland;
use crate::neighbours::CellList;
use crate::particles::Kind;
use glam::DVec2;

/// Interpolated velocity and pressure at a point; None where no liquid is near.
pub fn interpolate(
    fields: &Fields,
    cells: &CellList,
    kernel: &Wendland,
    at: DVec2,
) -> Option<(DVec2, f64)> {
    let sums = kernel_sums(cells, fields.x, kernel, at, |j| {
        let v = fields.v[j];
        (fields.kind[j] != Kind::Wall).then(|| (fields.volume(j), [v.x, v.y, fields.p[j]]))
    });
    sums.values().map(|[u, v, p]| (DVec2::new(u, v), p))
}

/// Equally spaced points on the line from (x, y0) to (x, y1).
pub fn points(x: f64, y: [f64; 2], n: usize) -> Vec<DVec2> {
    (0..n)
        .map(|k| DVec2::new(x, y[0] + (y[1] - y[0]) * k as f64 / (n - 1) as f64))
        .collect()
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // index loops read like the equations
mod tests {
    use super::*;
    use crate::neighbours::CellGrid;

    #[test]
    fn linear_field_is_reproduced_in_the_interior() {
        let dx = 0.05;
        let mut x = Vec::new();
        for j in 0..40 {
            for i in 0..40 {
                x.push(DVec2::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx));
            }
        }
        let n = x.len();
        let v: Vec<DVec2> = x.iter().map(|p| DVec2::new(1.0 + p.y, -p.x)).collect();
        let p: Vec<f64> = x.iter().map(|q| 3.0 * q.y).collect();
        let (rho, m, kind) = (vec![1.0; n], vec![dx * dx; n], vec![Kind::Fluid; n]);
        let f = Fields {
            x: &x,
            v: &v,
            rho: &rho,
            p: &p,
            mass: &m,
            kind: &kind,
            near_body: &[],
            period: DVec2::ZERO,
        };
        let k = Wendland::new(1.2 * dx);
        let cells = CellList::build(
            CellGrid::covering(DVec2::ZERO, DVec2::splat(2.0), k.support()),
            &x,
        );
        for at in points(1.0, [0.5, 1.5], 11) {
            let (u, pr) = interpolate(&f, &cells, &k, at).unwrap();
            assert!((u - DVec2::new(1.0 + at.y, -at.x)).length() < 1e-3, "{u}");
            assert!((pr - 3.0 * at.y).abs() < 1e-3);
        }
        assert!(interpolate(&f, &cells, &k, DVec2::new(1.0, 3.0)).is_none());
    }
}

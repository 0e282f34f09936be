//! The surge front of a collapsing liquid column (a dam break): the leading edge of the
//! liquid on the floor, as Martin & Moyce (1952) measured it. It is taken as the
//! foremost liquid particle's centre plus half a spacing (the edge of the area the
//! particle stands for): the column's initial edge at x = a is then a.

use crate::particles::Kind;
use glam::DVec2;

/// The largest x of the liquid in +x: the foremost fluid particle plus dx/2; None without
/// fluid particles.
pub fn leading_edge(x: &[DVec2], kind: &[Kind], dx: f64) -> Option<f64> {
    x.iter()
        .zip(kind)
        .filter(|(_, k)| **k == Kind::Fluid)
        .map(|(p, _)| p.x)
        .max_by(f64::total_cmp)
        .map(|front| front + 0.5 * dx)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_edge_of_a_block_of_liquid_is_its_side() {
        let dx = 0.02;
        let mut x = Vec::new();
        let mut kind = Vec::new();
        for i in 0..50 {
            for j in 0..100 {
                x.push(DVec2::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx));
                kind.push(Kind::Fluid);
            }
        }
        // a wall particle further out does not count
        x.push(DVec2::new(3.0, 0.0));
        kind.push(Kind::Wall);
        let edge = leading_edge(&x, &kind, dx).unwrap();
        assert!((edge - 1.0).abs() < 1e-12, "{edge}");
        assert_eq!(leading_edge(&x[5000..], &kind[5000..], dx), None);
    }
}

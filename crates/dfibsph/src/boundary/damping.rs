//! Damping layers (Mayer et al. 1998, with the decay function of Fuhrman et al. 2006):
//! in a layer of width L_z in front of a vertical end wall, after every time step
//!   u <- Gamma(s) u,   Gamma(s) = 1 - (exp(s^3.5) - 1) / (exp(1) - 1),
//! with s = 0 at the layer's inner edge and s = 1 at the wall (far-field velocity zero).
//! In a periodic cell the same layers, on both sides of each periodic seam, hold the far
//! field at rest and absorb the sound waves a closed periodic cell would keep.

use crate::particles::{Kind, Particles};
use rayon::prelude::*;

/// A damping layer between `inner` (s = 0) and `wall` (s = 1) along the coordinate
/// `axis` (0: x, 1: y); `wall` may be on either side of `inner`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct DampingLayer {
    pub axis: usize,
    pub inner: f64,
    pub wall: f64,
}

/// Gamma(s) of Fuhrman et al. (2006); 1 for s <= 0, 0 for s >= 1.
#[inline]
pub fn decay(s: f64) -> f64 {
    let s = s.clamp(0.0, 1.0);
    1.0 - ((s.powf(3.5)).exp() - 1.0) / (std::f64::consts::E - 1.0)
}

impl DampingLayer {
    /// The two layers of width `width` at the ends [0, length] of `axis`.
    pub fn pair(axis: usize, length: f64, width: f64) -> [DampingLayer; 2] {
        [
            DampingLayer {
                axis,
                inner: width,
                wall: 0.0,
            },
            DampingLayer {
                axis,
                inner: length - width,
                wall: length,
            },
        ]
    }

    /// s for a coordinate along the layer's axis (negative outside the layer on the
    /// fluid side).
    #[inline]
    pub fn s(&self, x: f64) -> f64 {
        (x - self.inner) / (self.wall - self.inner)
    }
}

/// Apply every layer to the fluid particles.
pub fn apply_damping(particles: &mut Particles, layers: &[DampingLayer]) {
    if layers.is_empty() {
        return;
    }
    let (x, kind) = (&particles.x, &particles.kind);
    particles.v.par_iter_mut().enumerate().for_each(|(i, v)| {
        if kind[i] != Kind::Fluid {
            return;
        }
        for l in layers {
            let s = l.s(x[i][l.axis]);
            if s > 0.0 {
                *v *= decay(s);
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decay_runs_from_one_to_zero_smoothly() {
        assert_eq!(decay(0.0), 1.0);
        assert!(decay(1.0).abs() < 1e-15);
        assert_eq!(decay(-0.5), 1.0);
        let mut last = 1.0;
        for k in 1..=100 {
            let g = decay(k as f64 / 100.0);
            assert!(g < last);
            last = g;
        }
        // slow start: 1 - Gamma ~ s^3.5/(e-1) near the inner edge
        assert!((1.0 - decay(0.1) - 0.1f64.powf(3.5) / (std::f64::consts::E - 1.0)).abs() < 1e-6);
    }

    #[test]
    fn layer_orientation_either_side() {
        let right = DampingLayer {
            axis: 0,
            inner: 8.0,
            wall: 10.0,
        };
        let left = DampingLayer {
            axis: 0,
            inner: 2.0,
            wall: 0.0,
        };
        assert!((right.s(9.0) - 0.5).abs() < 1e-15);
        assert!((left.s(1.0) - 0.5).abs() < 1e-15);
        assert!(right.s(5.0) < 0.0 && left.s(5.0) < 0.0);
    }

    #[test]
    fn pair_frames_both_ends_of_its_axis() {
        let [low, high] = DampingLayer::pair(1, 9.0, 1.5);
        assert_eq!(low.axis, 1);
        assert!((low.s(0.75) - 0.5).abs() < 1e-15 && (high.s(8.25) - 0.5).abs() < 1e-15);
        assert!(low.s(4.5) < 0.0 && high.s(4.5) < 0.0);
        // a y layer leaves a particle alone whatever its x
        let mut p = Particles::default();
        p.push(
            Kind::Fluid,
            glam::DVec2::new(0.1, 4.5),
            glam::DVec2::ONE,
            1.0,
            1.0,
        );
        p.push(
            Kind::Fluid,
            glam::DVec2::new(4.5, 8.9),
            glam::DVec2::ONE,
            1.0,
            1.0,
        );
        apply_damping(&mut p, &[low, high]);
        assert_eq!(p.v[0], glam::DVec2::ONE);
        assert_eq!(p.v[1], glam::DVec2::ONE * decay(high.s(8.9)));
        assert!(p.v[1].x < 0.5);
    }
}

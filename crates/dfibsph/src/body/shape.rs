//! Body shapes. A shape gives the volume-of-solid function (paper Eq. 10) and the
//! body-fitted particles that fill it; a new shape needs no change to the solver.

use glam::DVec2;
use std::f64::consts::PI;

/// A body-fitted particle: position relative to the body's reference point, and the
/// area (volume in 2D) it represents.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FillParticle {
    pub offset: DVec2,
    pub area: f64,
}

/// A body outline as plain data, for the loops over particles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Outline {
    Circle { radius: f64 },
}

/// Relative tolerance on the outline, so particles placed on it count as inside.
const OUTLINE_TOL: f64 = 1e-9;

impl Outline {
    /// Volume of solid (paper Eq. 10) of a point relative to the reference point:
    /// 1 inside the outline, 0 outside.
    #[inline]
    pub fn volume_of_solid(&self, local: DVec2) -> f64 {
        match *self {
            Outline::Circle { radius } => {
                let r = radius * (1.0 + OUTLINE_TOL);
                if local.length_squared() <= r * r {
                    1.0
                } else {
                    0.0
                }
            }
        }
    }

    /// Signed distance to the outline (negative inside).
    #[inline]
    pub fn signed_distance(&self, local: DVec2) -> f64 {
        match *self {
            Outline::Circle { radius } => local.length() - radius,
        }
    }

    /// Unit outward normal of the outline at the point nearest `local`.
    #[inline]
    pub fn outward_normal(&self, local: DVec2) -> DVec2 {
        match *self {
            // the centre has no nearest outline point; any direction will do there
            Outline::Circle { .. } => local.try_normalize().unwrap_or(DVec2::X),
        }
    }

    /// Curvature of the outline at the point nearest `local`.
    #[inline]
    pub fn curvature(&self, _local: DVec2) -> f64 {
        match *self {
            Outline::Circle { radius } => 1.0 / radius,
        }
    }

    /// Radius of the smallest circle about the reference point that holds the shape.
    #[inline]
    pub fn bounding_radius(&self) -> f64 {
        match *self {
            Outline::Circle { radius } => radius,
        }
    }
}

pub trait Shape: Send + Sync + std::fmt::Debug {
    /// The outline as plain data, for the loops over particles.
    fn plain(&self) -> Outline;
    /// Volume of solid eta in [0, 1] at a point relative to the reference point.
    fn volume_of_solid(&self, local: DVec2) -> f64 {
        self.plain().volume_of_solid(local)
    }
    /// Signed distance from a point relative to the reference point to the outline:
    /// negative inside, positive outside.
    fn signed_distance(&self, local: DVec2) -> f64 {
        self.plain().signed_distance(local)
    }
    /// Unit outward normal of the outline at the point nearest to `local`.
    fn outward_normal(&self, local: DVec2) -> DVec2 {
        self.plain().outward_normal(local)
    }
    /// Curvature of the outline at the point nearest to `local` (1/R for a circle of
    /// radius R; positive where the body is convex).
    fn curvature(&self, local: DVec2) -> f64 {
        self.plain().curvature(local)
    }
    /// Area of the shape.
    fn area(&self) -> f64;
    /// Radius of a circle about the reference point that contains the shape.
    fn bounding_radius(&self) -> f64;
    /// Reference length for force coefficients (the diameter for a circle).
    fn reference_length(&self) -> f64;
    /// Particles filling the shape at spacing `dx`. `outline_offset` is the distance,
    /// in units of dx, of the outermost particle layer inside the outline: 0 puts
    /// particles on the outline (the paper's wording), 0.5 makes the particles' areas
    /// tile the shape exactly, so the forced particle set has the body's true area.
    fn fill(&self, dx: f64, outline_offset: f64) -> Vec<FillParticle>;
    /// Points on the outline, for plots.
    fn outline(&self, n: usize) -> Vec<DVec2>;
}

/// A circle of radius `radius` centred on the reference point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Circle {
    pub radius: f64,
}

impl Shape for Circle {
    fn plain(&self) -> Outline {
        Outline::Circle {
            radius: self.radius,
        }
    }

    fn area(&self) -> f64 {
        PI * self.radius * self.radius
    }

    fn bounding_radius(&self) -> f64 {
        self.radius
    }

    fn reference_length(&self) -> f64 {
        2.0 * self.radius
    }

    /// Concentric rings of spacing dx. Ring k sits at r_k = R - (offset + k) dx with
    /// round(2 pi r_k / dx) particles; each particle carries an equal share of the ring's
    /// annulus [r_k - dx/2, r_k + dx/2] (clipped to [0, R]). A centre particle takes
    /// the disc left inside the last ring.
    fn fill(&self, dx: f64, outline_offset: f64) -> Vec<FillParticle> {
        let big_r = self.radius;
        let mut out = Vec::new();
        let mut k = 0;
        loop {
            let r = big_r - (outline_offset + k as f64) * dx;
            if r < 0.5 * dx {
                break;
            }
            let outer = (r + 0.5 * dx).min(big_r);
            let inner = r - 0.5 * dx;
            let n = ((2.0 * PI * r / dx).round() as usize).max(3);
            let area = PI * (outer * outer - inner * inner) / n as f64;
            // stagger alternate rings by half a spacing
            let phase = if k % 2 == 0 { 0.0 } else { 0.5 };
            for m in 0..n {
                let th = 2.0 * PI * (m as f64 + phase) / n as f64;
                out.push(FillParticle {
                    offset: r * DVec2::new(th.cos(), th.sin()),
                    area,
                });
            }
            k += 1;
        }
        let last_inner = big_r - (outline_offset + k as f64 - 0.5) * dx;
        let core = if k == 0 { big_r } else { last_inner };
        if core > 0.25 * dx {
            out.push(FillParticle {
                offset: DVec2::ZERO,
                area: PI * core * core,
            });
        }
        out
    }

    fn outline(&self, n: usize) -> Vec<DVec2> {
        (0..n)
            .map(|m| {
                let th = 2.0 * PI * m as f64 / n as f64;
                self.radius * DVec2::new(th.cos(), th.sin())
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn volume_of_solid_is_one_inside_zero_outside() {
        let c = Circle { radius: 0.5 };
        assert_eq!(c.volume_of_solid(DVec2::new(0.3, 0.3)), 1.0);
        assert_eq!(c.volume_of_solid(DVec2::new(0.5, 0.0)), 1.0);
        assert_eq!(c.volume_of_solid(DVec2::new(0.36, 0.36)), 0.0);
    }

    /// The outward normal is the gradient of the signed distance (central differences),
    /// inside and outside the outline.
    #[test]
    fn outward_normal_is_the_gradient_of_the_signed_distance() {
        let c = Circle { radius: 0.5 };
        let e = 1e-6;
        for p in [
            DVec2::new(0.3, -0.1),
            DVec2::new(-0.7, 0.4),
            DVec2::new(0.0, 0.45),
        ] {
            let g = DVec2::new(
                c.signed_distance(p + DVec2::X * e) - c.signed_distance(p - DVec2::X * e),
                c.signed_distance(p + DVec2::Y * e) - c.signed_distance(p - DVec2::Y * e),
            ) / (2.0 * e);
            assert!((g - c.outward_normal(p)).length() < 1e-8, "{p}: {g}");
        }
        assert_eq!(c.curvature(DVec2::new(0.1, 0.2)), 2.0);
    }

    #[test]
    fn fill_tiles_the_area_with_half_spacing_offset() {
        let c = Circle { radius: 0.5 };
        for dx in [0.05, 0.04, 0.025] {
            let parts = c.fill(dx, 0.5);
            let area: f64 = parts.iter().map(|p| p.area).sum();
            // every particle inside the outline, total area within a small core gap
            assert!(parts.iter().all(|p| c.volume_of_solid(p.offset) == 1.0));
            assert!((area - c.area()).abs() < 0.2 * dx * dx, "dx {dx}: {area}");
            // particle areas close to dx^2
            for p in &parts[..parts.len() - 1] {
                assert!(
                    (p.area / (dx * dx) - 1.0).abs() < 0.25,
                    "{}",
                    p.area / (dx * dx)
                );
            }
        }
    }

    #[test]
    fn fill_on_outline_puts_first_ring_on_the_circle() {
        let c = Circle { radius: 0.5 };
        let parts = c.fill(0.05, 0.0);
        let rmax = parts.iter().map(|p| p.offset.length()).fold(0.0, f64::max);
        assert!((rmax - 0.5).abs() < 1e-12);
        assert!(parts.iter().all(|p| c.volume_of_solid(p.offset) == 1.0));
    }
}

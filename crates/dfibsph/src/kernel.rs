//! Wendland C2 ("quintic Wendland") kernel in 2D, support radius 2h (docs/method-notes.md, "Kernel";
//! the paper's W_ij in Eqs. 5-8).
//!
//!   W(q)  = a_d (1 - q/2)^4 (1 + 2q),        a_d = 7 / (4 pi h^2),  q = r/h <= 2
//!   dW/dr = a_d / h * (-5 q) (1 - q/2)^3

use crate::lanes::Real;
use std::f64::consts::PI;

/// The Wendland C2 kernel for one smoothing length `h`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wendland {
    h: f64,
    norm: f64,
    inv_h: f64,
}

impl Wendland {
    pub fn new(h: f64) -> Self {
        Wendland {
            h,
            norm: 7.0 / (4.0 * PI * h * h),
            inv_h: 1.0 / h,
        }
    }

    /// Smoothing length h.
    pub fn h(&self) -> f64 {
        self.h
    }

    /// Support radius 2h: W and its gradient vanish beyond it.
    /// The normalisation 7 / (4 pi h^2).
    pub fn norm(&self) -> f64 {
        self.norm
    }

    pub fn support(&self) -> f64 {
        2.0 * self.h
    }

    /// W(r).
    #[inline]
    pub fn w(&self, r: f64) -> f64 {
        let q = r * self.inv_h;
        if q >= 2.0 {
            return 0.0;
        }
        let s = 1.0 - 0.5 * q;
        let s2 = s * s;
        self.norm * s2 * s2 * (1.0 + 2.0 * q)
    }

    /// dW/dr divided by r, so that grad_i W_ij = (x_i - x_j) * dwdr_over_r(r).
    /// Finite at r = 0 (the limit is -5 a_d / h^2).
    #[inline]
    pub fn dwdr_over_r(&self, r: f64) -> f64 {
        let q = r * self.inv_h;
        if q >= 2.0 {
            return 0.0;
        }
        self.dwdr_over_r_within(r)
    }

    /// `dwdr_over_r` for a distance known to lie within the support (no test of q).
    #[inline]
    pub fn dwdr_over_r_within<S: Real>(&self, r: S) -> S {
        let q = r * S::splat(self.inv_h);
        let s = S::splat(1.0) - S::splat(0.5) * q;
        S::splat(-5.0 * self.norm * self.inv_h * self.inv_h) * s * s * s
    }

    /// dW/dr.
    #[inline]
    pub fn dwdr(&self, r: f64) -> f64 {
        r * self.dwdr_over_r(r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// Integral of W over the plane, by the midpoint rule in r.
    fn radial_integral(k: &Wendland, f: impl Fn(f64) -> f64) -> f64 {
        let n = 20000;
        let dr = k.support() / n as f64;
        (0..n)
            .map(|i| {
                let r = (i as f64 + 0.5) * dr;
                f(r) * 2.0 * PI * r * dr
            })
            .sum()
    }

    #[test]
    fn kernel_is_normalised() {
        for h in [0.048, 1.0, 3.7] {
            let k = Wendland::new(h);
            assert_relative_eq!(radial_integral(&k, |r| k.w(r)), 1.0, max_relative = 1e-8);
        }
    }

    #[test]
    fn kernel_vanishes_at_support_with_zero_slope() {
        let k = Wendland::new(0.5);
        assert_eq!(k.w(1.0), 0.0);
        assert_eq!(k.w(1.2), 0.0);
        assert!(k.w(0.999_999).abs() < 1e-20);
        assert!(k.dwdr(0.999_999).abs() < 1e-14);
    }

    #[test]
    fn derivative_matches_finite_difference() {
        let k = Wendland::new(0.7);
        for r in [0.01, 0.2, 0.5, 0.9, 1.3] {
            let e = 1e-6;
            let fd = (k.w(r + e) - k.w(r - e)) / (2.0 * e);
            assert_relative_eq!(k.dwdr(r), fd, max_relative = 1e-6, epsilon = 1e-12);
        }
    }

    /// The gradient's first moment: integral of x dW/dx over the plane is -1 (by parts),
    /// which is what makes the SPH gradient of a linear field exact in the continuum.
    #[test]
    fn gradient_first_moment_is_minus_one() {
        let k = Wendland::new(0.3);
        // int x * dW/dx dA = int r cos^2 * dW/dr dA -> half the radial integral of r dW/dr
        let m = radial_integral(&k, |r| 0.5 * r * k.dwdr(r));
        assert_relative_eq!(m, -1.0, max_relative = 1e-7);
    }
}

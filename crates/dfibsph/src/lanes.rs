//! Number types for the pair terms of `equations`, so that each term is written once
//! and evaluated either for one pair (`f64`, `DVec2`) or for `F4::LANES` pairs at a
//! time (`F4`, `V4`), as the fast backend does.
//!
//! `F4` is four f64 lanes. Its operations are elementwise IEEE operations in the order
//! written, so a term computed in lanes gives, lane by lane, the bits it gives for one
//! pair; the compiler maps them to SIMD instructions where the target has them (see
//! `backend::fast` for the run-time choice of instruction set), and the results do not
//! depend on that choice.

use glam::DVec2;
use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub};
use wide::f64x4;

/// A real number, or several in lanes.
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
{
    /// The number `v` (in every lane).
    fn splat(v: f64) -> Self;
    fn sqrt(self) -> Self;
    fn abs(self) -> Self;
    /// The larger of the two (lane by lane; `f64::max`).
    fn max(self, o: Self) -> Self;
}

/// A 2-vector of `Real`s.
pub trait Vector:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Self::S, Output = Self> + AddAssign
{
    type S: Real;
    fn new(x: Self::S, y: Self::S) -> Self;
    fn x(self) -> Self::S;
    fn y(self) -> Self::S;
    #[inline(always)]
    fn dot(self, o: Self) -> Self::S {
        self.x() * o.x() + self.y() * o.y()
    }
}

impl Real for f64 {
    #[inline(always)]
    fn splat(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        f64::max(self, o)
    }
}

impl Vector for DVec2 {
    type S = f64;
    #[inline(always)]
    fn new(x: f64, y: f64) -> Self {
        DVec2::new(x, y)
    }
    #[inline(always)]
    fn x(self) -> f64 {
        self.x
    }
    #[inline(always)]
    fn y(self) -> f64 {
        self.y
    }
    #[inline(always)]
    fn dot(self, o: Self) -> f64 {
        DVec2::dot(self, o)
    }
}

/// Four f64 lanes (`wide::f64x4`: AVX registers where the build targets them, pairs of
/// SSE2 or NEON registers otherwise).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct F4(pub f64x4);

impl F4 {
    pub const LANES: usize = 4;

    #[inline(always)]
    pub fn new(v: [f64; 4]) -> Self {
        F4(f64x4::from_array(v))
    }

    #[inline(always)]
    pub fn to_array(self) -> [f64; 4] {
        self.0.to_array()
    }

    /// Apply `f` to every lane.
    #[inline(always)]
    pub fn map(self, f: impl Fn(f64) -> f64) -> Self {
        let a = self.to_array();
        F4::new([f(a[0]), f(a[1]), f(a[2]), f(a[3])])
    }

    /// The lanes added in a fixed order: (l0 + l1) + (l2 + l3).
    #[inline(always)]
    pub fn sum(self) -> f64 {
        let a = self.to_array();
        (a[0] + a[1]) + (a[2] + a[3])
    }

    /// The largest lane.
    #[inline(always)]
    pub fn max_lane(self) -> f64 {
        let a = self.to_array();
        a[0].max(a[1]).max(a[2].max(a[3]))
    }
}

macro_rules! lane_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl $tr for F4 {
            type Output = F4;
            #[inline(always)]
            fn $f(self, o: F4) -> F4 {
                F4(self.0 $op o.0)
            }
        }
    };
}
lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);
lane_op!(Div, div, /);

impl Neg for F4 {
    type Output = F4;
    #[inline(always)]
    fn neg(self) -> F4 {
        F4(-self.0)
    }
}

impl AddAssign for F4 {
    #[inline(always)]
    fn add_assign(&mut self, o: F4) {
        *self = *self + o;
    }
}

impl Real for F4 {
    #[inline(always)]
    fn splat(v: f64) -> Self {
        F4(f64x4::splat(v))
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        F4(self.0.sqrt())
    }
    #[inline(always)]
    fn abs(self) -> Self {
        F4(self.0.abs())
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        F4(self.0.max(o.0))
    }
}

/// Four rows of four numbers as the four columns in lanes (a 4x4 transpose): the
/// values of four neighbours' rows, one field per `F4`. Data movement only: the bits
/// are those of `F4::new` on each column.
#[inline(always)]
pub fn columns(rows: [&[f64; 4]; 4]) -> [F4; 4] {
    #[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
    {
        use std::arch::x86_64::*;
        let r: [__m256d; 4] = rows.map(|r| f64x4::from(*r).into());
        // SAFETY: register shuffles only, compiled where the build enables AVX (cfg).
        unsafe {
            // [r0a r1a r0c r1c], [r0b r1b r0d r1d], [r2a r3a r2c r3c], [r2b r3b r2d r3d]
            let t0 = _mm256_unpacklo_pd(r[0], r[1]);
            let t1 = _mm256_unpackhi_pd(r[0], r[1]);
            let t2 = _mm256_unpacklo_pd(r[2], r[3]);
            let t3 = _mm256_unpackhi_pd(r[2], r[3]);
            [
                F4(_mm256_permute2f128_pd::<0x20>(t0, t2).into()),
                F4(_mm256_permute2f128_pd::<0x20>(t1, t3).into()),
                F4(_mm256_permute2f128_pd::<0x31>(t0, t2).into()),
                F4(_mm256_permute2f128_pd::<0x31>(t1, t3).into()),
            ]
        }
    }
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx")))]
    {
        std::array::from_fn(|c| F4::new([rows[0][c], rows[1][c], rows[2][c], rows[3][c]]))
    }
}

/// Four 2-vectors as their x and y components in lanes.
#[inline(always)]
pub fn components(v: [&DVec2; 4]) -> V4 {
    #[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
    {
        use std::arch::x86_64::*;
        let half = |d: &DVec2| -> __m128d { wide::f64x2::from([d.x, d.y]).into() };
        // SAFETY: register shuffles only, compiled where the build enables AVX (cfg).
        unsafe {
            // [v0x v0y v2x v2y] and [v1x v1y v3x v3y]
            let a = _mm256_set_m128d(half(v[2]), half(v[0]));
            let b = _mm256_set_m128d(half(v[3]), half(v[1]));
            V4 {
                x: F4(_mm256_unpacklo_pd(a, b).into()),
                y: F4(_mm256_unpackhi_pd(a, b).into()),
            }
        }
    }
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx")))]
    {
        V4 {
            x: F4::new(v.map(|d| d.x)),
            y: F4::new(v.map(|d| d.y)),
        }
    }
}

/// Four 2-vectors in lanes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct V4 {
    pub x: F4,
    pub y: F4,
}

impl V4 {
    /// The same vector in every lane.
    #[inline(always)]
    pub fn splat(v: DVec2) -> Self {
        V4 {
            x: F4::splat(v.x),
            y: F4::splat(v.y),
        }
    }

    /// The lanes' vectors added in a fixed order.
    #[inline(always)]
    pub fn sum(self) -> DVec2 {
        DVec2::new(self.x.sum(), self.y.sum())
    }
}

impl Add for V4 {
    type Output = V4;
    #[inline(always)]
    fn add(self, o: V4) -> V4 {
        V4 {
            x: self.x + o.x,
            y: self.y + o.y,
        }
    }
}

impl Sub for V4 {
    type Output = V4;
    #[inline(always)]
    fn sub(self, o: V4) -> V4 {
        V4 {
            x: self.x - o.x,
            y: self.y - o.y,
        }
    }
}

impl Mul<F4> for V4 {
    type Output = V4;
    #[inline(always)]
    fn mul(self, s: F4) -> V4 {
        V4 {
            x: self.x * s,
            y: self.y * s,
        }
    }
}

impl AddAssign for V4 {
    #[inline(always)]
    fn add_assign(&mut self, o: V4) {
        *self = *self + o;
    }
}

impl Vector for V4 {
    type S = F4;
    #[inline(always)]
    fn new(x: F4, y: F4) -> Self {
        V4 { x, y }
    }
    #[inline(always)]
    fn x(self) -> F4 {
        self.x
    }
    #[inline(always)]
    fn y(self) -> F4 {
        self.y
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A term evaluated in lanes gives, lane by lane, the bits of the same term for one
    /// pair.
    #[test]
    fn lanes_give_the_bits_of_single_pairs() {
        fn term<V: Vector>(a: V, b: V, s: V::S) -> V::S {
            (a.dot(b) * s / (s + V::S::splat(0.3)))
                .sqrt()
                .max(V::S::splat(0.1))
                - (-s).abs()
        }
        let xs = [0.1, -2.5, 3.3e-7, 11.0];
        let ys = [1.7, 0.2, -4.0, 1e3];
        let ss = [0.5, 1.25, 7.0, 0.001];
        let a4 = V4::new(F4::new(xs), F4::new(ys));
        let b4 = V4::new(F4::new(ys), F4::new(xs));
        let lanes = term(a4, b4, F4::new(ss)).to_array();
        for k in 0..4 {
            let one = term(DVec2::new(xs[k], ys[k]), DVec2::new(ys[k], xs[k]), ss[k]);
            assert_eq!(lanes[k].to_bits(), one.to_bits(), "lane {k}");
        }
        assert_eq!(F4::new([1.0, 2.0, 3.0, 4.0]).sum(), 10.0);
        // the transposes move values, lane by lane, to where F4::new puts them
        let rows = [
            [1.0, 2.0, 3.0, 4.0],
            [5.0, 6.0, 7.0, 8.0],
            [-0.0, 1e-300, f64::MAX, 9.5],
            [13.0, 14.0, 15.0, 16.0],
        ];
        let cols = columns([&rows[0], &rows[1], &rows[2], &rows[3]]);
        for (c, col) in cols.iter().enumerate() {
            let want = [rows[0][c], rows[1][c], rows[2][c], rows[3][c]];
            assert_eq!(col.to_array().map(f64::to_bits), want.map(f64::to_bits));
        }
        let v = [0, 1, 2, 3].map(|k| DVec2::new(k as f64, -(k as f64) - 0.5));
        let c = components([&v[0], &v[1], &v[2], &v[3]]);
        assert_eq!(c.x.to_array(), [0.0, 1.0, 2.0, 3.0]);
        assert_eq!(c.y.to_array(), [-0.5, -1.5, -2.5, -3.5]);
        assert_eq!(F4::new([1.0, 5.0, 3.0, 4.0]).max_lane(), 5.0);
    }
}

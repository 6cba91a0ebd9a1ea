//! Number types for code that runs one design or several at once.
//!
//! The nonlinear fast path (`mechanism::simulate`, `integrate::numerov`) is written once,
//! generic over [`Real`]: with `f64` it simulates one design, with [`F64x4`] four designs
//! in the lanes of one AVX2 vector (`mechanism::responses`). Every lane operation is the
//! IEEE operation of the scalar code (add, subtract, multiply, divide, square root are
//! correctly rounded, Rust never contracts `a * b + c` into an FMA, and the libm calls
//! (`sin_cos`) are made lane by lane), so a lane's result equals the scalar result to
//! the bit. Mixed operations with an `f64` constant (`x * 0.5`) are provided so that the
//! generic code reads like the scalar code; only operand order of `+` and `*` may differ
//! from it (both are commutative in IEEE arithmetic), never association.

use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A number type of the generic fast path: `f64` or [`F64x4`].
pub trait Real:
    Copy
    + Send
    + Sync
    + std::fmt::Debug
    + Default
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    /// Lanes per value.
    const LANES: usize;
    /// Every lane `v`.
    fn splat(v: f64) -> Self;
    /// Square root of every lane.
    fn sqrt(self) -> Self;
    /// Sine and cosine of every lane (libm, lane by lane).
    fn sin_cos(self) -> (Self, Self);
    /// Lane `i`.
    fn lane(self, i: usize) -> f64;
    /// The value whose lane `i` is `f(i)`.
    fn from_lanes(f: impl FnMut(usize) -> f64) -> Self;
}

impl Real for f64 {
    const LANES: usize = 1;
    #[inline(always)]
    fn splat(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        f64::sin_cos(self)
    }
    #[inline(always)]
    fn lane(self, _i: usize) -> f64 {
        self
    }
    #[inline(always)]
    fn from_lanes(mut f: impl FnMut(usize) -> f64) -> Self {
        f(0)
    }
}

/// Four `f64` lanes (one 256-bit AVX2 register), operated on lane by lane.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(C, align(32))]
pub struct F64x4(pub [f64; 4]);

macro_rules! lanewise {
    ($tr:ident, $f:ident, $op:tt, $tra:ident, $fa:ident) => {
        impl $tr for F64x4 {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                let (a, b) = (self.0, o.0);
                F64x4([a[0] $op b[0], a[1] $op b[1], a[2] $op b[2], a[3] $op b[3]])
            }
        }
        impl $tr<f64> for F64x4 {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: f64) -> Self {
                let a = self.0;
                F64x4([a[0] $op o, a[1] $op o, a[2] $op o, a[3] $op o])
            }
        }
        impl $tra for F64x4 {
            #[inline(always)]
            fn $fa(&mut self, o: Self) {
                *self = *self $op o;
            }
        }
    };
}

lanewise!(Add, add, +, AddAssign, add_assign);
lanewise!(Sub, sub, -, SubAssign, sub_assign);
lanewise!(Mul, mul, *, MulAssign, mul_assign);

impl Div for F64x4 {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        let (a, b) = (self.0, o.0);
        F64x4([a[0] / b[0], a[1] / b[1], a[2] / b[2], a[3] / b[3]])
    }
}

impl Div<f64> for F64x4 {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: f64) -> Self {
        self / F64x4::splat(o)
    }
}

impl Neg for F64x4 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        let a = self.0;
        F64x4([-a[0], -a[1], -a[2], -a[3]])
    }
}

impl Real for F64x4 {
    const LANES: usize = 4;
    #[inline(always)]
    fn splat(v: f64) -> Self {
        F64x4([v; 4])
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        F64x4(self.0.map(f64::sqrt))
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let sc = self.0.map(f64::sin_cos);
        (F64x4(sc.map(|p| p.0)), F64x4(sc.map(|p| p.1)))
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f64 {
        self.0[i]
    }
    #[inline(always)]
    fn from_lanes(f: impl FnMut(usize) -> f64) -> Self {
        F64x4(std::array::from_fn(f))
    }
}

/// The lanes of `parts` gathered into one value per field: `gather(parts, |p| p.x)`.
#[inline]
pub fn gather<T, R: Real>(parts: &[&T], f: impl Fn(&T) -> f64) -> R {
    debug_assert_eq!(parts.len(), R::LANES);
    R::from_lanes(|i| f(parts[i]))
}

/// [`gather`] of an array field.
#[inline]
pub fn gather_array<T, R: Real, const N: usize>(
    parts: &[&T],
    f: impl Fn(&T) -> [f64; N],
) -> [R; N] {
    std::array::from_fn(|k| gather(parts, |p| f(p)[k]))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each lane computes what the scalar code computes, to the bit, including signed
    /// zeros, subnormals and infinities.
    #[test]
    fn lanes_match_scalar_bits() {
        let a = [1.5, -0.0, 3.0e-310, f64::INFINITY];
        let b = [0.1, 0.0, -7.25, 2.0];
        let (va, vb) = (F64x4(a), F64x4(b));
        let check = |v: F64x4, f: &dyn Fn(f64, f64) -> f64| {
            for i in 0..4 {
                assert_eq!(v.0[i].to_bits(), f(a[i], b[i]).to_bits(), "lane {i}");
            }
        };
        check(va + vb, &|x, y| x + y);
        check(va - vb, &|x, y| x - y);
        check(va * vb, &|x, y| x * y);
        check(va / vb, &|x, y| x / y);
        check(-va, &|x, _| -x);
        check(va * 0.5, &|x, _| x * 0.5);
        check(F64x4(a.map(f64::abs)).sqrt(), &|x, _| x.abs().sqrt());
        check(F64x4(b).sin_cos().1, &|_, y| y.cos());
        assert_eq!(F64x4::from_lanes(|i| i as f64).lane(3), 3.0);
    }
}

//! Number types for code that runs one design or several at once.
//!
//! The nonlinear fast path (`mechanism::simulate`, `integrate::numerov`) is written once,
//! generic over [`Real`]: with `f64` it simulates one design, with `F64x4` four designs
//! in the lanes of one AVX2 vector (`mechanism::responses`). Every lane operation is the
//! IEEE operation of the scalar code (add, subtract, multiply, divide, square root are
//! correctly rounded, Rust never contracts `a * b + c` into an FMA, and the libm calls
//! (`sin_cos`) are made lane by lane), so a lane's result equals the scalar result to
//! the bit. Mixed operations with an `f64` constant (`x * 0.5`) are provided so that the
//! generic code reads like the scalar code; only operand order of `+` and `*` may differ
//! from it (both are commutative in IEEE arithmetic), never association.

use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A number type of the generic fast path: `f64` or `F64x4`.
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

/// Four `f64` lanes in one 256-bit AVX register, operated on lane by lane (x86_64 only).
///
/// Each operation is one AVX instruction, so that the generic code's loops unroll as
/// they do for `f64` (an array-of-four type would be four scalar operations in LLVM's IR
/// until the late vectoriser, four times the size the unroller weighs).
///
/// Safety contract: the operations execute AVX instructions; crate code creates an
/// `F64x4` only after `is_x86_feature_detected!("avx2")` (`mechanism::simulate`'s lane
/// path), and the type is not exported.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
#[repr(transparent)]
pub(crate) struct F64x4(core::arch::x86_64::__m256d);

#[cfg(target_arch = "x86_64")]
mod x4 {
    use super::*;
    use core::arch::x86_64::*;
    use std::ops::DivAssign;

    // SAFETY (every `unsafe` block below): AVX is available wherever an F64x4 exists
    // (the type's safety contract).

    macro_rules! lanewise {
        ($tr:ident, $f:ident, $intr:ident, $tra:ident, $fa:ident) => {
            impl $tr for F64x4 {
                type Output = Self;
                #[inline(always)]
                fn $f(self, o: Self) -> Self {
                    F64x4(unsafe { $intr(self.0, o.0) })
                }
            }
            impl $tr<f64> for F64x4 {
                type Output = Self;
                #[inline(always)]
                fn $f(self, o: f64) -> Self {
                    self.$f(F64x4::splat(o))
                }
            }
            impl $tra for F64x4 {
                #[inline(always)]
                fn $fa(&mut self, o: Self) {
                    *self = self.$f(o);
                }
            }
        };
    }

    lanewise!(Add, add, _mm256_add_pd, AddAssign, add_assign);
    lanewise!(Sub, sub, _mm256_sub_pd, SubAssign, sub_assign);
    lanewise!(Mul, mul, _mm256_mul_pd, MulAssign, mul_assign);
    lanewise!(Div, div, _mm256_div_pd, DivAssign, div_assign);

    impl Neg for F64x4 {
        type Output = Self;
        /// The sign bit flipped, as scalar negation does.
        #[inline(always)]
        fn neg(self) -> Self {
            F64x4(unsafe { _mm256_xor_pd(self.0, _mm256_set1_pd(-0.0)) })
        }
    }

    impl F64x4 {
        /// The lanes (a bit cast: no AVX instruction, so it inlines anywhere).
        #[inline(always)]
        fn to_array(self) -> [f64; 4] {
            // SAFETY: __m256d and [f64; 4] are 32 bytes of plain f64 lanes in order.
            unsafe { std::mem::transmute::<__m256d, [f64; 4]>(self.0) }
        }
        #[inline(always)]
        fn from_array(a: [f64; 4]) -> Self {
            // SAFETY: as in `to_array`.
            F64x4(unsafe { std::mem::transmute::<[f64; 4], __m256d>(a) })
        }
    }

    impl Default for F64x4 {
        #[inline(always)]
        fn default() -> Self {
            F64x4::splat(0.0)
        }
    }

    impl PartialEq for F64x4 {
        fn eq(&self, o: &Self) -> bool {
            self.to_array() == o.to_array()
        }
    }

    impl std::fmt::Debug for F64x4 {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            write!(f, "F64x4({:?})", self.to_array())
        }
    }

    impl Real for F64x4 {
        const LANES: usize = 4;
        #[inline(always)]
        fn splat(v: f64) -> Self {
            F64x4(unsafe { _mm256_set1_pd(v) })
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            F64x4(unsafe { _mm256_sqrt_pd(self.0) })
        }
        #[inline(always)]
        fn sin_cos(self) -> (Self, Self) {
            let a = self.to_array();
            let sc = [
                a[0].sin_cos(),
                a[1].sin_cos(),
                a[2].sin_cos(),
                a[3].sin_cos(),
            ];
            (
                F64x4::from_array([sc[0].0, sc[1].0, sc[2].0, sc[3].0]),
                F64x4::from_array([sc[0].1, sc[1].1, sc[2].1, sc[3].1]),
            )
        }
        #[inline(always)]
        fn lane(self, i: usize) -> f64 {
            self.to_array()[i]
        }
        #[inline(always)]
        fn from_lanes(f: impl FnMut(usize) -> f64) -> Self {
            F64x4::from_array(std::array::from_fn(f))
        }
    }
}

/// The lanes of `parts` gathered into one value per field: `gather(parts, |p| p.x)`.
#[inline]
pub(crate) fn gather<T, R: Real>(parts: &[&T], f: impl Fn(&T) -> f64) -> R {
    debug_assert_eq!(parts.len(), R::LANES);
    R::from_lanes(|i| f(parts[i]))
}

/// [`gather`] of an array field.
#[inline]
pub(crate) fn gather_array<T, R: Real, const N: usize>(
    parts: &[&T],
    f: impl Fn(&T) -> [f64; N],
) -> [R; N] {
    std::array::from_fn(|k| gather(parts, |p| f(p)[k]))
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;

    /// Each lane computes what the scalar code computes, to the bit, including signed
    /// zeros, subnormals and infinities.
    #[test]
    fn lanes_match_scalar_bits() {
        if !std::arch::is_x86_feature_detected!("avx2") {
            return; // F64x4 needs AVX (its safety contract)
        }
        let a = [1.5, -0.0, 3.0e-310, f64::INFINITY];
        let b = [0.1, 3.0, -7.25, 2.0]; // no NaN: its payload is not specified
        let (va, vb) = (F64x4::from_lanes(|i| a[i]), F64x4::from_lanes(|i| b[i]));
        let check = |v: F64x4, f: &dyn Fn(f64, f64) -> f64| {
            for i in 0..4 {
                assert_eq!(v.lane(i).to_bits(), f(a[i], b[i]).to_bits(), "lane {i}");
            }
        };
        check(va + vb, &|x, y| x + y);
        check(va - vb, &|x, y| x - y);
        check(va * vb, &|x, y| x * y);
        check(va / vb, &|x, y| x / y);
        check(-va, &|x, _| -x);
        check(va * 0.5, &|x, _| x * 0.5);
        check(va - 1.0, &|x, _| x - 1.0);
        let abs = F64x4::from_lanes(|i| a[i].abs());
        check(abs.sqrt(), &|x, _| x.abs().sqrt());
        check(vb.sin_cos().1, &|_, y| y.cos());
        check(vb.sin_cos().0, &|_, y| y.sin());
        assert_eq!(F64x4::from_lanes(|i| i as f64).lane(3), 3.0);
    }
}

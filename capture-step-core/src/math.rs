//! Deterministic `f32` helpers.
//!
//! Every transcendental and square root in the core goes through this module, which
//! forwards to [`libm`] (pure-Rust, bit-identical on every target) or implements an
//! `f32` kernel of its own where `libm` is too slow for a Cortex-M4F.
//!
//! Why our own `sin`/`cos`: `libm`'s `sinf`/`cosf` reduce the argument in `f64`,
//! which the M4F's single-precision FPU emulates in software (≈1,200 instructions
//! per call). The kernels below use the Cephes single-precision scheme (three-part
//! Cody–Waite reduction by π/2 and degree-7/8 minimax polynomials) in plain `f32`
//! multiplies and adds. Rust never fuses `a * b + c`, so these are bit-identical on
//! the host and on the target as well. Absolute error ≤ 2e-7 for |x| ≤ 8192; beyond
//! that (never reached by joint angles) they fall back to `libm`.
//!
//! No function here panics or returns NaN for a finite input unless stated.

/// π as `f32`.
pub const PI: f32 = core::f32::consts::PI;

/// Square root (`libm::sqrtf`); NaN for negative input.
#[inline]
pub fn sqrt(x: f32) -> f32 {
    libm::sqrtf(x)
}

/// Natural exponential (`libm::expf`).
#[inline]
pub fn exp(x: f32) -> f32 {
    libm::expf(x)
}

/// Natural logarithm (`libm::logf`); NaN for negative input, −inf at 0.
#[inline]
pub fn ln(x: f32) -> f32 {
    libm::logf(x)
}

/// Hyperbolic cosine (`libm::coshf`).
#[inline]
pub fn cosh(x: f32) -> f32 {
    libm::coshf(x)
}

/// Hyperbolic sine (`libm::sinhf`).
#[inline]
pub fn sinh(x: f32) -> f32 {
    libm::sinhf(x)
}

/// Hyperbolic tangent (`libm::tanhf`).
#[inline]
pub fn tanh(x: f32) -> f32 {
    libm::tanhf(x)
}

/// Inverse hyperbolic cosine (`libm::acoshf`); NaN below 1.
#[inline]
pub fn acosh(x: f32) -> f32 {
    libm::acoshf(x)
}

/// Arc cosine (`libm::acosf`); NaN outside [−1, 1].
#[inline]
pub fn acos(x: f32) -> f32 {
    libm::acosf(x)
}

/// Arc sine (`libm::asinf`); NaN outside [−1, 1].
#[inline]
pub fn asin(x: f32) -> f32 {
    libm::asinf(x)
}

/// Four-quadrant arc tangent (`libm::atan2f`).
#[inline]
pub fn atan2(y: f32, x: f32) -> f32 {
    libm::atan2f(y, x)
}

/// Absolute value (bit operation, no libm needed).
#[inline]
pub fn abs(x: f32) -> f32 {
    f32::from_bits(x.to_bits() & 0x7fff_ffff)
}

/// `x` clamped into `[lo, hi]`; NaN maps to `lo`. Requires `lo <= hi`
/// (if not, returns `lo`). Never panics, unlike `f32::clamp`.
#[inline]
pub fn clamp(x: f32, lo: f32, hi: f32) -> f32 {
    if lo.is_nan() || hi.is_nan() || lo > hi {
        // (Fixed: with `lo > hi` this used to return `x`.)
        return lo;
    }
    if x >= hi {
        hi
    } else if x >= lo {
        x
    } else {
        lo
    }
}

/// `from` moved toward `to` by at most `max_change` (≥ 0): the slew step of the command
/// ramp, the amplitude rate limit and the ankle feedback.
#[inline]
pub fn approach(from: f32, to: f32, max_change: f32) -> f32 {
    from + clamp(to - from, -max_change, max_change)
}

/// `x` if it is finite, otherwise `fallback`.
#[inline]
pub fn finite_or(x: f32, fallback: f32) -> f32 {
    if x.is_finite() { x } else { fallback }
}

/// The sign of `x` as ±1 (`+1` for `+0`, NaN and positive values).
#[inline]
pub fn sign_or_positive(x: f32) -> f32 {
    if x < 0.0 { -1.0 } else { 1.0 }
}

const FOUR_OVER_PI: f32 = 1.273_239_5;
// π/4 split into three parts whose products with small integers are exact in f32.
const PI_4_A: f32 = 0.785_156_25;
const PI_4_B: f32 = 2.418_756_5e-4;
const PI_4_C: f32 = 3.774_895e-8;
const REDUCTION_LIMIT: f32 = 8192.0;

#[inline]
fn sin_poly(x: f32) -> f32 {
    let z = x * x;
    ((-1.951_529_6e-4 * z + 8.332_161e-3) * z - 1.666_665_5e-1) * z * x + x
}

#[inline]
fn cos_poly(x: f32) -> f32 {
    let z = x * x;
    ((2.443_315_7e-5 * z - 1.388_731_6e-3) * z + 4.166_664_6e-2) * z * z - 0.5 * z + 1.0
}

/// Sine and cosine of `x` (radians) together, from one argument reduction.
///
/// Deterministic `f32` kernel (see the module docs); NaN in, NaN out.
pub fn sin_cos(x: f32) -> (f32, f32) {
    let ax = abs(x);
    if ax.is_nan() || ax > REDUCTION_LIMIT {
        return (libm::sinf(x), libm::cosf(x));
    }
    // Octant index, rounded up to even: j ∈ {0, 2, 4, …}; the quadrant is j/2.
    let mut j = (ax * FOUR_OVER_PI) as u32;
    j = (j + 1) & !1;
    let y = j as f32;
    let r = ((ax - y * PI_4_A) - y * PI_4_B) - y * PI_4_C;
    let (s, c) = (sin_poly(r), cos_poly(r));
    let quadrant = (j >> 1) & 3;
    let (sin_abs, cos) = match quadrant {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    };
    let sin = if x < 0.0 { -sin_abs } else { sin_abs };
    (sin, cos)
}

/// Sine of `x` (radians), deterministic `f32` kernel.
#[inline]
pub fn sin(x: f32) -> f32 {
    sin_cos(x).0
}

/// Cosine of `x` (radians), deterministic `f32` kernel.
#[inline]
pub fn cos(x: f32) -> f32 {
    sin_cos(x).1
}

/// Wraps an angle into (−π, π].
pub fn wrap_angle(x: f32) -> f32 {
    if !x.is_finite() {
        return 0.0;
    }
    let two_pi = 2.0 * PI;
    let mut a = x - two_pi * libm::floorf((x + PI) / two_pi);
    if a <= -PI {
        a += two_pi;
    }
    if a > PI {
        a -= two_pi;
    }
    if a > -PI && a <= PI {
        a
    } else {
        // Huge |x| (beyond ~1e7 the product above loses the remainder entirely): fall
        // back to the exact f32 remainder so the result is at least in range.
        // (Fixed: `wrap_angle(1e30)` used to return 7.6e22.)
        let r = libm::fmodf(x, two_pi);
        let r = if r > PI {
            r - two_pi
        } else if r <= -PI {
            r + two_pi
        } else {
            r
        };
        clamp(r, -PI, PI)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sin_cos_match_libm_f64_closely() {
        let mut worst = 0.0f64;
        let mut x = -20.0f32;
        while x <= 20.0 {
            let (s, c) = sin_cos(x);
            let es = libm::sin(x as f64);
            let ec = libm::cos(x as f64);
            worst = worst.max((s as f64 - es).abs()).max((c as f64 - ec).abs());
            x += 0.000_37;
        }
        assert!(worst < 4e-7, "worst abs error {worst}");
    }

    #[test]
    fn sin_cos_odd_even_symmetry_and_special_values() {
        for &x in &[0.1f32, 0.7, 1.5, 3.0, 100.0, 4000.0] {
            assert_eq!(sin(-x), -sin(x));
            assert_eq!(cos(-x), cos(x));
        }
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        assert!(sin(f32::NAN).is_nan());
        assert!(cos(f32::INFINITY).is_nan());
        let big = 1.0e6f32;
        assert_eq!(sin(big), libm::sinf(big));
    }

    #[test]
    fn clamp_handles_nan_and_bounds() {
        assert_eq!(clamp(f32::NAN, -1.0, 1.0), -1.0);
        assert_eq!(clamp(2.0, -1.0, 1.0), 1.0);
        assert_eq!(clamp(-2.0, -1.0, 1.0), -1.0);
        assert_eq!(clamp(0.5, -1.0, 1.0), 0.5);
        assert_eq!(clamp(f32::INFINITY, -1.0, 1.0), 1.0);
        assert_eq!(clamp(f32::NEG_INFINITY, -1.0, 1.0), -1.0);
    }

    #[test]
    fn wrap_angle_stays_in_range() {
        for i in -1000..1000 {
            let x = i as f32 * 0.0731;
            let w = wrap_angle(x);
            assert!(w > -PI - 1e-6 && w <= PI + 1e-6, "{x} -> {w}");
            assert!((sin(w) - sin(x)).abs() < 2e-4);
        }
        assert_eq!(wrap_angle(f32::NAN), 0.0);
        for &x in &[1.0e30f32, -1.0e30, 3.0e38, -3.0e38, 1.0e8, -7.0e20] {
            let w = wrap_angle(x);
            assert!(w > -PI - 1e-6 && w <= PI + 1e-6, "{x} -> {w}");
        }
    }

    #[test]
    fn clamp_with_inverted_bounds_returns_lo() {
        assert_eq!(clamp(5.0, 2.0, 1.0), 2.0);
        assert_eq!(clamp(-5.0, 2.0, 1.0), 2.0);
        assert_eq!(clamp(1.5, 2.0, 1.0), 2.0);
    }
}

//! sin and cos of a joint angle together, inline, for the kinematics kernel.
//!
//! glibc's `sincos` costs about 120 instructions a call (range reduction
//! for any argument, the rounding-mode save and restore, a call that makes
//! the caller spill its registers). A joint angle is rarely beyond a few
//! turns, so here:
//!
//! ```text
//! k = round(x · 2/π),  r = (x − k·P1) − k·P1t      |r| ≤ π/4 (+ rounding)
//! sin r = r + r³·S(r²),  cos r = 1 − r²/2 + r⁴·C(r²)
//! (sin x, cos x) = (sin r, cos r) turned by k quarter turns
//! ```
//!
//! with P1 = π/2 to 33 bits (k·P1 is exact for |k| < 2²⁰, so x − k·P1 is
//! exact) and P1t = π/2 − P1, and the degree-13 and degree-14 minimax
//! polynomials of fdlibm's `__kernel_sin` / `__kernel_cos` (Sun
//! Microsystems, 1993; the same coefficients serve musl and glibc's
//! fallback), accurate to within 1 ulp on |r| ≤ π/4. The reduction's
//! absolute error is below 2⁻⁵³·k·P1t ≈ 1e-22 per unit of k, so the results
//! are within 2 ulp of 1 in absolute terms for |x| ≤ 10⁵ rad (tested
//! against `f64::sin_cos` below). Beyond that, and for NaN and infinities,
//! the standard library's `sin_cos` is used.

// The constants are fdlibm's, digit for digit, more than an f64 holds.
#![allow(clippy::excessive_precision)]

/// Largest |x| reduced here; beyond, `f64::sin_cos`.
const REDUCED_LIMIT: f64 = 1e5;

/// π/2, its first 33 bits (fdlibm's pio2_1) and the rest (pio2_1t).
const PIO2_HI: f64 = 1.570_796_326_734_125_614_17;
const PIO2_LO: f64 = 6.077_100_506_506_192_249_32e-11;

/// 1.5 · 2⁵²: adding and subtracting it rounds to the nearest integer.
const ROUNDER: f64 = 6_755_399_441_055_744.0;

const S1: f64 = -1.666_666_666_666_663_243_48e-01;
const S2: f64 = 8.333_333_333_322_489_461_24e-03;
const S3: f64 = -1.984_126_982_985_794_931_34e-04;
const S4: f64 = 2.755_731_370_707_006_767_89e-06;
const S5: f64 = -2.505_076_025_340_686_341_95e-08;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;

const C1: f64 = 4.166_666_666_666_660_190_37e-02;
const C2: f64 = -1.388_888_888_887_410_957_49e-03;
const C3: f64 = 2.480_158_728_947_672_941_78e-05;
const C4: f64 = -2.755_731_435_139_066_330_35e-07;
const C5: f64 = 2.087_572_321_298_174_827_90e-09;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

/// (sin x, cos x).
#[inline(always)]
pub(crate) fn sin_cos(x: f64) -> (f64, f64) {
    if x.is_nan() || x.abs() > REDUCED_LIMIT {
        return x.sin_cos();
    }
    let k = (x * std::f64::consts::FRAC_2_PI + ROUNDER) - ROUNDER;
    let r = (x - k * PIO2_HI) - k * PIO2_LO;
    let z = r * r;
    let w = z * z;
    let tail = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    let s = r + z * r * (S1 + z * tail);
    let poly = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let one_minus_hz = 1.0 - hz;
    let c = one_minus_hz + (((1.0 - one_minus_hz) - hz) + z * poly);
    // k is an integer below 2^17 in magnitude: its last two bits pick the quadrant.
    match (k as i64) & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Distance in units of 2⁻⁵² (one ulp of 1): absolute, since a sine or
    /// cosine enters kinematics as a factor of lengths.
    fn err(a: f64, b: f64) -> f64 {
        (a - b).abs() / f64::EPSILON
    }

    #[test]
    fn agrees_with_the_standard_library_within_two_ulp_of_one() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut worst: f64 = 0.0;
        let special = [
            0.0,
            -0.0,
            1e-300,
            std::f64::consts::FRAC_PI_2,
            std::f64::consts::PI,
            -std::f64::consts::PI,
            3.0 * std::f64::consts::FRAC_PI_2,
            std::f64::consts::FRAC_PI_4,
            REDUCED_LIMIT,
            -REDUCED_LIMIT,
        ];
        let random = (0..200_000).map(|i| match i % 3 {
            0 => rng.random_range(-7.0..7.0),
            1 => rng.random_range(-REDUCED_LIMIT..REDUCED_LIMIT),
            // Next to multiples of π/2, where the reduction cancels.
            _ => {
                f64::from(rng.random_range(-64..64)) * std::f64::consts::FRAC_PI_2
                    + rng.random_range(-1e-9..1e-9)
            }
        });
        for x in special.into_iter().chain(random) {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            worst = worst.max(err(s, s0)).max(err(c, c0));
            // Within the relative accuracy of the result too, away from zeros.
            if s0.abs() > 1e-3 {
                assert!((s - s0).abs() <= 4.0 * f64::EPSILON * s0.abs(), "sin {x}");
            }
            if c0.abs() > 1e-3 {
                assert!((c - c0).abs() <= 4.0 * f64::EPSILON * c0.abs(), "cos {x}");
            }
        }
        assert!(worst <= 2.0, "worst error {worst} ulp of 1");
    }

    #[test]
    fn large_and_non_finite_arguments_fall_back() {
        for x in [1e6, -3e10, 1e300, f64::INFINITY, f64::NAN] {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            assert!(
                s.to_bits() == s0.to_bits() && c.to_bits() == c0.to_bits(),
                "{x}"
            );
        }
    }
}

//! Sine and cosine of one `f64` angle together, without branches.
//!
//! [`sin_cos_kernel`] is what `<f64 as Real>::sin_cos` (and `sin`, `cos`)
//! run for `|x| <= KERNEL_LIMIT`; beyond, and for infinities and NaN, they
//! call `libm`. The kernel has no data-dependent branch, table look-up or
//! call, so applied to every lane of an array it compiles to packed vector
//! code; it uses IEEE `+ - *` only (no fused multiply-add), so every machine
//! and every vector width gives the same bits.
//!
//! Method: the angle's sign is set aside (`sin(-x) = -sin(x)`), then
//! `|x| = n pi/2 + r` with `n` the nearest integer to `|x| 2/pi` (rounded
//! by adding and subtracting 1.5 2^52, which leaves `n` in the low bits of
//! the sum) and `r = y0 + y1` a double-double, by Cody-Waite reduction with
//! fdlibm's three 33-bit parts of pi/2 (`n * part` is exact for
//! `n <= 2^20`) and a tail, the two smaller parts subtracted by exact
//! two-sums: no branch on the cancellation next to a multiple of pi/2, as
//! `libm`'s reduction has. Then fdlibm's sine and cosine polynomials on
//! `|r| <= pi/4` (`__sin`, with the tail `y1` added beside the cube term,
//! and `__cos`), and the quadrant `n mod 4` chooses and signs the two by
//! bit masks. Up to pi/4 (no reduction) the bits are `libm`'s.
//!
//! Accuracy: the double nearest to a multiple of pi/2 below the limit is
//! 6.2e-19 (2^-60.5) from it (k = 29; `tests/reference/sin_cos_mpmath.py`
//! searches all 2^20), and the reduction's rounding there is about 1e-41
//! absolute (2^-53 of `n` times the tail): `y0 + y1` holds `r` to better
//! than 2^-70 relative everywhere, so the error is the polynomials' and the
//! final additions', below 1 ulp. Checked against 300-bit
//! references (`crates/ballbot-core/tests/fixtures/sin_cos_mpmath.json`) at the doubles nearest
//! to multiples of pi/2 up to the limit, and against `libm` on dense sweeps
//! and random angles (`tests/trig.rs`); the largest error seen against the
//! references is 0.64 ulp. Exact: `sin(-x) = -sin(x)` and `cos(-x) = cos(x)`
//! bit for bit, `sin(±0) = ±0`, `cos(0) = 1`.

/// Largest `|x|` (rad) the kernel takes: 2^20 pi/2, where `n` stays within
/// the 20 bits that keep `n * part` exact (as `libm`'s medium reduction).
pub const KERNEL_LIMIT: f64 = 1_048_576.0 * core::f64::consts::FRAC_PI_2;

/// pi/4 rounded to `f64` (below pi/4).
const FRAC_PI_4: f64 = core::f64::consts::FRAC_PI_4;
/// 2/pi rounded to `f64`.
const FRAC_2_PI: f64 = core::f64::consts::FRAC_2_PI;
/// 1.5 2^52: adding and subtracting it rounds `|v| < 2^51` to an integer
/// (ties to even) and leaves that integer in the low bits of the sum.
const TO_INT: f64 = 6_755_399_441_055_744.0;
/// pi/2 in three parts of 33 significant bits (fdlibm's).
const PIO2: [f64; 3] = [1.570_796_326_734_125_6, 6.077_100_506_303_966e-11, 2.022_266_248_711_166_5e-21];
/// pi/2 - PIO2[0] - PIO2[1] - PIO2[2], to 2^-53 of it.
const PIO2_TAIL: f64 = 8.478_427_660_368_9e-32;
/// The sign bit of an `f64`.
const SIGN: u64 = 1 << 63;
/// fdlibm's `__sin`: sin r = r + S1 r^3 + ... + S6 r^13 on |r| <= pi/4.
const S: [f64; 6] = [
    -1.666_666_666_666_663_2e-1,
    8.333_333_333_322_49e-3,
    -1.984_126_982_985_795e-4,
    2.755_731_370_707_006_8e-6,
    -2.505_076_025_340_686_3e-8,
    1.589_690_995_211_55e-10,
];
/// fdlibm's `__cos`: cos r = 1 - r^2/2 + C1 r^4 + ... + C6 r^14 on |r| <= pi/4.
const C: [f64; 6] = [
    4.166_666_666_666_66e-2,
    -1.388_888_888_887_411e-3,
    2.480_158_728_947_673e-5,
    -2.755_731_435_139_066_3e-7,
    2.087_572_321_298_175e-9,
    -1.135_964_755_778_819_5e-11,
];

/// `(sin x, cos x)` for `|x| <= KERNEL_LIMIT` (rad), within 1 ulp each.
///
/// Outside the limit the result is meaningless (finite or NaN, never a
/// panic); `<f64 as Real>::sin_cos` checks the limit and calls `libm` there.
#[inline(always)]
pub fn sin_cos_kernel(x: f64) -> (f64, f64) {
    // sin and cos of |x|, and the sign of x given to the sine at the end:
    // sin(-x) = -sin(x) and cos(-x) = cos(x) bit for bit, sin(-0) = -0.
    let sign = x.to_bits() & SIGN;
    let a = f64::from_bits(x.to_bits() & !SIGN);
    let rounded = a * FRAC_2_PI + TO_INT;
    let n = rounded - TO_INT;
    // a - n pi/2 = y0 + y1. Every n * part is exact; so is a - n PIO2[0]
    // (within a factor 2 of each other for n >= 1), and the two exact
    // differences keep what their rounding loses, however small the
    // remainder (cancellation) or large the part.
    let (hi, lo) = two_diff(a - n * PIO2[0], n * PIO2[1]);
    let (hi, lo2) = two_diff(hi, n * PIO2[2]);
    let lo = (lo + lo2) - n * PIO2_TAIL;
    let y0 = hi + lo;
    let y1 = lo - (y0 - hi);
    let (s, c) = (sin_poly(y0, y1), cos_poly(y0, y1));
    // n mod 4 from the low bits of the rounded sum.
    let quadrant = rounded.to_bits();
    let odd = (quadrant & 1).wrapping_neg();
    let (s, c) = (s.to_bits(), c.to_bits());
    let sin = (s & !odd) | (c & odd);
    let cos = (c & !odd) | (s & odd);
    let sin_sign = ((quadrant & 2) << 62) ^ sign;
    let cos_sign = (quadrant.wrapping_add(1) & 2) << 62;
    (f64::from_bits(sin ^ sin_sign), f64::from_bits(cos ^ cos_sign))
}

/// `(d, e)` with `d = a - b` rounded and `d + e = a - b` exactly (Knuth's
/// two-sum, any magnitudes).
#[inline(always)]
fn two_diff(a: f64, b: f64) -> (f64, f64) {
    let d = a - b;
    let bb = a - d;
    (d, (a - (d + bb)) + (bb - b))
}

/// sin(x + y) for `|x + y| <= pi/4`, `|y|` below half an ulp of `x`:
/// fdlibm's `__sin(x, 0, 0)` (`x + x^3 (S1 + ...)`) plus the tail's
/// `y cos x ~ y (1 - x^2/2)` beside the cube term, so that `y = +0` (no
/// reduction) gives `libm`'s bits.
#[inline(always)]
fn sin_poly(x: f64, y: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = S[1] + z * (S[2] + z * S[3]) + z * w * (S[4] + z * S[5]);
    let v = z * x;
    x + (v * (S[0] + z * r) + y * (1.0 - 0.5 * z))
}

/// fdlibm's `__cos(x, y)`: cos(x + y) for `|x + y| <= pi/4`, `|y|` below
/// half an ulp of `x`.
#[inline(always)]
fn cos_poly(x: f64, y: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = z * (C[0] + z * (C[1] + z * C[2])) + w * w * (C[3] + z * (C[4] + z * C[5]));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    w + (((1.0 - w) - hz) + (z * r - x * y))
}

/// `(sin x, cos x)` (rad): [`sin_cos_kernel`]'s bits within its limit,
/// `libm` beyond and for non-finite `x` (NaN then).
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if libm::fabs(x) <= KERNEL_LIMIT {
        within_limit(x)
    } else {
        beyond_limit(x)
    }
}

/// `libm`'s sine and cosine, out of line and cold.
#[cold]
#[inline(never)]
fn beyond_limit(x: f64) -> (f64, f64) {
    (libm::sin(x), libm::cos(x))
}

/// `sin x` (rad), the bits of [`sin_cos`].
#[inline(always)]
pub fn sin(x: f64) -> f64 {
    if libm::fabs(x) <= KERNEL_LIMIT {
        within_limit(x).0
    } else {
        libm::sin(x)
    }
}

/// `cos x` (rad), the bits of [`sin_cos`].
#[inline(always)]
pub fn cos(x: f64) -> f64 {
    if libm::fabs(x) <= KERNEL_LIMIT {
        within_limit(x).1
    } else {
        libm::cos(x)
    }
}

/// [`sin_cos_kernel`]'s bits for `|x| <= KERNEL_LIMIT`. For `|x| <= pi/4`
/// its reduction gives `n = 0` and `r = |x|` exactly: this branch skips it,
/// and a single angle (a robot's tilt) usually takes it.
#[inline(always)]
fn within_limit(x: f64) -> (f64, f64) {
    if libm::fabs(x) <= FRAC_PI_4 {
        sin_cos_small(x)
    } else {
        sin_cos_kernel(x)
    }
}

/// [`sin_cos_kernel`]'s bits for `|x| <= pi/4` (rad), without its
/// reduction; meaningless beyond.
#[inline(always)]
pub fn sin_cos_small(x: f64) -> (f64, f64) {
    let a = libm::fabs(x);
    (f64::from_bits(sin_poly(a, 0.0).to_bits() ^ (x.to_bits() & SIGN)), cos_poly(a, 0.0))
}

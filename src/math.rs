//! The one facade for transcendental functions.
//!
//! By default every function here is the pure-Rust `libm` crate, so rlbook gives the same bits on
//! every platform. With the cargo feature `platform-libm` they call `std` instead, which is the
//! platform's C library (glibc on Linux): the library NumPy, and hence Gymnasium, uses, so that
//! build matches Gymnasium bit for bit on the same platform. The two disagree in the last bit on
//! a few percent of inputs; nothing else differs between the builds.
//!
//! Square roots are correctly rounded IEEE operations in both, so `sqrt` needs no facade, and
//! squares are written as `x * x` (never `powi`), sums without `mul_add`, to keep the order of
//! operations that Gymnasium's Python expressions have.

macro_rules! facade {
    ($(#[$doc:meta] $name:ident, $f32name:ident, $libm64:ident, $libm32:ident;)*) => {
        $(
            #[$doc]
            #[inline]
            pub fn $name(x: f64) -> f64 {
                #[cfg(feature = "platform-libm")]
                { x.$name() }
                #[cfg(not(feature = "platform-libm"))]
                { libm::$libm64(x) }
            }

            #[$doc]
            /// (f32 version.)
            #[inline]
            pub fn $f32name(x: f32) -> f32 {
                #[cfg(feature = "platform-libm")]
                { x.$name() }
                #[cfg(not(feature = "platform-libm"))]
                { libm::$libm32(x) }
            }
        )*
    };
}

facade! {
    /// Sine of `x` radians.
    sin, sinf, sin, sinf;
    /// Cosine of `x` radians.
    cos, cosf, cos, cosf;
    /// Natural exponential e^x.
    exp, expf, exp, expf;
    /// Natural logarithm of `x` (NaN below 0, −∞ at 0).
    ln, lnf, log, logf;
    /// ln(1 + x), accurate for small `x`.
    ln_1p, ln_1pf, log1p, log1pf;
    /// Hyperbolic tangent.
    tanh, tanhf, tanh, tanhf;
}

/// `base` raised to `exp` (for non-square powers only; write squares as `x * x`).
#[inline]
pub fn pow(base: f64, exp: f64) -> f64 {
    #[cfg(feature = "platform-libm")]
    {
        // Opaque exponent: LLVM rewrites `pow(x, 2.0)` as `x * x`, which is not what C `pow`
        // returns on every input, and matching C `pow` is the point of this build.
        base.powf(std::hint::black_box(exp))
    }
    #[cfg(not(feature = "platform-libm"))]
    {
        libm::pow(base, exp)
    }
}

/// `base` raised to `exp` in float32 (C `powf`). Only where a port must match NumPy, which
/// evaluates `float32_scalar ** 2` with `powf`: that differs from `x * x` in the last bit on
/// about 0.06% of inputs.
#[inline]
pub fn powf(base: f32, exp: f32) -> f32 {
    #[cfg(feature = "platform-libm")]
    {
        // Opaque exponent: LLVM rewrites `pow(x, 2.0)` as `x * x`, which is not what C `pow`
        // returns on every input, and matching C `pow` is the point of this build.
        base.powf(std::hint::black_box(exp))
    }
    #[cfg(not(feature = "platform-libm"))]
    {
        libm::powf(base, exp)
    }
}

/// Four-quadrant arctangent of `y / x`, in radians in [−π, π].
#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    #[cfg(feature = "platform-libm")]
    {
        y.atan2(x)
    }
    #[cfg(not(feature = "platform-libm"))]
    {
        libm::atan2(y, x)
    }
}

/// Hyperbolic tangent in float32 arithmetic only, for the network core's tanh layers: the same
/// bits on every machine and in both builds (it calls no libm), within 2 ulp of the correctly
/// rounded value (measured on a dense sweep of [−10, 10], see the tests), and free of branches
/// so that a layer's activations vectorise. libm's `tanhf` took two thirds of a PPO update.
///
/// tanh|x| = m / (m + 2) with m = expm1(2|x|); m = 2^k·expm1(r) + (2^k − 1) with
/// 2|x| = k·ln 2 + r, |r| ≤ ln 2 / 2 (Cody–Waite split of ln 2, so k·ln2_hi is exact), and
/// expm1(r) by its Taylor series to r⁸ (truncation below 2e-8 relative); below |x| = 1/8 the
/// odd Taylor series of tanh itself. |x| is capped at 9, where tanh already rounds to 1; NaN
/// passes through; the sign is restored last. Both polynomials and the scaling by 2^k are
/// evaluated with fused multiply-adds (one rounding each, the same bits with or without FMA
/// hardware; without it they are slow).
#[inline]
pub fn tanhf_vec(x: f32) -> f32 {
    let mut v = [x];
    tanhf_lanes(&mut v);
    v[0]
}

/// [`tanhf_vec`] applied in place to every element of `xs`, with the same bits per element.
///
/// Sixteen elements go through each step together, so that the long chains of dependent
/// operations of independent elements interleave; on x86-64 with FMA3 the loop is compiled
/// for it (chosen at run time).
pub fn tanhf_in_place(xs: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("fma") && std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has the features the function is compiled for.
        unsafe { tanhf_in_place_x86(xs) };
        return;
    }
    tanhf_blocks::<16>(xs)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn tanhf_in_place_x86(xs: &mut [f32]) {
    tanhf_blocks::<16>(xs)
}

#[inline(always)]
fn tanhf_blocks<const L: usize>(xs: &mut [f32]) {
    let mut blocks = xs.chunks_exact_mut(L);
    for block in &mut blocks {
        let x: &mut [f32; L] = block.try_into().expect("chunk of L");
        tanhf_lanes(x);
    }
    for v in blocks.into_remainder() {
        tanhf_lanes(std::array::from_mut(v));
    }
}

/// The body of [`tanhf_vec`], one step at a time across `L` lanes.
#[inline(always)]
fn tanhf_lanes<const L: usize>(x: &mut [f32; L]) {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    // ln 2 split: the high part has 15 significant bits, so k·LN2_HI is exact for k < 512.
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    // k = round(y / ln 2) in 0..=26 by the 1.5·2²³ trick: adding it leaves k in the low
    // mantissa bits (round to nearest even), with no float-to-int conversion, which would not
    // vectorise (Rust's `as` saturates).
    const SHIFT: f32 = 12_582_912.0;
    let a: [f32; L] = std::array::from_fn(|i| x[i].abs().min(9.0));
    let y: [f32; L] = std::array::from_fn(|i| a[i] + a[i]);
    let shifted: [f32; L] = std::array::from_fn(|i| y[i] * LOG2E + SHIFT);
    let kf: [f32; L] = std::array::from_fn(|i| shifted[i] - SHIFT);
    let r: [f32; L] = std::array::from_fn(|i| (y[i] - kf[i] * LN2_HI) - kf[i] * LN2_LO);
    // expm1(r) = r·p(r), p(r) = Σ_{i<8} rⁱ/(i+1)!, by Estrin's scheme (pairs, then pairs of
    // pairs): three dependent fused steps instead of Horner's seven, so that the latency of a
    // block is short enough for several blocks to overlap.
    const C: [f32; 8] = [
        1.0,
        0.5,
        1.0 / 6.0,
        1.0 / 24.0,
        1.0 / 120.0,
        1.0 / 720.0,
        1.0 / 5040.0,
        1.0 / 40320.0,
    ];
    let mut p = [0.0; L];
    for i in 0..L {
        let (r1, r2) = (r[i], r[i] * r[i]);
        let r4 = r2 * r2;
        let e01 = r1.mul_add(C[1], C[0]);
        let e23 = r1.mul_add(C[3], C[2]);
        let e45 = r1.mul_add(C[5], C[4]);
        let e67 = r1.mul_add(C[7], C[6]);
        let f0 = r2.mul_add(e23, e01);
        let f1 = r2.mul_add(e67, e45);
        p[i] = r4.mul_add(f1, f0);
    }
    // Plain loops, not `array::from_fn`, around every `mul_add`: an outlined closure would be
    // compiled without the caller's FMA target feature and call the software `fma`.
    let mut m = [0.0; L];
    for i in 0..L {
        let k = shifted[i].to_bits().wrapping_sub(SHIFT.to_bits());
        let two_k = f32::from_bits((k + 127) << 23);
        m[i] = two_k.mul_add(r[i] * p[i], two_k - 1.0);
    }
    // Near 0 the quotient loses a few bits; there the odd Taylor series to x¹¹ is exact to
    // f32 (the next term is below 3e-10 relative at |x| = 1/4).
    let a2: [f32; L] = std::array::from_fn(|i| a[i] * a[i]);
    let mut q = [-1382.0 / 155_925.0; L];
    for c in [62.0 / 2835.0, -17.0 / 315.0, 2.0 / 15.0, -1.0 / 3.0] {
        for i in 0..L {
            q[i] = a2[i].mul_add(q[i], c);
        }
    }
    for i in 0..L {
        // a·(1 + a²·q) = a + a³·q.
        let series = (a[i] * a2[i]).mul_add(q[i], a[i]);
        let t = if a[i] < 0.25 {
            series
        } else {
            m[i] / (m[i] + 2.0)
        };
        x[i] = if x[i].is_nan() {
            x[i]
        } else {
            t.copysign(x[i])
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn facade_agrees_with_std_to_one_ulp() {
        for i in 0..1000 {
            let x = (i as f64) * 0.0137 - 6.0;
            // libm's tanh is documented to within a few ulp, the others within one.
            let cases = [
                ("sin", sin(x), x.sin(), 1),
                ("cos", cos(x), x.cos(), 1),
                ("exp", exp(x), x.exp(), 1),
                ("tanh", tanh(x), x.tanh(), 3),
            ];
            for (name, a, b, max_ulp) in cases {
                let ulp = (a.to_bits() as i64 - b.to_bits() as i64).abs();
                assert!(ulp <= max_ulp, "{name}({x}): {a} vs {b} ({ulp} ulp)");
            }
        }
    }

    #[test]
    fn tanhf_in_place_has_the_bits_of_tanhf_vec() {
        // tanhf_vec runs the portable code (software fma on x86-64 builds without FMA3),
        // tanhf_in_place the run-time-chosen FMA3 loop where the CPU has one: the bits must
        // agree on every element, including the lanes of a partial last block.
        let xs: Vec<f32> = (0..40_003)
            .map(|i| f32::from_bits(0x3000_0000 + i * 27_001) * if i % 2 == 0 { 1.0 } else { -1.0 })
            .chain([0.0, -0.0, 0.125, -0.125, 9.0, 50.0, f32::INFINITY, f32::NAN])
            .collect();
        let mut got = xs.clone();
        tanhf_in_place(&mut got);
        for (x, g) in xs.iter().zip(&got) {
            let want = tanhf_vec(*x);
            assert!(
                want.to_bits() == g.to_bits() || (want.is_nan() && g.is_nan()),
                "tanh({x}): {g} vs {want}"
            );
        }
    }

    #[test]
    fn tanhf_vec_is_within_two_ulp_everywhere_in_minus_ten_ten() {
        let mut worst = 0i64;
        let mut bits = 0u32;
        // Every 509th float32 from +0 up to 10 (about two million, dense in every binade),
        // and its negative.
        while f32::from_bits(bits) <= 10.0 {
            let x = f32::from_bits(bits);
            for v in [x, -x] {
                let want = (f64::from(v)).tanh() as f32;
                let got = tanhf_vec(v);
                let ulp = (got.to_bits() as i64 - want.to_bits() as i64).abs();
                worst = worst.max(ulp);
                assert!(ulp <= 2, "tanh({v}): {got} vs {want} ({ulp} ulp)");
            }
            bits += 509;
        }
        assert!(worst >= 1, "suspiciously exact");
        assert!(tanhf_vec(f32::NAN).is_nan());
        assert_eq!(tanhf_vec(-0.0).to_bits(), (-0.0f32).to_bits());
        assert_eq!(tanhf_vec(f32::INFINITY), 1.0);
        assert_eq!(tanhf_vec(-50.0), -1.0);
    }
}

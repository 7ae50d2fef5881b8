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
/// bits on every machine and in both builds (it calls no libm), within 4 ulp of the correctly
/// rounded value and within 2 ulp on all but about 0.03% of inputs (measured on a dense sweep
/// of [−10, 10], see the tests), and free of branches so that a layer's activations vectorise.
/// libm's `tanhf` took two thirds of a PPO update.
///
/// tanh|x| = a·P(a²)/Q(a²) with a = min(|x|, 9), P of degree 5 and Q of degree 4: a rational
/// minimax fit of relative error 1.1e-8 on [0, 9] (`tools/fit/tanh_rational.py`); with its
/// coefficients rounded to float32 and evaluated exactly it is within 0.34 ulp, the rest of the
/// error is the float32 evaluation (two Horner chains, a product and a quotient, each rounding
/// once per step). At 9 tanh is within one ulp of 1; the result is capped at 1; NaN passes
/// through; the sign is restored last. Both polynomials
/// are evaluated with fused multiply-adds (one rounding each, the same bits with or without
/// FMA hardware; without it they are slow). It replaced an exponential-based formula that was
/// within 2 ulp everywhere but needed a range reduction and about twice the operations per
/// value: 8,192 values took 19.5 µs, this takes about 9.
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

/// Numerator coefficients of [`tanhf_vec`]'s rational, lowest degree in a² first.
const TANH_P: [f32; 6] = [
    1.0,
    1.365_204_7e-1,
    3.833_793_5e-3,
    2.733_456_9e-5,
    2.906_418e-8,
    -1.116_451_3e-11,
];
/// Denominator coefficients, lowest degree first.
const TANH_Q: [f32; 5] = [
    1.0,
    4.698_537_6e-1,
    2.711_844_8e-2,
    3.878_59e-4,
    1.241_645_1e-6,
];

/// The body of [`tanhf_vec`], one step at a time across `L` lanes.
#[inline(always)]
fn tanhf_lanes<const L: usize>(x: &mut [f32; L]) {
    // Plain loops, not `array::from_fn`, around every `mul_add`: an outlined closure would be
    // compiled without the caller's FMA target feature and call the software `fma`.
    for v in x.iter_mut() {
        // NaN propagates through the arithmetic: both caps are written as comparisons that
        // keep NaN (`f32::min` would replace it by the other operand), so no select on
        // is_nan is needed; a conditional store of the input there compiled to a masked store,
        // which is slow on some x86 cores (on this machine's EPYC it took a quarter of the
        // loop's time).
        let ax = v.abs();
        let a = if ax > 9.0 { 9.0 } else { ax };
        let s = a * a;
        // Horner rather than Estrin: with all lanes in flight the loop is no longer bound by
        // the chain's length, and Horner rounds fewer large terms (a third as many inputs
        // above 2 ulp in the sweep).
        let mut p = TANH_P[5];
        for c in [TANH_P[4], TANH_P[3], TANH_P[2], TANH_P[1], TANH_P[0]] {
            p = p.mul_add(s, c);
        }
        let mut q = TANH_Q[4];
        for c in [TANH_Q[3], TANH_Q[2], TANH_Q[1], TANH_Q[0]] {
            q = q.mul_add(s, c);
        }
        // The fit overshoots 1 by an ulp near the cap; tanh never does (and 1 − y² must stay
        // non-negative in the backward pass).
        let t = (a * p) / q;
        let t = if t > 1.0 { 1.0 } else { t };
        *v = t.copysign(*v);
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
    fn tanhf_vec_is_within_four_ulp_and_mostly_two_in_minus_ten_ten() {
        let (mut worst, mut above_two, mut n) = (0i64, 0usize, 0usize);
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
                above_two += usize::from(ulp > 2);
                n += 1;
                assert!(ulp <= 4, "tanh({v}): {got} vs {want} ({ulp} ulp)");
                assert!(got.abs() <= 1.0, "tanh({v}) = {got}");
            }
            bits += 509;
        }
        // Measured 0.026% when written; the bound leaves room for nothing systematic.
        assert!(
            above_two * 1000 < n,
            "{above_two} of {n} inputs above 2 ulp"
        );
        assert!(worst >= 1, "suspiciously exact");
        assert!(tanhf_vec(f32::NAN).is_nan());
        assert_eq!(tanhf_vec(-0.0).to_bits(), (-0.0f32).to_bits());
        assert_eq!(tanhf_vec(f32::INFINITY), 1.0);
        assert_eq!(tanhf_vec(-50.0), -1.0);
    }
}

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
}

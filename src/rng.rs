//! Seeded random streams.
//!
//! All randomness in rlbook is `ChaCha8Rng`. A run has one base seed; each component (the
//! environment, exploration, network initialisation, replay sampling, …) draws from its own
//! stream, chosen by name, so that an extra draw in one component leaves every other
//! component's numbers unchanged.

use rand::SeedableRng;
pub use rand_chacha::ChaCha8Rng;

/// The generator type used everywhere in rlbook.
pub type Rng = ChaCha8Rng;

/// FNV-1a over the component name: a fixed, platform-independent stream number.
fn stream_id(component: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in component.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The generator for `component` under base seed `seed`: the ChaCha8 key comes from `seed`,
/// the stream number from the component's name.
pub fn stream(seed: u64, component: &str) -> Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream_id(component));
    rng
}

/// The base seed of the `index`-th run of a multi-seed experiment whose first seed is `seed`.
pub fn run_seed(seed: u64, index: usize) -> u64 {
    seed.wrapping_add(index as u64)
}

/// One standard normal draw by the Box–Muller transform, through [`crate::math`] so the bits are
/// the same on every machine (`rand_distr`'s ziggurat would call the platform's `exp`/`ln`).
/// Uses two uniforms and discards the sine half.
pub fn standard_normal(rng: &mut Rng) -> f64 {
    use rand::RngExt;
    // 1 − U[0, 1) lies in (0, 1], so the logarithm is finite.
    let u1 = 1.0 - rng.random::<f64>();
    let u2 = rng.random::<f64>();
    (-2.0 * crate::math::ln(u1)).sqrt() * crate::math::cos(2.0 * std::f64::consts::PI * u2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng as _;

    #[test]
    fn streams_are_reproducible_and_independent() {
        let a: Vec<u64> = (0..4)
            .map(|_| 0)
            .scan(stream(7, "env"), |r, _| Some(r.next_u64()))
            .collect();
        let b: Vec<u64> = (0..4)
            .map(|_| 0)
            .scan(stream(7, "env"), |r, _| Some(r.next_u64()))
            .collect();
        let c: Vec<u64> = (0..4)
            .map(|_| 0)
            .scan(stream(7, "policy"), |r, _| Some(r.next_u64()))
            .collect();
        let d: Vec<u64> = (0..4)
            .map(|_| 0)
            .scan(stream(8, "env"), |r, _| Some(r.next_u64()))
            .collect();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_ne!(a, d);
    }
}

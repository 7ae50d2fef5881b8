//! Prints which arithmetic paths this CPU takes: the PPO matrix kernels and the float32 tanh use
//! FMA3 + AVX2 code when both are detected at run time, portable code otherwise. `.ci/run` runs
//! it under an emulated CPU without them to check that the emulation hides them.

fn main() {
    #[cfg(target_arch = "x86_64")]
    {
        let fma = std::arch::is_x86_feature_detected!("fma");
        let avx2 = std::arch::is_x86_feature_detected!("avx2");
        let path = if fma && avx2 { "fma-avx2" } else { "portable" };
        println!("fma={fma} avx2={avx2} path={path}");
    }
    #[cfg(not(target_arch = "x86_64"))]
    println!("path=portable");
}

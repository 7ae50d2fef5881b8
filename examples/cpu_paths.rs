//! Prints which arithmetic paths this CPU takes: the PPO matrix kernels and the float32 tanh use
//! FMA3 + AVX2 code when both are detected at run time (with the matrix kernels' column tiles in
//! 512-bit registers when AVX-512F is detected too), portable code otherwise. `.ci/run` runs it
//! under an emulated CPU without them to check that the emulation hides them.

fn main() {
    #[cfg(target_arch = "x86_64")]
    {
        let fma = std::arch::is_x86_feature_detected!("fma");
        let avx2 = std::arch::is_x86_feature_detected!("avx2");
        let avx512f = std::arch::is_x86_feature_detected!("avx512f");
        let path = match (fma && avx2, avx512f) {
            (false, _) => "portable",
            (true, false) => "fma-avx2",
            (true, true) => "fma-avx2-avx512f",
        };
        println!("fma={fma} avx2={avx2} avx512f={avx512f} path={path}");
    }
    #[cfg(not(target_arch = "x86_64"))]
    println!("path=portable");
}

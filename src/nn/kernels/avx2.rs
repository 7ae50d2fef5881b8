//! Register-blocked f32 tiles of the fused product, written with AVX2 + FMA3 intrinsics, for
//! the column tiles of [`super::gemm_sequential`] on a CPU that has both.
//!
//! The generic tiles leave the blocking to the compiler, which spends about three instructions
//! per fused multiply-add on reloading row pointers and checking bounds. Here the shape is
//! checked once per product, a tile holds up to twelve 8-wide accumulators, each `b` vector is
//! loaded once per step of `k` and each `a` element broadcast once. Every output still starts
//! from its start value and adds `a·b` for `k = 0, 1, …` with one `vfmadd` (one IEEE rounding)
//! each, exactly the order of the portable tiles, so the bits are the same.

use super::Start;
use std::arch::x86_64::{
    __m256, _mm256_broadcast_ss, _mm256_fmadd_ps, _mm256_loadu_ps, _mm256_setzero_ps,
    _mm256_storeu_ps,
};

/// Floats per AVX register.
const L: usize = 8;

/// Columns per tile: two registers.
const NT: usize = 2 * L;

/// Rows per tile of a product with several rows: 6 × 2 accumulators, 2 registers of `b` and
/// one broadcast fill the 16 AVX registers.
const RT: usize = 6;

/// Registers per row of a single-row product: eight independent accumulators cover the
/// latency of a fused multiply-add at two per cycle.
const WIDE: usize = 8;

/// The columns `0..n / 16 · 16` of `c = start + a·b` (`a` row-major `m × k`, or `k × m` when
/// `a_t`), in the order of [`super::gemm_sequential`]; returns the first column left to the
/// caller (the last `n mod 16`).
///
/// # Safety
/// The CPU must have AVX2 and FMA, and the slices must hold their shapes (`a`: `m·k`, `b`:
/// `k·n`, `c`: `m·n`, a start row: `n`), as `gemm_dispatch` asserts.
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)]
pub(super) unsafe fn column_tiles(
    start: Start<'_, f32>,
    m: usize,
    k: usize,
    n: usize,
    a: &[f32],
    a_t: bool,
    b: &[f32],
    c: &mut [f32],
) -> usize {
    debug_assert!(a.len() >= m * k && b.len() >= k * n && c.len() >= m * n);
    let tiles_end = n / NT * NT;
    let g = Geometry {
        start,
        m,
        k,
        n,
        a: a.as_ptr(),
        b: b.as_ptr(),
        c: c.as_mut_ptr(),
    };
    // SAFETY: as this function's.
    unsafe {
        if a_t {
            tiles::<true>(&g, tiles_end)
        } else {
            tiles::<false>(&g, tiles_end)
        }
    }
    tiles_end
}

/// The tiles of [`column_tiles`] for one layout of `a` (`A_T`: `a` is `k × m`).
///
/// # Safety
/// As [`column_tiles`]; `tiles_end ≤ n` is a multiple of 16.
#[target_feature(enable = "avx2,fma")]
unsafe fn tiles<const A_T: bool>(g: &Geometry<'_>, tiles_end: usize) {
    let m = g.m;
    let kc = if A_T { KC_TRANSPOSED } else { KC };
    let mut ks = Steps {
        k0: 0,
        len: g.k.min(kc),
    };
    // SAFETY (every call below): rows r..r + R < m, columns j0..j0 + V·8 ≤ tiles_end ≤ n and
    // steps k0..k0 + len ≤ k, so each tile reads and writes inside the shapes the caller
    // guarantees.
    unsafe {
        loop {
            let mut j0 = 0;
            if m == 1 {
                while j0 + WIDE * L <= tiles_end {
                    tile::<A_T, 1, WIDE>(g, 0, j0, ks);
                    j0 += WIDE * L;
                }
            }
            while j0 < tiles_end {
                let mut r = 0;
                while r + RT <= m {
                    tile::<A_T, RT, 2>(g, r, j0, ks);
                    r += RT;
                }
                match m - r {
                    0 => {}
                    1 => tile::<A_T, 1, 2>(g, r, j0, ks),
                    2 => tile::<A_T, 2, 2>(g, r, j0, ks),
                    3 => tile::<A_T, 3, 2>(g, r, j0, ks),
                    4 => tile::<A_T, 4, 2>(g, r, j0, ks),
                    _ => tile::<A_T, 5, 2>(g, r, j0, ks),
                }
                j0 += NT;
            }
            ks.k0 += ks.len;
            if ks.k0 >= g.k {
                break;
            }
            ks.len = (g.k - ks.k0).min(kc);
        }
    }
}

/// Steps of `k` per pass over the tiles: a long sum (a weight gradient over a batch of 1,200)
/// is cut into passes whose rows of `a` and `b` stay in the L2 cache. Between passes each sum
/// is stored to `c` and loaded back, which rounds nothing.
const KC: usize = 256;

/// Steps of `k` per pass when `a` is given transposed (a weight gradient): a tile's `a`
/// elements then lie one cache line apart per step, and 32 steps of a 128-row `a` (16 KB)
/// stay in the L1 cache beside `b`'s across the tiles of a pass. 128 × 1,200 × 128 ran about
/// 30% faster than with 256 steps; the products with fewer rows were no slower.
const KC_TRANSPOSED: usize = 32;

/// The steps `k0..k0 + len` of one pass.
#[derive(Clone, Copy)]
struct Steps {
    k0: usize,
    len: usize,
}

/// A product's operands as pointers and strides, checked once by [`column_tiles`].
struct Geometry<'a> {
    start: Start<'a, f32>,
    m: usize,
    k: usize,
    n: usize,
    a: *const f32,
    b: *const f32,
    c: *mut f32,
}

/// Rows `r..r + R`, columns `j0..j0 + 8·V` of `c`, held in `R·V` registers over the whole sum.
///
/// # Safety
/// AVX2 and FMA; the rows and columns lie inside the product's shape.
#[inline]
#[target_feature(enable = "avx2,fma")]
unsafe fn tile<const A_T: bool, const R: usize, const V: usize>(
    g: &Geometry<'_>,
    r: usize,
    j0: usize,
    ks: Steps,
) {
    // Element (r, kk) of the logical m × k operand is at `r·si + kk·sk`.
    let (si, sk) = if A_T { (1, g.m) } else { (g.k, 1) };
    // SAFETY: the caller keeps rows r..r + R and columns j0..j0 + 8·V inside the shapes that
    // `column_tiles`' caller guarantees, so every pointer below stays inside its slice.
    unsafe {
        let mut acc = [[_mm256_setzero_ps(); V]; R];
        let c = g.c.add(r * g.n + j0);
        // Only the first pass starts from the product's start; later ones continue the sums.
        let start = if ks.k0 == 0 { g.start } else { Start::Current };
        match start {
            Start::Current => {
                for (i, row) in acc.iter_mut().enumerate() {
                    for (v, x) in row.iter_mut().enumerate() {
                        *x = _mm256_loadu_ps(c.add(i * g.n + v * L));
                    }
                }
            }
            Start::Zero => {}
            Start::Row(bias) => {
                let p = bias.as_ptr().add(j0);
                for row in acc.iter_mut() {
                    for (v, x) in row.iter_mut().enumerate() {
                        *x = _mm256_loadu_ps(p.add(v * L));
                    }
                }
            }
        }
        // Plain loops, not `array::from_fn`: a closure that is not inlined would be compiled
        // without this function's target features.
        let mut rows = [g.a; R];
        for (i, p) in rows.iter_mut().enumerate() {
            *p = g.a.add((r + i) * si + ks.k0 * sk);
        }
        let mut pb = g.b.add(ks.k0 * g.n + j0);
        let mut off = 0;
        // Two steps of k per trip, in order: half the loop's bookkeeping per multiply-add.
        for _ in 0..ks.len / 2 {
            step(&mut acc, &rows, off, pb);
            step(&mut acc, &rows, off + sk, pb.add(g.n));
            off += 2 * sk;
            // Past the last row of `b` after the last trip, never read: `wrapping_add`.
            pb = pb.wrapping_add(2 * g.n);
        }
        if ks.len % 2 == 1 {
            step(&mut acc, &rows, off, pb);
        }
        for (i, row) in acc.iter().enumerate() {
            for (v, x) in row.iter().enumerate() {
                _mm256_storeu_ps(c.add(i * g.n + v * L), *x);
            }
        }
    }
}

/// One step of `k`: `acc[i][v] += a[i]·b[v]`, with `a[i]` at `rows[i] + off` and the `V`
/// vectors of `b` at `pb`.
///
/// # Safety
/// AVX2 and FMA; the pointers are inside the tile's operands.
#[inline]
#[target_feature(enable = "avx2,fma")]
unsafe fn step<const R: usize, const V: usize>(
    acc: &mut [[__m256; V]; R],
    rows: &[*const f32; R],
    off: usize,
    pb: *const f32,
) {
    // SAFETY: the caller's.
    unsafe {
        let mut bv = [_mm256_setzero_ps(); V];
        for (v, x) in bv.iter_mut().enumerate() {
            *x = _mm256_loadu_ps(pb.add(v * L));
        }
        for i in 0..R {
            let av = _mm256_broadcast_ss(&*rows[i].add(off));
            for v in 0..V {
                acc[i][v] = _mm256_fmadd_ps(av, bv[v], acc[i][v]);
            }
        }
    }
}

//! The matrix-product kernel of the network core, with a fixed order of every sum.
//!
//! Floating-point addition is not associative, so a result is only reproducible if the order in
//! which each sum is formed is part of the code. The kernels spell that order out in plain
//! scalar arithmetic: whatever the compiler vectorises (it may process several *independent*
//! outputs at once), each output is the same sequence of roundings on every machine, for every
//! tile size and remainder path (the f32 register tiles of `avx2` and `avx512`, written with
//! intrinsics for FMA3 + AVX2 and for AVX-512F CPUs, keep that same sequence per output). Two accumulations exist
//! ([`Accumulate`]): separate multiply and add, and fused multiply-add, whose single rounding is
//! defined by IEEE 754 and so is the same whether an FMA instruction (picked at run time) or
//! the software `fma` computes it.

use super::Scalar;

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;
mod narrow;
#[cfg(target_arch = "x86_64")]
mod register_tiles;

/// Columns per register tile of the products.
const NT: usize = 16;

/// Columns per tile of a single-row fused product.
const WIDE_FUSED: usize = 4 * NT;

/// Columns per tile of a single-row separate product (and of a fused one's last columns).
const WIDE_SEPARATE: usize = 2 * NT;

/// How each product is added into an output.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Accumulate {
    /// `c ← c + a·b` with two roundings (the product, then the sum): plain IEEE arithmetic,
    /// the same bits on every machine at the same speed.
    #[default]
    Separate,
    /// `c ← fma(a, b, c)`, one rounding (IEEE 754 fused multiply-add). Fused multiply-add is
    /// correctly rounded by definition, so the bits are the same on every machine too; where
    /// the CPU has FMA units (x86-64 with FMA3, every aarch64) it runs at about twice the
    /// speed of [`Accumulate::Separate`], elsewhere it falls back to the much slower software
    /// `fma`.
    Fused,
}

/// How the left operand `a` of a product is laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Layout {
    /// Row-major `m × k`.
    Rows,
    /// Row-major `k × m` (the transpose of the logical operand).
    Transposed,
}

/// What each output of a product starts from before its terms are added.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Start<'a, T> {
    /// Its current value in `c` (accumulate).
    Current,
    /// +0, whatever `c` holds: the same bits as zeroing `c` first, without the pass over it.
    Zero,
    /// `row[j]` for every row of column `j` (a dense layer's bias, `row.len() == n`): the same
    /// bits as filling `c` with copies of `row` first.
    Row(&'a [T]),
}

/// `c[r][j] = start + Σ_k a[r][k] · b[k][j]` for `r < m`, `j < n`, with `a` row-major `m × k`,
/// `b` row-major `k × n` and `c` row-major `m × n`, each product added as `acc` says;
/// [`Start::Current`] starts from the value in `c`, i.e. `c += a·b`.
///
/// Order, fixed by the shape and the same on every path: with more than one column (or
/// `k > 512`), each `c[r][j]` starts from `start` and adds the products for `k = 0, 1, …` one
/// at a time (four- and two-row tiles, the odd last row, the columns left over after the
/// 16-wide tiles); with one column (a one-output layer), the products are summed in eight
/// interleaved partial sums, `k mod 8`, added pairwise and then to `start` (see
/// `kernels::narrow`), so that the output is not one chain of dependent additions. A dense layer's forward pass (`a` = inputs, `b` = weights stored
/// input-major, from the bias), its input gradient (`a` = output gradients, `b` = weights
/// transposed, from zero) and its bias gradient (`a` = a row of ones) use this kernel, its
/// weight gradient [`gemm_at_acc`]. Outputs along `j` are independent and vectorise without
/// changing any sum.
///
/// # Panics
/// If a slice is shorter than its shape, or a [`Start::Row`] does not have `n` elements.
#[allow(clippy::too_many_arguments)]
pub fn gemm_from<T: Scalar>(
    acc: Accumulate,
    start: Start<'_, T>,
    m: usize,
    k: usize,
    n: usize,
    a: &[T],
    b: &[T],
    c: &mut [T],
) {
    let p = Product {
        start,
        m,
        k,
        n,
        a,
        la: Layout::Rows,
        b,
    };
    gemm_dispatch(acc, p, c);
}

/// `c[r][j] += Σ_k a[k][r] · b[k][j]`: [`gemm_from`] from [`Start::Current`] with the left
/// operand given transposed (`a` row-major `k × m`), every output adding its terms one at a
/// time in increasing `k` whatever its shape (the outputs along `r` are many and contiguous
/// in `a`, so they vectorise as they are). The weight gradient of a dense layer is this
/// product with `a` = the layer's inputs (`batch × inputs`) and `b` = its output gradients, so
/// it needs no transposed copy of the inputs.
pub fn gemm_at_acc<T: Scalar>(
    acc: Accumulate,
    m: usize,
    k: usize,
    n: usize,
    a: &[T],
    b: &[T],
    c: &mut [T],
) {
    let p = Product {
        start: Start::Current,
        m,
        k,
        n,
        a,
        la: Layout::Transposed,
        b,
    };
    gemm_dispatch(acc, p, c);
}

/// The operands of one product, handed down the dispatch unchanged.
#[derive(Clone, Copy)]
struct Product<'a, T> {
    start: Start<'a, T>,
    m: usize,
    k: usize,
    n: usize,
    a: &'a [T],
    la: Layout,
    b: &'a [T],
}

fn gemm_dispatch<T: Scalar>(acc: Accumulate, p: Product<'_, T>, c: &mut [T]) {
    assert!(
        p.a.len() >= p.m * p.k && p.b.len() >= p.k * p.n && c.len() >= p.m * p.n,
        "gemm: shapes"
    );
    if let Start::Row(row) = p.start {
        assert_eq!(row.len(), p.n, "gemm: start row");
    }
    let arith = match acc {
        Accumulate::Separate => crate::cost::Arith::Separate,
        Accumulate::Fused => crate::cost::Arith::Fused,
    };
    crate::cost::add_product(arith, p.m, p.k, p.n, p.la == Layout::Transposed);
    match acc {
        Accumulate::Separate => gemm_body::<T, false, false>(p, c),
        Accumulate::Fused => {
            #[cfg(target_arch = "x86_64")]
            if has_fma3_avx2() {
                // SAFETY: the CPU has the features the function is compiled for.
                unsafe { gemm_fused_x86(p, c) };
                return;
            }
            gemm_body::<T, true, false>(p, c)
        }
    }
}

#[cfg(target_arch = "x86_64")]
fn has_fma3_avx2() -> bool {
    std::arch::is_x86_feature_detected!("fma") && std::arch::is_x86_feature_detected!("avx2")
}

/// Whether the f32 column tiles run in 512-bit registers ([`avx512`]) on this CPU: it has
/// AVX-512F besides FMA3 and AVX2. (valgrind's emulated CPU reports no AVX-512, so instruction
/// counts are taken on the AVX2 tiles.)
#[cfg(target_arch = "x86_64")]
fn has_avx512f() -> bool {
    std::arch::is_x86_feature_detected!("avx512f")
}

/// The code [`Accumulate::Fused`] products run on this CPU, picked at run time:
/// `"x86-64 FMA3+AVX2"` (with its f32 column tiles in 256-bit registers), `"x86-64
/// FMA3+AVX2, AVX-512F tiles"` (the same code with the f32 column tiles in 512-bit registers)
/// or `"portable"` (the compiler's code for the target's baseline, with the software `fma`
/// where the target has no fused instruction). Every path gives the same bits; instruction
/// counts and timings are comparable only between runs on the same path.
pub fn fused_kernel_path() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    if has_fma3_avx2() {
        return if has_avx512f() {
            "x86-64 FMA3+AVX2, AVX-512F tiles"
        } else {
            "x86-64 FMA3+AVX2"
        };
    }
    "portable"
}

/// The fused kernel compiled for FMA3 + AVX2, so that `mul_add` becomes one instruction and
/// the column loops vectorise with it, with the f32 column tiles of [`avx512`] or [`avx2`]
/// (the bits are those of any correctly rounded `fma`).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn gemm_fused_x86<T: Scalar>(p: Product<'_, T>, c: &mut [T]) {
    gemm_body::<T, true, true>(p, c)
}

/// `s` as f32 elements when `T` is f32.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn as_f32<T: Scalar>(s: &[T]) -> Option<&[f32]> {
    (std::any::TypeId::of::<T>() == std::any::TypeId::of::<f32>()).then(|| {
        // SAFETY: T is f32, so the slice is a slice of f32 of the same length.
        unsafe { std::slice::from_raw_parts(s.as_ptr().cast::<f32>(), s.len()) }
    })
}

/// `s` as mutable f32 elements when `T` is f32.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn as_f32_mut<T: Scalar>(s: &mut [T]) -> Option<&mut [f32]> {
    (std::any::TypeId::of::<T>() == std::any::TypeId::of::<f32>()).then(|| {
        // SAFETY: T is f32, so the slice is a slice of f32 of the same length, borrowed
        // exclusively for as long as `s` is.
        unsafe { std::slice::from_raw_parts_mut(s.as_mut_ptr().cast::<f32>(), s.len()) }
    })
}

/// `acc + x·y`, fused or not.
#[inline(always)]
fn mac<T: Scalar, const FUSED: bool>(acc: T, x: T, y: T) -> T {
    if FUSED {
        x.mul_add(y, acc)
    } else {
        acc + x * y
    }
}

/// The product on the portable tiles, or with `X86` (only ever set inside
/// [`gemm_fused_x86`], after the CPU's features were detected) on the f32 tiles of [`avx512`]
/// or [`avx2`].
#[inline(always)]
fn gemm_body<T: Scalar, const FUSED: bool, const X86: bool>(p: Product<'_, T>, c: &mut [T]) {
    let Product {
        start,
        m,
        k,
        n,
        a,
        la,
        b,
    } = p;
    if la == Layout::Rows {
        gemm_layout::<T, FUSED, false, X86>(start, m, k, n, a, b, c)
    } else {
        gemm_layout::<T, FUSED, true, X86>(start, m, k, n, a, b, c)
    }
}

/// The kernel for `a` row-major `m × k` (`A_T` false) or row-major `k × m` (`A_T` true): a
/// row-major product of [`narrow::MAX_N`] column in the split order of [`narrow`],
/// every other product in sequence ([`gemm_sequential`]).
#[inline(always)]
fn gemm_layout<T: Scalar, const FUSED: bool, const A_T: bool, const X86: bool>(
    start: Start<'_, T>,
    m: usize,
    k: usize,
    n: usize,
    a: &[T],
    b: &[T],
    c: &mut [T],
) {
    if !A_T && narrow::takes(k, n) {
        narrow::gemm::<T, FUSED>(start, m, k, n, &a[..m * k], &b[..k * n], c);
    } else {
        gemm_sequential::<T, FUSED, A_T, X86>(start, m, k, n, a, b, c)
    }
}

/// Every output summed one term after another, in increasing `k`; one instance per layout so
/// that each walks `a` with plain iterators.
#[inline(always)]
fn gemm_sequential<T: Scalar, const FUSED: bool, const A_T: bool, const X86: bool>(
    start: Start<'_, T>,
    m: usize,
    k: usize,
    n: usize,
    a: &[T],
    b: &[T],
    c: &mut [T],
) {
    if A_T && n == 1 && !matches!(start, Start::Row(_)) {
        // c (m × 1) += aᵀ·b with a given k × m is, in memory, the 1 × m row c += bᵀ·a: the
        // same terms in the same order per output, but through the 16-wide column tiles, where
        // the outputs vectorise, instead of the narrow path below. (A single-output head's
        // weight gradient.)
        gemm_sequential::<T, FUSED, false, X86>(start, 1, k, m, b, a, c);
        return;
    }
    if A_T && n < NT && m >= NT && !matches!(start, Start::Row(_)) {
        // A few columns and many rows (a narrow head's weight gradient, 128 × 2 over a batch
        // of 1,200): below, each column would be one pass over all of `a` with a single
        // chain of additions per eight rows. Its transpose cᵀ (n × m) += bᵀ·a, with b read as
        // the transposed left operand, has the rows along the 16-wide column tiles instead:
        // the same terms, fma(a, b, s) = fma(b, a, s), in the same order per output.
        let mut ct = vec![T::ZERO; n * m];
        if matches!(start, Start::Current) {
            transpose(&c[..m * n], m, n, &mut ct);
        }
        gemm_sequential::<T, FUSED, true, X86>(start, n, k, m, b, a, &mut ct);
        transpose(&ct, n, m, &mut c[..m * n]);
        return;
    }
    if !A_T && n > 1 && n < NT && m >= NT {
        // The same shape with `a` row-major (a narrow head's forward pass over a batch,
        // 64 × 64 × 2 in DQN's update): with `a` transposed first, the transposed product
        // above, from the start values laid out as cᵀ (a start row is a start value per
        // column of c, i.e. per row of cᵀ).
        let mut at = vec![T::ZERO; m * k];
        transpose(&a[..m * k], m, k, &mut at);
        let mut ct = vec![T::ZERO; n * m];
        let from = match start {
            Start::Current => {
                transpose(&c[..m * n], m, n, &mut ct);
                Start::Current
            }
            Start::Zero => Start::Zero,
            Start::Row(row) => {
                for (col, &v) in ct.chunks_exact_mut(m).zip(row) {
                    col.fill(v);
                }
                Start::Current
            }
        };
        gemm_sequential::<T, FUSED, true, X86>(from, n, k, m, b, &at, &mut ct);
        transpose(&ct, n, m, &mut c[..m * n]);
        return;
    }
    let a = &a[..m * k];
    let b = &b[..k * n];
    // The starting value of output (r, j).
    let init = |c: &[T], r: usize, j: usize| match start {
        Start::Current => c[r * n + j],
        Start::Zero => T::ZERO,
        Start::Row(row) => row[j],
    };
    // Element (r, kk) of the logical m × k operand.
    let at = |r: usize, kk: usize| if A_T { a[kk * m + r] } else { a[r * k + kk] };
    let mut j0 = 0;
    #[cfg(target_arch = "x86_64")]
    if X86
        && FUSED
        && let (Some(a32), Some(b32), Some(c32)) = (as_f32(a), as_f32(b), as_f32_mut(c))
    {
        let start32 = match start {
            Start::Current => Start::Current,
            Start::Zero => Start::Zero,
            Start::Row(row) => Start::Row(as_f32(row).expect("T is f32")),
        };
        // SAFETY: X86 is set only inside `gemm_fused_x86`, which runs after detecting AVX2
        // and FMA (and AVX-512F is detected here); `gemm_dispatch` asserted the shapes (and
        // `a`, `b` are cut to them).
        j0 = unsafe {
            if has_avx512f() {
                avx512::column_tiles(start32, m, k, n, a32, A_T, b32, c32)
            } else {
                avx2::column_tiles(start32, m, k, n, a32, A_T, b32, c32)
            }
        };
    }
    if m == 1 {
        // A single row (a per-step forward pass, a matrix-vector product) has only one output
        // row to interleave: 16 columns would be two or four chains of dependent additions,
        // bound by their latency. Several tiles' worth of columns at once give eight
        // independent chains (as many as the registers hold: 64 f32 in AVX2 registers when
        // fused, 32 in SSE2 registers when not); each output still adds its terms in the same
        // order.
        if FUSED {
            while j0 + WIDE_FUSED <= n {
                row_tile::<T, FUSED, A_T, 1, WIDE_FUSED>(start, m, k, n, a, b, c, 0, j0);
                j0 += WIDE_FUSED;
            }
        }
        while j0 + WIDE_SEPARATE <= n {
            row_tile::<T, FUSED, A_T, 1, WIDE_SEPARATE>(start, m, k, n, a, b, c, 0, j0);
            j0 += WIDE_SEPARATE;
        }
    }
    while j0 + NT <= n {
        // Rows in tiles of four when fused (a fused multiply-add has a latency of several
        // cycles, and four rows of 16 give enough independent sums to cover it), of two when
        // not (two rows by 16 columns of f32 fill half of the SSE2 register file); then the
        // rows left over one or two at a time. Every tile adds the same terms in the same
        // order, so the tiling changes no bits.
        let mut r = 0;
        if FUSED {
            while r + 4 <= m {
                row_tile::<T, FUSED, A_T, 4, NT>(start, m, k, n, a, b, c, r, j0);
                r += 4;
            }
        }
        while r + 2 <= m {
            row_tile::<T, FUSED, A_T, 2, NT>(start, m, k, n, a, b, c, r, j0);
            r += 2;
        }
        if r < m {
            row_tile::<T, FUSED, A_T, 1, NT>(start, m, k, n, a, b, c, r, j0);
        }
        j0 += NT;
    }
    // Remaining columns (fewer than one tile): same order per output. Eight rows at a time
    // interleave eight independent sums, so a narrow product (a one-output head, n = 1) is
    // not bound by the latency of one chain of additions.
    if j0 < n {
        const RT: usize = 8;
        let mut r0 = 0;
        while r0 + RT <= m {
            for j in j0..n {
                let mut acc = [T::ZERO; RT];
                for i in 0..RT {
                    acc[i] = init(c, r0 + i, j);
                }
                for (kk, brow) in b.chunks_exact(n).enumerate() {
                    let bv = brow[j];
                    for i in 0..RT {
                        acc[i] = mac::<T, FUSED>(acc[i], at(r0 + i, kk), bv);
                    }
                }
                for i in 0..RT {
                    c[(r0 + i) * n + j] = acc[i];
                }
            }
            r0 += RT;
        }
        for r in r0..m {
            // The row's last columns all at once: one after another, a single row (a
            // per-step policy head, two or three outputs) waits out its chains' latencies one
            // by one.
            let row: &mut [T] = &mut c[r * n..(r + 1) * n];
            let at_r = |kk: usize| at(r, kk);
            match n - j0 {
                1 => last_columns::<T, FUSED, 1>(start, n, j0, b, at_r, row),
                2 => last_columns::<T, FUSED, 2>(start, n, j0, b, at_r, row),
                3 => last_columns::<T, FUSED, 3>(start, n, j0, b, at_r, row),
                4 => last_columns::<T, FUSED, 4>(start, n, j0, b, at_r, row),
                5 => last_columns::<T, FUSED, 5>(start, n, j0, b, at_r, row),
                6 => last_columns::<T, FUSED, 6>(start, n, j0, b, at_r, row),
                7 => last_columns::<T, FUSED, 7>(start, n, j0, b, at_r, row),
                w => {
                    for j in j0..n {
                        let mut s = init(row, 0, j);
                        for (kk, brow) in b.chunks_exact(n).enumerate() {
                            s = mac::<T, FUSED>(s, at_r(kk), brow[j]);
                        }
                        row[j] = s;
                    }
                    debug_assert!(w < NT);
                }
            }
        }
    }
}

/// Columns `j0..j0 + W` (the last of the row, `j0 + W = n`) of one output row `row` of
/// `start + a·b`: `W` independent sums stepped together, each adding its terms
/// `a(kk)·b[kk][j]` in increasing `kk`, as [`gemm_sequential`] adds them one column at a time.
#[inline(always)]
fn last_columns<T: Scalar, const FUSED: bool, const W: usize>(
    start: Start<'_, T>,
    n: usize,
    j0: usize,
    b: &[T],
    a: impl Fn(usize) -> T,
    row: &mut [T],
) {
    let mut acc = [T::ZERO; W];
    for j in 0..W {
        acc[j] = match start {
            Start::Current => row[j0 + j],
            Start::Zero => T::ZERO,
            Start::Row(r) => r[j0 + j],
        };
    }
    for (kk, brow) in b.chunks_exact(n).enumerate() {
        let x = a(kk);
        let bv: &[T; W] = brow[j0..j0 + W].try_into().unwrap();
        for j in 0..W {
            acc[j] = mac::<T, FUSED>(acc[j], x, bv[j]);
        }
    }
    row[j0..j0 + W].copy_from_slice(&acc);
}

/// Rows `r..r + R`, columns `j0..j0 + W` of `c`: `c[r + i][j0 + j] += a(r + i, kk)·b[kk][j0 + j]`
/// for `kk = 0, 1, …` in order, held in registers for the whole sum.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn row_tile<T: Scalar, const FUSED: bool, const A_T: bool, const R: usize, const W: usize>(
    start: Start<'_, T>,
    m: usize,
    k: usize,
    n: usize,
    a: &[T],
    b: &[T],
    c: &mut [T],
    r: usize,
    j0: usize,
) {
    // Plain loops, not `array::from_fn`, wherever a `mul_add` is involved: an outlined
    // closure would be compiled without the FMA target feature of the caller.
    let mut acc: [[T; W]; R] = match start {
        Start::Current => std::array::from_fn(|i| {
            c[(r + i) * n + j0..(r + i) * n + j0 + W]
                .try_into()
                .unwrap()
        }),
        Start::Zero => [[T::ZERO; W]; R],
        Start::Row(row) => [row[j0..j0 + W].try_into().unwrap(); R],
    };
    if A_T {
        for (col, brow) in a.chunks_exact(m).zip(b.chunks_exact(n)) {
            let col: &[T; R] = col[r..r + R].try_into().unwrap();
            tile_step::<T, FUSED, R, W>(&mut acc, col, brow[j0..j0 + W].try_into().unwrap());
        }
    } else if R == 2 {
        // The common tile of the separate kernel, spelt out: the general form below compiles
        // to a slower loop here.
        let (a0s, a1s) = (&a[r * k..(r + 1) * k], &a[(r + 1) * k..(r + 2) * k]);
        for ((&a0, &a1), brow) in a0s.iter().zip(a1s).zip(b.chunks_exact(n)) {
            let brow: &[T; W] = brow[j0..j0 + W].try_into().unwrap();
            for j in 0..W {
                acc[0][j] = mac::<T, FUSED>(acc[0][j], a0, brow[j]);
                acc[1][j] = mac::<T, FUSED>(acc[1][j], a1, brow[j]);
            }
        }
    } else {
        let rows: [&[T]; R] = std::array::from_fn(|i| &a[(r + i) * k..(r + i + 1) * k]);
        let mut cols = rows.map(|row| row.iter());
        for brow in b.chunks_exact(n) {
            let av: [T; R] = std::array::from_fn(|i| *cols[i].next().unwrap());
            tile_step::<T, FUSED, R, W>(&mut acc, &av, brow[j0..j0 + W].try_into().unwrap());
        }
    }
    for (i, row) in acc.iter().enumerate() {
        c[(r + i) * n + j0..(r + i) * n + j0 + W].copy_from_slice(row);
    }
}

/// One `kk` of a tile: `acc[i][j] += av[i]·brow[j]`.
#[inline(always)]
fn tile_step<T: Scalar, const FUSED: bool, const R: usize, const W: usize>(
    acc: &mut [[T; W]; R],
    av: &[T; R],
    brow: &[T; W],
) {
    for i in 0..R {
        for j in 0..W {
            acc[i][j] = mac::<T, FUSED>(acc[i][j], av[i], brow[j]);
        }
    }
}

/// Writes the transpose of the row-major `rows × cols` matrix `x` into `out` (`cols × rows`,
/// `rows · cols` elements).
pub fn transpose<T: Scalar>(x: &[T], rows: usize, cols: usize, out: &mut [T]) {
    assert_eq!(x.len(), rows * cols, "transpose: shape");
    assert_eq!(out.len(), rows * cols, "transpose: output shape");
    if rows == 1 || cols == 1 {
        // A vector is its own transpose in memory.
        out.copy_from_slice(x);
        return;
    }
    // Blocks of 4 × 4 (register shuffles for f32 on x86-64, see `Scalar::transpose_4x4`),
    // then the edges element by element: one store per element was the cost before.
    let (rb, cb) = (rows / 4 * 4, cols / 4 * 4);
    for r0 in (0..rb).step_by(4) {
        for c0 in (0..cb).step_by(4) {
            T::transpose_4x4(&x[r0 * cols + c0..], cols, &mut out[c0 * rows + r0..], rows);
        }
    }
    for r in 0..rows {
        let from = if r < rb { cb } else { 0 };
        for c in from..cols {
            out[c * rows + r] = x[r * cols + c];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(
        m: usize,
        k: usize,
        n: usize,
        a: &[f64],
        b: &[f64],
        c0: &[f64],
        fused: bool,
    ) -> Vec<f64> {
        let mut c = c0.to_vec();
        for r in 0..m {
            for j in 0..n {
                for kk in 0..k {
                    let (x, y, s) = (a[r * k + kk], b[kk * n + j], c[r * n + j]);
                    c[r * n + j] = if fused { x.mul_add(y, s) } else { s + x * y };
                }
            }
        }
        c
    }

    /// The order [`gemm_from`] promises: [`naive`] for wide products, the split sums of
    /// [`narrow`] for narrow ones.
    fn rows_reference(
        m: usize,
        k: usize,
        n: usize,
        a: &[f64],
        b: &[f64],
        c0: &[f64],
        fused: bool,
    ) -> Vec<f64> {
        if !narrow::takes(k, n) {
            return naive(m, k, n, a, b, c0, fused);
        }
        let mut c = c0.to_vec();
        for r in 0..m {
            for j in 0..n {
                let col: Vec<f64> = (0..k).map(|kk| b[kk * n + j]).collect();
                c[r * n + j] =
                    narrow::reference(&a[r * k..(r + 1) * k], &col, c0[r * n + j], fused);
            }
        }
        c
    }

    #[test]
    fn every_product_counts_two_flops_per_term_of_its_kind() {
        use crate::cost::{Account, Arith, charge};
        let (m, k, n) = (5, 3, 7);
        let (a, b) = (vec![1.0f32; m * k], vec![1.0f32; k * n]);
        let mut c = vec![0.0f32; m * n];
        let acct = Account::new();
        charge(Some(&acct), || {
            gemm_from(Accumulate::Fused, Start::Zero, m, k, n, &a, &b, &mut c);
            gemm_at_acc(
                Accumulate::Separate,
                k,
                m,
                n,
                &a,
                &c.clone(),
                &mut vec![0.0; k * n],
            );
            gemm_from(
                Accumulate::Separate,
                Start::Current,
                m,
                k,
                n,
                &a,
                &b,
                &mut c,
            );
        });
        assert_eq!(acct.flops(Arith::Fused), (2 * m * k * n) as u64);
        assert_eq!(
            acct.flops(Arith::Separate),
            (2 * k * m * n + 2 * m * k * n) as u64
        );
    }

    #[test]
    fn gemm_matches_its_order_bit_for_bit_on_every_path() {
        // Sizes that hit the 2-row tile, the odd-row tile, the column remainder with its
        // eight-row blocks and its leftover rows (one to seven columns stepped together, more
        // one by one); the narrow products' row blocks, single
        // rows and remainders of k; a narrow product too long for the narrow path.
        for &(m, k, n) in &[
            (7, 67, 3),
            (5, 13, 4),
            (64, 64, 2),
            (9, 8, 1),
            (2, 3, 1),
            (3, 600, 2),
            (6, 17, 5),
            (1, 3, 2),
            (1, 9, 64),
            (1, 7, 250),
            (3, 6, 100),
            (100, 5, 1),
            (3, 5, 17),
            (4, 4, 64),
            (5, 64, 33),
            (64, 7, 16),
            (64, 64, 1),
            (19, 5, 18),
            (1, 256, 3),
            (3, 40, 23),
            (20, 9, 3),
            (2, 11, 24),
            (1, 5, 15),
        ] {
            let a: Vec<f64> = (0..m * k)
                .map(|i| ((i * 37 % 11) as f64 - 5.0) / 3.0)
                .collect();
            let b: Vec<f64> = (0..k * n)
                .map(|i| ((i * 53 % 13) as f64 - 6.0) / 7.0)
                .collect();
            let c0: Vec<f64> = (0..m * n).map(|i| (i % 5) as f64 / 9.0).collect();
            for fused in [false, true] {
                let acc = if fused {
                    Accumulate::Fused
                } else {
                    Accumulate::Separate
                };
                let want = rows_reference(m, k, n, &a, &b, &c0, fused);
                let mut c = c0.clone();
                gemm_from(acc, Start::Current, m, k, n, &a, &b, &mut c);
                assert!(c.iter().zip(&want).all(|(x, y)| x.to_bits() == y.to_bits()));
                // The same product with `a` handed over transposed: in sequence, whatever
                // the shape.
                let mut at = vec![0.0; m * k];
                transpose(&a, m, k, &mut at);
                let mut c = c0.clone();
                gemm_at_acc(acc, m, k, n, &at, &b, &mut c);
                let sequential = naive(m, k, n, &a, &b, &c0, fused);
                assert!(
                    c.iter()
                        .zip(&sequential)
                        .all(|(x, y)| x.to_bits() == y.to_bits())
                );
                // Starting from +0 or from a bias row is starting from a c filled with them,
                // whatever c held.
                let bias: Vec<f64> = (0..n).map(|j| j as f64 * 0.3 - 1.0).collect();
                let filled: Vec<f64> = (0..m * n).map(|i| bias[i % n]).collect();
                for (start, c_init) in
                    [(Start::Zero, vec![0.0; m * n]), (Start::Row(&bias), filled)]
                {
                    let want = rows_reference(m, k, n, &a, &b, &c_init, fused);
                    let mut c = vec![f64::NAN; m * n];
                    gemm_from(acc, start, m, k, n, &a, &b, &mut c);
                    assert!(c.iter().zip(&want).all(|(x, y)| x.to_bits() == y.to_bits()));
                }
                // The portable fused path (no FMA3 dispatch) gives the same bits.
                if fused {
                    let mut c = c0.clone();
                    let p = Product {
                        start: Start::Current,
                        m,
                        k,
                        n,
                        a: &a,
                        la: Layout::Rows,
                        b: &b,
                    };
                    gemm_body::<f64, true, false>(p, &mut c);
                    assert!(c.iter().zip(&want).all(|(x, y)| x.to_bits() == y.to_bits()));
                }
            }
        }
    }

    #[test]
    fn narrow_f32_products_are_split_sums_on_the_dispatched_path() {
        // A value head's shape over a batch and at one step, and a remainder of k.
        for (m, k, n) in [(64, 256, 1), (1, 64, 1), (13, 61, 1)] {
            let a: Vec<f32> = (0..m * k)
                .map(|i| ((i * 37 % 101) as f32 - 50.0) / 31.0)
                .collect();
            let b: Vec<f32> = (0..k * n)
                .map(|i| ((i * 53 % 97) as f32 - 48.0) / 17.0)
                .collect();
            let bias: Vec<f32> = (0..n).map(|j| j as f32 * 0.3 - 1.0).collect();
            let mut c = vec![f32::NAN; m * n];
            gemm_from(
                Accumulate::Fused,
                Start::Row(&bias),
                m,
                k,
                n,
                &a,
                &b,
                &mut c,
            );
            let mut differs = false;
            for r in 0..m {
                for j in 0..n {
                    let mut s = [0.0f32; narrow::LANES];
                    let mut one_by_one = bias[j];
                    for kk in 0..k {
                        let (x, y) = (a[r * k + kk], b[kk * n + j]);
                        s[kk % narrow::LANES] = x.mul_add(y, s[kk % narrow::LANES]);
                        one_by_one = x.mul_add(y, one_by_one);
                    }
                    let want = bias[j]
                        + (((s[0] + s[1]) + (s[2] + s[3])) + ((s[4] + s[5]) + (s[6] + s[7])));
                    assert_eq!(
                        c[r * n + j].to_bits(),
                        want.to_bits(),
                        "{m}x{k}x{n} ({r}, {j})"
                    );
                    differs |= want != one_by_one;
                }
            }
            // Sums of 61 to 256 terms in another order round differently somewhere, or this
            // is not the split order.
            assert!(differs || m < 3, "{m}x{k}x{n}");
        }
    }

    #[test]
    fn fused_f32_kernel_matches_scalar_fma_and_differs_from_separate() {
        let (m, k, n) = (6, 64, 33);
        let a: Vec<f32> = (0..m * k)
            .map(|i| ((i * 37 % 101) as f32 - 50.0) / 31.0)
            .collect();
        let b: Vec<f32> = (0..k * n)
            .map(|i| ((i * 53 % 97) as f32 - 48.0) / 17.0)
            .collect();
        let c0: Vec<f32> = (0..m * n).map(|i| (i % 5) as f32 / 9.0).collect();
        let (mut fused, mut separate) = (c0.clone(), c0.clone());
        gemm_from(
            Accumulate::Fused,
            Start::Current,
            m,
            k,
            n,
            &a,
            &b,
            &mut fused,
        );
        gemm_from(
            Accumulate::Separate,
            Start::Current,
            m,
            k,
            n,
            &a,
            &b,
            &mut separate,
        );
        for r in 0..m {
            for j in 0..n {
                let mut s = c0[r * n + j];
                for kk in 0..k {
                    s = a[r * k + kk].mul_add(b[kk * n + j], s);
                }
                assert_eq!(s.to_bits(), fused[r * n + j].to_bits(), "({r}, {j})");
            }
        }
        // Rounding once instead of twice must show somewhere in 198 sums of 64 terms, or the
        // fused path is not fused.
        assert!(fused.iter().zip(&separate).any(|(x, y)| x != y));
    }

    /// The f32 operands of an `m × k × n` product for the tile tests: `a` (and its transpose),
    /// `b`, a current `c` and a bias row, none of whose sums are exact in f32.
    struct F32Operands {
        a: Vec<f32>,
        at: Vec<f32>,
        b: Vec<f32>,
        c0: Vec<f32>,
        bias: Vec<f32>,
    }

    fn f32_operands(m: usize, k: usize, n: usize) -> F32Operands {
        let a: Vec<f32> = (0..m * k)
            .map(|i| ((i * 37 % 101) as f32 - 50.0) / 31.0)
            .collect();
        let mut at = vec![0.0; m * k];
        transpose(&a, m, k, &mut at);
        F32Operands {
            a,
            at,
            b: (0..k * n)
                .map(|i| ((i * 53 % 97) as f32 - 48.0) / 17.0)
                .collect(),
            c0: (0..m * n).map(|i| (i % 7) as f32 / 9.0 - 0.3).collect(),
            bias: (0..n).map(|j| j as f32 * 0.3 - 1.0).collect(),
        }
    }

    #[test]
    fn fused_f32_tiles_add_every_term_in_order_on_every_shape() {
        // On FMA3 + AVX2 CPUs these run the register tiles of `avx2`: the six-row tiles and
        // every leftover row count (1 to 5), the single-row 64-wide tiles and their leftover
        // 16-wide tiles, the columns after the tiles (1 to 7 stepped together, 8 or more one
        // by one), sums cut into passes (256 steps, 32 with `a` transposed), both
        // layouts of `a` (and a transposed `a` with many rows and few columns, which runs
        // as its transpose) and every start.
        let shapes = [
            (1, 3, 128),
            (1, 130, 80),
            (1, 5, 16),
            (1, 7, 66),
            (6, 3, 16),
            (7, 9, 32),
            (8, 13, 48),
            (9, 2, 17),
            (10, 21, 64),
            (11, 128, 16),
            (13, 5, 130),
            (17, 1, 35),
            (12, 40, 2),
            (1, 520, 64),
            (7, 600, 32),
            (13, 300, 17),
            (1, 256, 3),
            (3, 40, 23),
            (2, 11, 24),
            (1, 5, 15),
            (128, 300, 2),
            (40, 33, 3),
            (16, 5, 15),
            (64, 64, 2),
            (17, 3, 9),
        ];
        for (m, k, n) in shapes {
            let F32Operands { a, at, b, c0, bias } = f32_operands(m, k, n);
            let from = |start: Start<'_, f32>, r: usize, j: usize| match start {
                Start::Current => c0[r * n + j],
                Start::Zero => 0.0,
                Start::Row(row) => row[j],
            };
            for start in [Start::Current, Start::Zero, Start::Row(&bias)] {
                let mut c = c0.clone();
                gemm_from(Accumulate::Fused, start, m, k, n, &a, &b, &mut c);
                let mut ct = c0.clone();
                let transposed = start == Start::Current;
                if transposed {
                    gemm_at_acc(Accumulate::Fused, m, k, n, &at, &b, &mut ct);
                }
                for r in 0..m {
                    for j in 0..n {
                        let mut s = from(start, r, j);
                        for kk in 0..k {
                            s = a[r * k + kk].mul_add(b[kk * n + j], s);
                        }
                        let got = c[r * n + j];
                        assert_eq!(
                            got.to_bits(),
                            s.to_bits(),
                            "{m}x{k}x{n} {start:?} ({r}, {j})"
                        );
                        if transposed {
                            let got = ct[r * n + j];
                            assert_eq!(got.to_bits(), s.to_bits(), "aᵀ {m}x{k}x{n} ({r}, {j})");
                        }
                    }
                }
            }
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn both_register_tile_widths_add_every_term_in_order() {
        // Each width the CPU has, called directly (the dispatch picks only the widest): every
        // column group of the 512-bit tiles (64, 32 and 16 wide, alone and after each other),
        // the single-row tiles (128 wide in 512-bit registers) with what is left after them,
        // leftover rows 1 to 5, passes of k and both layouts of `a`. Columns past the last
        // multiple of 16 are the caller's and must be left as they were.
        type Tiles = unsafe fn(
            Start<'_, f32>,
            usize,
            usize,
            usize,
            &[f32],
            bool,
            &[f32],
            &mut [f32],
        ) -> usize;
        let mut widths: Vec<(&str, Tiles)> = Vec::new();
        if has_fma3_avx2() {
            widths.push(("avx2", avx2::column_tiles));
        }
        if has_fma3_avx2() && has_avx512f() {
            widths.push(("avx512", avx512::column_tiles));
        }
        let shapes = [
            (1, 5, 16),
            (1, 7, 144),
            (1, 9, 240),
            (1, 300, 64),
            (4, 64, 64),
            (6, 3, 48),
            (7, 9, 96),
            (11, 13, 112),
            (12, 40, 17),
            (13, 70, 80),
            (64, 3, 64),
            (9, 600, 32),
            (128, 64, 64),
        ];
        for (name, tiles) in widths {
            for (m, k, n) in shapes {
                let F32Operands { a, at, b, c0, bias } = f32_operands(m, k, n);
                for start in [Start::Current, Start::Zero, Start::Row(&bias)] {
                    for a_t in [false, true] {
                        let mut c = c0.clone();
                        let left = if a_t { &at } else { &a };
                        // SAFETY: the CPU has the features of `tiles` (detected above) and
                        // the slices hold their shapes.
                        let end = unsafe { tiles(start, m, k, n, left, a_t, &b, &mut c) };
                        assert_eq!(end, n / 16 * 16, "{name} {m}x{k}x{n}");
                        for r in 0..m {
                            for j in 0..n {
                                let want = if j < end {
                                    let mut s = match start {
                                        Start::Current => c0[r * n + j],
                                        Start::Zero => 0.0,
                                        Start::Row(row) => row[j],
                                    };
                                    for kk in 0..k {
                                        s = a[r * k + kk].mul_add(b[kk * n + j], s);
                                    }
                                    s
                                } else {
                                    c0[r * n + j]
                                };
                                assert_eq!(
                                    c[r * n + j].to_bits(),
                                    want.to_bits(),
                                    "{name} {m}x{k}x{n} aᵀ {a_t} {start:?} ({r}, {j})"
                                );
                            }
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn transpose_moves_every_element_on_every_shape() {
        for (rows, cols) in [(1, 1), (4, 4), (5, 7), (8, 3), (3, 64), (64, 64), (66, 9)] {
            let x: Vec<f64> = (0..rows * cols).map(|v| v as f64).collect();
            let x32: Vec<f32> = x.iter().map(|&v| v as f32).collect();
            let (mut t, mut t32) = (vec![0.0; rows * cols], vec![0.0; rows * cols]);
            transpose(&x, rows, cols, &mut t);
            transpose(&x32, rows, cols, &mut t32);
            for r in 0..rows {
                for c in 0..cols {
                    assert_eq!(t[c * rows + r], x[r * cols + c], "{rows}x{cols} ({r}, {c})");
                    assert_eq!(t32[c * rows + r], x32[r * cols + c], "f32 {rows}x{cols}");
                }
            }
        }
    }

    #[test]
    fn transpose_round_trips() {
        let x: Vec<f64> = (0..12).map(f64::from).collect();
        let (mut t, mut back) = (vec![0.0; 12], vec![0.0; 12]);
        transpose(&x, 3, 4, &mut t);
        assert_eq!(t[1], x[4]);
        transpose(&t, 4, 3, &mut back);
        assert_eq!(back, x);
    }
}

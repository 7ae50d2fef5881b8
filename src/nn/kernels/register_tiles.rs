//! The register-blocked f32 column tiles of [`super::gemm_sequential`], written once for every
//! x86-64 vector width: [`register_tiles!`] expands to a module's `column_tiles` given its
//! vector type and the handful of intrinsics it needs, so that the AVX2 and the AVX-512 tiles
//! are the same code and cannot drift apart in the order of their sums.
//!
//! The generic tiles leave the blocking to the compiler, which spends about three instructions
//! per fused multiply-add on reloading row pointers and checking bounds. Here the shape is
//! checked once per product, a tile holds its outputs in registers over a whole pass of `k`,
//! each `b` vector is loaded once per step of `k` and each `a` element broadcast once. Every
//! output still starts from its start value and adds `a·b` for `k = 0, 1, …` with one
//! `vfmadd` (one IEEE rounding) each, exactly the order of the portable tiles, so the bits are
//! the same at every width.

/// Expands, inside a module that defines `Vector` (a vector of `L` f32), `L`, and the
/// `#[target_feature]` helpers `zero`, `load`, `store`, `splat` and `fmadd` for `$feature`, to
/// that module's `column_tiles` (and its private tiles):
/// - `rows`: rows per tile of a product with several rows;
/// - `wide`: registers per tile of a single-row product (independent accumulators enough to
///   cover the latency of a fused multiply-add on two pipes);
/// - `widths`: the registers per row of the column tiles, widest first, ending at one register
///   group that divides 16 columns.
macro_rules! register_tiles {
    (feature: $feature:literal, rows: $rows:literal, wide: $wide:literal, widths: [$($v:literal),+]) => {
        use super::Start;

        /// Columns the caller's tiles are cut into: this module covers `0..n / 16 · 16`.
        const NT: usize = 16;

        /// Rows per tile of a product with several rows.
        const RT: usize = $rows;

        /// Registers per row of a single-row product's tiles.
        const WIDE: usize = $wide;

        /// The columns `0..n / 16 · 16` of `c = start + a·b` (`a` row-major `m × k`, or
        /// `k × m` when `a_t`), in the order of [`super::gemm_sequential`]; returns the first
        /// column left to the caller (the last `n mod 16`).
        ///
        /// # Safety
        /// The CPU must have the module's features, and the slices must hold their shapes
        /// (`a`: `m·k`, `b`: `k·n`, `c`: `m·n`, a start row: `n`), as `gemm_dispatch` asserts.
        #[target_feature(enable = $feature)]
        #[allow(clippy::too_many_arguments)]
        pub(in crate::nn::kernels) unsafe fn column_tiles(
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
                    passes::<true>(&g, tiles_end)
                } else {
                    passes::<false>(&g, tiles_end)
                }
            }
            tiles_end
        }

        /// The passes over `k` of [`column_tiles`] for one layout of `a` (`A_T`: `a` is
        /// `k × m`).
        ///
        /// # Safety
        /// As [`column_tiles`]; `tiles_end ≤ n` is a multiple of 16.
        #[target_feature(enable = $feature)]
        unsafe fn passes<const A_T: bool>(g: &Geometry<'_>, tiles_end: usize) {
            let kc = if A_T { KC_TRANSPOSED } else { KC };
            let mut ks = Steps {
                k0: 0,
                len: g.k.min(kc),
            };
            // SAFETY (every call below): rows r..r + R < m, columns j0..j0 + V·L ≤
            // tiles_end ≤ n and steps k0..k0 + len ≤ k, so each tile reads and writes inside
            // the shapes the caller guarantees.
            unsafe {
                loop {
                    let mut j0 = 0;
                    if g.m == 1 {
                        while j0 + WIDE * L <= tiles_end {
                            tile::<A_T, 1, WIDE>(g, 0, j0, ks);
                            j0 += WIDE * L;
                        }
                    }
                    $( j0 = columns::<A_T, $v>(g, j0, tiles_end, ks); )+
                    debug_assert_eq!(j0, tiles_end);
                    ks.k0 += ks.len;
                    if ks.k0 >= g.k {
                        break;
                    }
                    ks.len = (g.k - ks.k0).min(kc);
                }
            }
        }

        /// The tiles `V·L` columns wide from column `j0` while they fit before `end`, every
        /// row in tiles of [`RT`] rows and one of the rows left over; returns the first column
        /// not covered.
        ///
        /// # Safety
        /// As [`passes`].
        #[inline]
        #[target_feature(enable = $feature)]
        unsafe fn columns<const A_T: bool, const V: usize>(
            g: &Geometry<'_>,
            mut j0: usize,
            end: usize,
            ks: Steps,
        ) -> usize {
            // SAFETY: the caller's; the tiles stay inside rows 0..m and columns j0..end.
            unsafe {
                while j0 + V * L <= end {
                    let mut r = 0;
                    while r + RT <= g.m {
                        tile::<A_T, RT, V>(g, r, j0, ks);
                        r += RT;
                    }
                    rows_left::<A_T, V>(g, r, j0, ks);
                    j0 += V * L;
                }
            }
            j0
        }

        /// The last `m − r < RT` rows of a column tile, as one tile.
        ///
        /// # Safety
        /// As [`columns`].
        #[inline]
        #[target_feature(enable = $feature)]
        unsafe fn rows_left<const A_T: bool, const V: usize>(
            g: &Geometry<'_>,
            r: usize,
            j0: usize,
            ks: Steps,
        ) {
            // SAFETY: the caller's.
            unsafe {
                match g.m - r {
                    0 => {}
                    1 => tile::<A_T, 1, V>(g, r, j0, ks),
                    2 => tile::<A_T, 2, V>(g, r, j0, ks),
                    3 => tile::<A_T, 3, V>(g, r, j0, ks),
                    4 => tile::<A_T, 4, V>(g, r, j0, ks),
                    _ => tile::<A_T, 5, V>(g, r, j0, ks),
                }
            }
        }

        /// Steps of `k` per pass over the tiles: a long sum (a weight gradient over a batch of
        /// 1,200) is cut into passes whose rows of `a` and `b` stay in the L2 cache. Between
        /// passes each sum is stored to `c` and loaded back, which rounds nothing.
        const KC: usize = 256;

        /// Steps of `k` per pass when `a` is given transposed (a weight gradient): a tile's
        /// `a` elements then lie one cache line apart per step, and 32 steps of a 128-row `a`
        /// (16 KB) stay in the L1 cache beside `b`'s across the tiles of a pass. With AVX2,
        /// 128 × 1,200 × 128 ran about 30% faster than with 256 steps; the products with fewer
        /// rows were no slower.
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

        /// Rows `r..r + R`, columns `j0..j0 + L·V` of `c`, held in `R·V` registers over the
        /// whole pass.
        ///
        /// # Safety
        /// The module's features; the rows and columns lie inside the product's shape.
        #[inline]
        #[target_feature(enable = $feature)]
        unsafe fn tile<const A_T: bool, const R: usize, const V: usize>(
            g: &Geometry<'_>,
            r: usize,
            j0: usize,
            ks: Steps,
        ) {
            // Element (r, kk) of the logical m × k operand is at `r·si + kk·sk`.
            let (si, sk) = if A_T { (1, g.m) } else { (g.k, 1) };
            // SAFETY: the caller keeps rows r..r + R and columns j0..j0 + L·V inside the
            // shapes that `column_tiles`' caller guarantees, so every pointer below stays
            // inside its slice.
            unsafe {
                let mut acc = [[zero(); V]; R];
                let c = g.c.add(r * g.n + j0);
                // Only the first pass starts from the product's start; later ones continue
                // the sums.
                let start = if ks.k0 == 0 { g.start } else { Start::Current };
                match start {
                    Start::Current => {
                        for (i, row) in acc.iter_mut().enumerate() {
                            for (v, x) in row.iter_mut().enumerate() {
                                *x = load(c.add(i * g.n + v * L));
                            }
                        }
                    }
                    Start::Zero => {}
                    Start::Row(bias) => {
                        let p = bias.as_ptr().add(j0);
                        for row in acc.iter_mut() {
                            for (v, x) in row.iter_mut().enumerate() {
                                *x = load(p.add(v * L));
                            }
                        }
                    }
                }
                // Plain loops, not `array::from_fn`: a closure that is not inlined would be
                // compiled without this function's target features.
                let mut rows = [g.a; R];
                for (i, p) in rows.iter_mut().enumerate() {
                    *p = g.a.add((r + i) * si + ks.k0 * sk);
                }
                let mut pb = g.b.add(ks.k0 * g.n + j0);
                let mut off = 0;
                // Two steps of k per trip, in order: half the loop's bookkeeping per
                // multiply-add.
                for _ in 0..ks.len / 2 {
                    step(&mut acc, &rows, off, pb);
                    step(&mut acc, &rows, off + sk, pb.add(g.n));
                    off += 2 * sk;
                    // Past the last row of `b` after the last trip, never read:
                    // `wrapping_add`.
                    pb = pb.wrapping_add(2 * g.n);
                }
                if ks.len % 2 == 1 {
                    step(&mut acc, &rows, off, pb);
                }
                for (i, row) in acc.iter().enumerate() {
                    for (v, x) in row.iter().enumerate() {
                        store(c.add(i * g.n + v * L), *x);
                    }
                }
            }
        }

        /// One step of `k`: `acc[i][v] += a[i]·b[v]`, with `a[i]` at `rows[i] + off` and the
        /// `V` vectors of `b` at `pb`.
        ///
        /// # Safety
        /// The module's features; the pointers are inside the tile's operands.
        #[inline]
        #[target_feature(enable = $feature)]
        unsafe fn step<const R: usize, const V: usize>(
            acc: &mut [[Vector; V]; R],
            rows: &[*const f32; R],
            off: usize,
            pb: *const f32,
        ) {
            // SAFETY: the caller's.
            unsafe {
                let mut bv = [zero(); V];
                for (v, x) in bv.iter_mut().enumerate() {
                    *x = load(pb.add(v * L));
                }
                for i in 0..R {
                    let av = splat(rows[i].add(off));
                    for v in 0..V {
                        acc[i][v] = fmadd(av, bv[v], acc[i][v]);
                    }
                }
            }
        }
    };
}

pub(super) use register_tiles;

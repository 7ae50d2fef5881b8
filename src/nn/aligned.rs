//! A fixed-length buffer whose first element starts a cache line.
//!
//! A network's parameters are the right operand of every per-step forward pass: each step of
//! a single-row product loads a row of weights in 32-byte AVX vectors. From an allocation at
//! an arbitrary 16-byte offset, every other such load spans two cache lines, which measured
//! 14–22% slower for the chapter's 128 × 128 and 256 × 256 weights than loads from a
//! 64-byte boundary. `Vec<f32>` promises only 4-byte alignment, so the buffer over-allocates
//! by one cache line and starts where the line starts. The layouts of the chapter's networks
//! then put every weight matrix on a boundary too (their widths are multiples of 16 floats).
//! The backward pass's scratch rows (the layer's error signal and the transposed weights) are
//! the right operands of its products and sit on boundaries too: from a 16-byte offset the
//! weight gradient 128 × 1,200 × 128 measured 52–54 GFLOP/s, aligned 66.

use std::ops::{Deref, DerefMut};

/// Bytes of the boundary the first element is placed on.
pub const ALIGN: usize = 64;

/// `len` elements of `T` in one allocation, the first at an address divisible by [`ALIGN`]
/// (for any `T` whose size divides 64, as f32 and f64). Reads and writes as a slice; cloning
/// aligns the copy anew.
pub struct Aligned<T> {
    buf: Vec<T>,
    off: usize,
    len: usize,
}

impl<T: Copy> Aligned<T> {
    /// `len` copies of `x`.
    pub fn filled(x: T, len: usize) -> Self {
        let size = std::mem::size_of::<T>();
        assert!(
            size > 0 && ALIGN.is_multiple_of(size),
            "element size {size} does not divide {ALIGN}"
        );
        // Never grown or shrunk after this, so the buffer never moves.
        let buf = vec![x; len + ALIGN / size];
        let off = (ALIGN - buf.as_ptr() as usize % ALIGN) % ALIGN / size;
        Aligned { buf, off, len }
    }

    /// Sets the length to `len`, like `Vec::resize`: elements past the old length become `x`,
    /// the first `min(len, old length)` keep their values. Reallocates (aligned, with room to
    /// double) only when `len` exceeds the room of the allocation.
    pub fn resize(&mut self, len: usize, x: T) {
        if self.off + len > self.buf.len() {
            let mut grown = Self::filled(x, len.max(2 * self.len));
            grown[..self.len].copy_from_slice(self);
            grown.len = len;
            *self = grown;
        } else {
            if len > self.len {
                self.buf[self.off + self.len..self.off + len].fill(x);
            }
            self.len = len;
        }
    }

    /// Sets the length to `len` for a caller that overwrites every element: within the
    /// allocation's room the elements keep whatever values they held (never uninitialised,
    /// since the whole allocation was filled when made), so no pass over memory is spent on a
    /// fill; beyond it, as [`Aligned::resize`] with `x`.
    pub fn resize_to_overwrite(&mut self, len: usize, x: T) {
        if self.off + len > self.buf.len() {
            self.resize(len, x);
        } else {
            self.len = len;
        }
    }

    /// Appends a copy of `xs`.
    pub fn extend_from_slice(&mut self, xs: &[T]) {
        if let Some(&x) = xs.first() {
            let old = self.len;
            self.resize(old + xs.len(), x);
            self[old..].copy_from_slice(xs);
        }
    }

    /// Sets the length to zero, keeping the allocation.
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// A copy of `xs`.
    pub fn from_slice(xs: &[T]) -> Self {
        let mut out = match xs.first() {
            Some(&x) => Self::filled(x, xs.len()),
            None => {
                return Aligned {
                    buf: Vec::new(),
                    off: 0,
                    len: 0,
                };
            }
        };
        out.copy_from_slice(xs);
        out
    }
}

impl<T> Default for Aligned<T> {
    /// Empty, without an allocation.
    fn default() -> Self {
        Aligned {
            buf: Vec::new(),
            off: 0,
            len: 0,
        }
    }
}

impl<T> Deref for Aligned<T> {
    type Target = [T];
    fn deref(&self) -> &[T] {
        &self.buf[self.off..self.off + self.len]
    }
}

impl<T> DerefMut for Aligned<T> {
    fn deref_mut(&mut self) -> &mut [T] {
        &mut self.buf[self.off..self.off + self.len]
    }
}

impl<T: Copy> Clone for Aligned<T> {
    fn clone(&self) -> Self {
        Self::from_slice(self)
    }
}

impl<T: std::fmt::Debug> std::fmt::Debug for Aligned<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.deref().fmt(f)
    }
}

impl<T: PartialEq> PartialEq for Aligned<T> {
    fn eq(&self, other: &Self) -> bool {
        self.deref() == other.deref()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn starts_on_the_boundary_and_holds_its_elements() {
        for len in [0, 1, 7, 16, 1000] {
            let mut a = Aligned::filled(1.5f32, len);
            assert_eq!(a.len(), len);
            if len > 0 {
                assert_eq!(a.as_ptr() as usize % ALIGN, 0, "len {len}");
            }
            assert!(a.iter().all(|&x| x == 1.5));
            for (i, x) in a.iter_mut().enumerate() {
                *x = i as f32;
            }
            let b = a.clone();
            assert_eq!(a, b);
            if len > 0 {
                assert_eq!(b.as_ptr() as usize % ALIGN, 0, "clone of len {len}");
                assert_eq!(b[len - 1], (len - 1) as f32);
            }
            // Grown past its room, shrunk, grown within it: the values of Vec::resize, and
            // aligned throughout.
            let mut g = Aligned::default();
            let mut v = Vec::new();
            for (n, x) in [
                (len, 0.5f32),
                (3 * len + 5, 2.0),
                (1, 3.0),
                (len + 2, 4.0),
                (0, 5.0),
            ] {
                g.resize(n, x);
                v.resize(n, x);
                assert_eq!(&g[..], &v[..]);
                if n > 0 {
                    assert_eq!(g.as_ptr() as usize % ALIGN, 0, "resized to {n}");
                }
            }
            g.resize_to_overwrite(len + 1, 9.0);
            assert_eq!(g.len(), len + 1);
            assert_eq!(g.as_ptr() as usize % ALIGN, 0);
            g.clear();
            g.extend_from_slice(&[1.0, 2.0]);
            g.extend_from_slice(&[]);
            g.extend_from_slice(&[3.0]);
            assert_eq!(&g[..], &[1.0, 2.0, 3.0]);
            g.clear();
            assert!(g.is_empty());
            let d = Aligned::from_slice(&[2.0f64, 3.0, 4.0]);
            assert_eq!(&d[..], &[2.0, 3.0, 4.0]);
            assert_eq!(d.as_ptr() as usize % ALIGN, 0);
        }
    }
}

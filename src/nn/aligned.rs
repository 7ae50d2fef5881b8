//! A fixed-length buffer whose first element starts a cache line.
//!
//! A network's parameters are the right operand of every per-step forward pass: each step of
//! a single-row product loads a row of weights in 32-byte AVX vectors. From an allocation at
//! an arbitrary 16-byte offset, every other such load spans two cache lines, which measured
//! 14–22% slower for the chapter's 128 × 128 and 256 × 256 weights than loads from a
//! 64-byte boundary. `Vec<f32>` promises only 4-byte alignment, so the buffer over-allocates
//! by one cache line and starts where the line starts. The layouts of the chapter's networks
//! then put every weight matrix on a boundary too (their widths are multiples of 16 floats).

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
            let d = Aligned::from_slice(&[2.0f64, 3.0, 4.0]);
            assert_eq!(&d[..], &[2.0, 3.0, 4.0]);
            assert_eq!(d.as_ptr() as usize % ALIGN, 0);
        }
    }
}

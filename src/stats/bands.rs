//! Per-step bands over runs ([`super::curve_bands`]) computed as the runs arrive, without
//! holding every run's curve in memory.
//!
//! The band's standard deviation is the two-pass one of [`super::std_dev`] (the mean first,
//! then the squared deviations from it), which a running update would not reproduce bit for
//! bit. So each curve is appended to an anonymous temporary file as it arrives while the sums
//! for the means are kept, and [`CurveBands::finish`] reads the curves back for the second
//! pass: memory holds two numbers per step, not one per step and run.

use super::Interval;
use crate::report::spool::SpoolFile;
use crate::{Error, Result};
use std::io::{BufReader, BufWriter, Read, Write};

/// The per-step mean and 95% normal interval over runs, fed one run's curve at a time.
#[derive(Debug)]
pub struct CurveBands {
    sums: Vec<f64>,
    shortest: Option<usize>,
    runs: usize,
    file: SpoolFile,
    out: BufWriter<std::fs::File>,
}

/// The value a float sum starts from: whatever [`Iterator::sum`] starts from, so that adding
/// the runs one at a time gives the same bits as summing a column.
fn zero() -> f64 {
    std::iter::empty::<f64>().sum()
}

fn spool_error(e: std::io::Error) -> Error {
    Error::io(std::env::temp_dir(), e)
}

impl CurveBands {
    /// No runs yet.
    pub fn new() -> Result<CurveBands> {
        let file = SpoolFile::new()?;
        let out = BufWriter::new(file.appender()?);
        Ok(CurveBands {
            sums: Vec::new(),
            shortest: None,
            runs: 0,
            file,
            out,
        })
    }

    /// Adds one run's curve (runs are taken in the order they are pushed, as the rows of
    /// [`super::curve_bands`]'s argument).
    pub fn push(&mut self, curve: &[f64]) -> Result<()> {
        self.out
            .write_all(&(curve.len() as u64).to_le_bytes())
            .map_err(spool_error)?;
        for (t, &x) in curve.iter().enumerate() {
            self.out.write_all(&x.to_le_bytes()).map_err(spool_error)?;
            if t == self.sums.len() {
                self.sums.push(zero());
            }
            self.sums[t] += x;
        }
        self.shortest = Some(self.shortest.map_or(curve.len(), |s| s.min(curve.len())));
        self.runs += 1;
        Ok(())
    }

    /// The number of runs pushed.
    pub fn runs(&self) -> usize {
        self.runs
    }

    /// The bands over the steps every run reached: bit for bit
    /// [`super::curve_bands`] of the pushed curves.
    pub fn finish(mut self) -> Result<Vec<Interval>> {
        self.out.flush().map_err(spool_error)?;
        let len = self.shortest.unwrap_or(0);
        let n = self.runs as f64;
        let means: Vec<f64> = self.sums[..len].iter().map(|s| s / n).collect();
        let mut ss = vec![zero(); len];
        let mut input = BufReader::new(self.file.reader());
        let mut word = [0u8; 8];
        for _ in 0..self.runs {
            input.read_exact(&mut word).map_err(spool_error)?;
            let steps = u64::from_le_bytes(word) as usize;
            for t in 0..steps {
                input.read_exact(&mut word).map_err(spool_error)?;
                if t < len {
                    let d = f64::from_le_bytes(word) - means[t];
                    ss[t] += d * d;
                }
            }
        }
        Ok(means
            .iter()
            .zip(&ss)
            .map(|(&m, &s)| {
                let sd = if self.runs < 2 {
                    0.0
                } else {
                    (s / (self.runs - 1) as f64).sqrt()
                };
                let se = sd / n.sqrt();
                Interval {
                    mean: m,
                    low: m - 1.96 * se,
                    high: m + 1.96 * se,
                }
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    fn bits(bands: &[Interval]) -> Vec<[u64; 3]> {
        bands
            .iter()
            .map(|b| [b.mean.to_bits(), b.low.to_bits(), b.high.to_bits()])
            .collect()
    }

    #[test]
    fn streamed_bands_are_the_bits_of_the_two_pass_bands() {
        let mut rng = crate::rng::stream(7, "bands");
        for (runs, steps) in [(0, 5), (1, 4), (2, 3), (7, 50), (40, 9)] {
            let curves: Vec<Vec<f64>> = (0..runs)
                .map(|r| {
                    // Uneven lengths and signed zeros: the bands cover the shortest run.
                    let len = steps + (r % 3);
                    (0..len)
                        .map(|_| match rng.random_range(0..10) {
                            0 => -0.0,
                            1 => 1e9,
                            _ => rng.random::<f64>() * 200.0 - 150.0,
                        })
                        .collect()
                })
                .collect();
            let mut b = CurveBands::new().unwrap();
            for c in &curves {
                b.push(c).unwrap();
            }
            assert_eq!(b.runs(), runs);
            assert_eq!(
                bits(&b.finish().unwrap()),
                bits(&super::super::curve_bands(&curves)),
                "{runs} runs"
            );
        }
    }
}

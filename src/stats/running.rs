//! Welford's running mean and variance.

/// Running mean and (population) variance of a stream of values, updated one value at a time
/// with Welford's numerically stable recurrence.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Welford {
    /// Number of values seen.
    pub count: u64,
    /// Mean of the values seen (0 before any).
    pub mean: f64,
    m2: f64,
}

impl Welford {
    /// Adds one value.
    pub fn push(&mut self, x: f64) {
        self.count += 1;
        let d = x - self.mean;
        self.mean += d / self.count as f64;
        self.m2 += d * (x - self.mean);
    }

    /// Population variance of the values seen (0 before two values).
    pub fn variance(&self) -> f64 {
        if self.count < 2 {
            0.0
        } else {
            self.m2 / self.count as f64
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_two_pass_formula() {
        let xs = [3.0, 1.0, 4.0, 1.0, 5.0, 9.0, 2.0, 6.0];
        let mut w = Welford::default();
        xs.iter().for_each(|&x| w.push(x));
        let m = xs.iter().sum::<f64>() / 8.0;
        let var = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / 8.0;
        assert!((w.mean - m).abs() < 1e-15 && (w.variance() - var).abs() < 1e-12);
    }
}

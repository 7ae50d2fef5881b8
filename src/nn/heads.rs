//! Policy heads: distributions over actions parameterised by a network's output row, with
//! log-probabilities, entropies and their gradients with respect to that row.
//!
//! Every head works on one row (one state) at a time; a batch is a loop over rows. The
//! distribution's arithmetic is done in f64 whatever the network's element type `T`, so a
//! head adds no rounding of its own beyond the final conversion of the gradient to `T`. Every
//! transcendental goes through [`crate::math`].
//!
//! # API
//!
//! - [`SquashedGaussian`] (the chapter's REINFORCE actor): a row `[u_0..u_d, v_0..v_d]` gives
//!   mean μ = s·tanh(u) and standard deviation σ = softplus(v) + σ_min
//!   ([`SquashedGaussian::CHAPTER`]: s = 2, σ_min = 1e-5), independent per action dimension.
//!   [`SquashedGaussian::mean_std`], [`SquashedGaussian::sample`],
//!   [`SquashedGaussian::log_prob_entropy`], [`SquashedGaussian::backward`].
//! - [`DiagGaussian`] (SB3's PPO): the row is the mean itself, the log standard deviations
//!   are a separate state-independent parameter vector. [`DiagGaussian::sample`],
//!   [`DiagGaussian::log_prob`], [`DiagGaussian::entropy`], [`DiagGaussian::backward`]
//!   (gradients for the mean row and, accumulated, for the log-std vector).
//! - [`StateDependentNoise`] (SB3's gSDE, which rl-baselines3-zoo's A2C on Pendulum-v1 uses):
//!   the row is the mean, the noise is the policy's last hidden features times a sampled
//!   exploration matrix. [`StateDependentNoise::sample_matrix`], [`StateDependentNoise::noise`],
//!   [`StateDependentNoise::log_prob_entropy`], [`StateDependentNoise::backward`].
//! - [`Categorical`] over logits: [`Categorical::probs`], [`Categorical::sample`],
//!   [`Categorical::log_prob_entropy`], [`Categorical::backward`]; an optional ε inside the
//!   entropy's logarithm reproduces the chapter's `-Σ p·log(p + 1e-10)`.
//!
//! Backward functions take the upstream gradients `g_logp = dL/d log π(a|s)` and
//! `g_ent = dL/dH` of a scalar loss L and **add** dL/d(row) into `dout`, so that several
//! terms (or several heads sharing a trunk) accumulate; zero `dout` yourself between steps.
//! Log-probabilities and entropies of multi-dimensional actions are sums over dimensions (as
//! SB3's `sum_independent_dims`; PyTorch's `Normal` returns per-dimension values, which for
//! the chapter's one-dimensional torque is the same number).

use super::Scalar;
use crate::math;
use crate::rng::Rng;
use crate::rng::standard_normal;
use rand::RngExt;

/// ln √(2π): the normal density's constant.
const LN_SQRT_2PI: f64 = 0.918_938_533_204_672_8;

/// PyTorch's `F.softplus(x)` (β = 1, threshold 20): ln(1 + eˣ), and x itself above 20, where
/// the two agree to double precision.
pub fn softplus(x: f64) -> f64 {
    if x > 20.0 {
        x
    } else {
        math::ln_1p(math::exp(x))
    }
}

/// The derivative of [`softplus`]: the logistic sigmoid eˣ/(1 + eˣ), and 1 above the threshold
/// (as PyTorch's `softplus_backward`).
pub fn softplus_grad(x: f64) -> f64 {
    if x > 20.0 {
        1.0
    } else {
        let z = math::exp(x);
        z / (z + 1.0)
    }
}

/// The log-density of N(μ, σ²) at `a` (PyTorch's `Normal.log_prob`):
/// −(a − μ)²/(2σ²) − ln σ − ln √(2π).
fn normal_log_prob(a: f64, mu: f64, sigma: f64) -> f64 {
    let d = a - mu;
    -(d * d) / (2.0 * sigma * sigma) - math::ln(sigma) - LN_SQRT_2PI
}

/// The differential entropy of N(μ, σ²) in nats: ½ + ln √(2π) + ln σ.
fn normal_entropy(sigma: f64) -> f64 {
    0.5 + LN_SQRT_2PI + math::ln(sigma)
}

/// A Gaussian with state-dependent mean and standard deviation, both squashed: for an action
/// of `d` dimensions the network row is `[u_0..u_d, v_0..v_d]` (2d outputs, identity
/// activation), μ_i = `mean_scale`·tanh(u_i) and σ_i = softplus(v_i) + `min_std`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SquashedGaussian {
    /// The bound of the mean: μ ∈ (−`mean_scale`, `mean_scale`) (action units; > 0).
    pub mean_scale: f64,
    /// The floor added to the standard deviation (action units; ≥ 0, > 0 keeps log π finite).
    pub min_std: f64,
}

impl SquashedGaussian {
    /// The chapter's Pendulum actor: μ = 2·tanh(u), σ = softplus(v) + 1e-5.
    pub const CHAPTER: SquashedGaussian = SquashedGaussian {
        mean_scale: 2.0,
        min_std: 1e-5,
    };

    fn dim<T>(row: &[T]) -> usize {
        assert!(
            !row.is_empty() && row.len().is_multiple_of(2),
            "squashed gaussian: row must hold 2·d values"
        );
        row.len() / 2
    }

    /// Writes μ and σ of `row` (length 2d) into `mean` and `std` (length d each).
    ///
    /// # Panics
    /// On mismatched lengths (a shape bug in the caller).
    pub fn mean_std<T: Scalar>(&self, row: &[T], mean: &mut [f64], std: &mut [f64]) {
        let d = Self::dim(row);
        assert!(
            mean.len() == d && std.len() == d,
            "squashed gaussian: shapes"
        );
        for i in 0..d {
            mean[i] = self.mean_scale * math::tanh(row[i].to_f64());
            std[i] = softplus(row[d + i].to_f64()) + self.min_std;
        }
    }

    /// Draws an action μ + σ·z with z ~ N(0, 1) per dimension (`Normal.sample`), writing it
    /// into `action` (length d). The sample is not clipped: environments clip it themselves.
    pub fn sample<T: Scalar>(&self, row: &[T], rng: &mut Rng, action: &mut [f64]) {
        let d = Self::dim(row);
        assert_eq!(action.len(), d, "squashed gaussian: action shape");
        for (i, a) in action.iter_mut().enumerate() {
            *a = self.action_at(row, i, standard_normal(rng));
        }
    }

    /// The action [`SquashedGaussian::sample`] draws when its normal draws are `z` (one per
    /// dimension): the same bits, for a caller that draws its noise ahead of the forward passes.
    pub fn sample_given<T: Scalar>(&self, row: &[T], z: &[f64], action: &mut [f64]) {
        let d = Self::dim(row);
        assert!(
            action.len() == d && z.len() == d,
            "squashed gaussian: action shape"
        );
        for (i, a) in action.iter_mut().enumerate() {
            *a = self.action_at(row, i, z[i]);
        }
    }

    /// μ + σ·z in dimension `i`.
    fn action_at<T: Scalar>(&self, row: &[T], i: usize, z: f64) -> f64 {
        let d = Self::dim(row);
        let mu = self.mean_scale * math::tanh(row[i].to_f64());
        let sigma = softplus(row[d + i].to_f64()) + self.min_std;
        mu + sigma * z
    }

    /// (log π(a|s), H(π(·|s))) in nats, each summed over the action's dimensions.
    pub fn log_prob_entropy<T: Scalar>(&self, row: &[T], action: &[f64]) -> (f64, f64) {
        let d = Self::dim(row);
        assert_eq!(action.len(), d, "squashed gaussian: action shape");
        let (mut lp, mut h) = (0.0, 0.0);
        for (i, &a) in action.iter().enumerate() {
            let mu = self.mean_scale * math::tanh(row[i].to_f64());
            let sigma = softplus(row[d + i].to_f64()) + self.min_std;
            lp += normal_log_prob(a, mu, sigma);
            h += normal_entropy(sigma);
        }
        (lp, h)
    }

    /// Adds dL/d(row) into `dout` for a loss L with dL/d log π(a|s) = `g_logp` and
    /// dL/dH = `g_ent`.
    ///
    /// d log π/dμ = (a − μ)/σ², d log π/dσ = (a − μ)²/σ³ − 1/σ, dH/dσ = 1/σ; then
    /// dμ/du = s·(1 − tanh²u) and dσ/dv = sigmoid(v).
    pub fn backward<T: Scalar>(
        &self,
        row: &[T],
        action: &[f64],
        g_logp: f64,
        g_ent: f64,
        dout: &mut [T],
    ) {
        let d = Self::dim(row);
        assert!(
            action.len() == d && dout.len() == 2 * d,
            "squashed gaussian: shapes"
        );
        for i in 0..d {
            let u = row[i].to_f64();
            let v = row[d + i].to_f64();
            let t = math::tanh(u);
            let mu = self.mean_scale * t;
            let sigma = softplus(v) + self.min_std;
            let z = (action[i] - mu) / sigma;
            let dmu = g_logp * z / sigma;
            let dsigma = g_logp * (z * z - 1.0) / sigma + g_ent / sigma;
            dout[i] += T::from_f64(dmu * self.mean_scale * (1.0 - t * t));
            dout[d + i] += T::from_f64(dsigma * softplus_grad(v));
        }
    }
}

/// A diagonal Gaussian whose mean is the network row and whose log standard deviations are a
/// separate, state-independent parameter vector (SB3's `DiagGaussianDistribution`, the
/// continuous-action policy of its PPO, with `log_std` initialised to 0 by the caller).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DiagGaussian;

impl DiagGaussian {
    /// Draws μ + e^{log σ}·z with z ~ N(0, 1) per dimension into `action` (length d, unclipped).
    pub fn sample<T: Scalar>(&self, mean: &[T], log_std: &[T], rng: &mut Rng, action: &mut [f64]) {
        let d = mean.len();
        assert!(
            log_std.len() == d && action.len() == d,
            "diag gaussian: shapes"
        );
        for i in 0..d {
            action[i] = mean[i].to_f64() + math::exp(log_std[i].to_f64()) * standard_normal(rng);
        }
    }

    /// log π(a|s) in nats, summed over dimensions.
    pub fn log_prob<T: Scalar>(&self, mean: &[T], log_std: &[T], action: &[f64]) -> f64 {
        let d = mean.len();
        assert!(
            log_std.len() == d && action.len() == d,
            "diag gaussian: shapes"
        );
        (0..d)
            .map(|i| {
                let ls = log_std[i].to_f64();
                let z = (action[i] - mean[i].to_f64()) / math::exp(ls);
                -0.5 * z * z - ls - LN_SQRT_2PI
            })
            .sum()
    }

    /// The entropy in nats, summed over dimensions: Σ (½ + ln √(2π) + log σ_i); it does not
    /// depend on the state.
    pub fn entropy<T: Scalar>(&self, log_std: &[T]) -> f64 {
        log_std
            .iter()
            .map(|ls| 0.5 + LN_SQRT_2PI + ls.to_f64())
            .sum()
    }

    /// Adds dL/dμ into `dmean` and dL/d(log σ) into `dlog_std` (`grads = (dmean, dlog_std)`,
    /// length d each) for a loss
    /// with dL/d log π(a|s) = `g_logp` and dL/dH = `g_ent`: d log π/dμ = z/σ,
    /// d log π/d log σ = z² − 1, dH/d log σ = 1, with z = (a − μ)/σ.
    ///
    /// Call it once per row; the log-std gradient then sums over the batch, as autograd does
    /// for a parameter broadcast over rows. For an entropy term that is not per row (SB3's
    /// `-mean(entropy)`), pass `g_ent` divided accordingly or add it to `dlog_std` once.
    pub fn backward<T: Scalar>(
        &self,
        mean: &[T],
        log_std: &[T],
        action: &[f64],
        g_logp: f64,
        g_ent: f64,
        grads: (&mut [T], &mut [T]),
    ) {
        let (dmean, dlog_std) = grads;
        let d = mean.len();
        assert!(
            log_std.len() == d && action.len() == d && dmean.len() == d && dlog_std.len() == d,
            "diag gaussian: shapes"
        );
        for i in 0..d {
            let sigma = math::exp(log_std[i].to_f64());
            let z = (action[i] - mean[i].to_f64()) / sigma;
            dmean[i] += T::from_f64(g_logp * z / sigma);
            dlog_std[i] += T::from_f64(g_logp * (z * z - 1.0) + g_ent);
        }
    }
}

/// stable-baselines3's generalized state-dependent exploration (gSDE,
/// `StateDependentNoiseDistribution` with `full_std=True`, `use_expln=False`,
/// `squash_output=False`, `learn_features=False`; Raffin et al. 2022): the row is the mean μ,
/// the noise is the policy's last hidden features z (length f) times an exploration matrix W
/// (f × d) drawn with entries N(0, σ_jk²), σ = e^{log σ} a learned f × d parameter. The
/// action is μ + zW, and its density is the normal N(μ_k, v_k + ε) per dimension with
/// v_k = Σ_j z_j² σ_jk², where z enters as a constant (SB3 detaches it): gradients reach μ
/// and log σ, never z.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StateDependentNoise {
    /// SB3's `epsilon` added to the variance (1e-6).
    pub epsilon: f64,
}

impl StateDependentNoise {
    /// SB3's default: ε = 1e-6.
    pub const SB3: StateDependentNoise = StateDependentNoise { epsilon: 1e-6 };

    /// Draws one exploration matrix (f × d, row-major, as `log_std`): entry jk is
    /// e^{log σ_jk}·N(0, 1), in row-major order (SB3's `rsample` of `Normal(0, σ)`).
    pub fn sample_matrix<T: Scalar>(&self, log_std: &[T], rng: &mut Rng, out: &mut [f64]) {
        assert_eq!(log_std.len(), out.len(), "gsde: matrix shape");
        for (w, ls) in out.iter_mut().zip(log_std) {
            *w = math::exp(ls.to_f64()) * standard_normal(rng);
        }
    }

    /// The noise zW of features `z` (length f) under matrix `w` (f × d) into `noise` (length d).
    pub fn noise<T: Scalar>(&self, z: &[T], w: &[f64], noise: &mut [f64]) {
        let d = noise.len();
        assert_eq!(z.len() * d, w.len(), "gsde: noise shapes");
        noise.fill(0.0);
        for (j, zj) in z.iter().enumerate() {
            for k in 0..d {
                noise[k] += zj.to_f64() * w[j * d + k];
            }
        }
    }

    /// The variance plus ε of each action dimension, v_k + ε, into `var` (length d).
    fn variances<T: Scalar>(&self, z: &[T], log_std: &[T], var: &mut [f64]) {
        let d = var.len();
        assert_eq!(z.len() * d, log_std.len(), "gsde: variance shapes");
        var.fill(self.epsilon);
        for (j, zj) in z.iter().enumerate() {
            let z2 = zj.to_f64() * zj.to_f64();
            for k in 0..d {
                let s = math::exp(log_std[j * d + k].to_f64());
                var[k] += z2 * s * s;
            }
        }
    }

    /// log π(a|s) and the entropy, in nats, summed over dimensions, for mean `mean`
    /// (length d), features `z` (length f) and `log_std` (f × d).
    pub fn log_prob_entropy<T: Scalar>(
        &self,
        mean: &[T],
        z: &[T],
        log_std: &[T],
        action: &[f64],
    ) -> (f64, f64) {
        let mut var = vec![0.0; mean.len()];
        self.variances(z, log_std, &mut var);
        let (mut lp, mut h) = (0.0, 0.0);
        for k in 0..mean.len() {
            let dev = action[k] - mean[k].to_f64();
            let ln_var = math::ln(var[k]);
            lp += -dev * dev / (2.0 * var[k]) - 0.5 * ln_var - LN_SQRT_2PI;
            h += 0.5 + LN_SQRT_2PI + 0.5 * ln_var;
        }
        (lp, h)
    }

    /// Adds dL/dμ into `dmean` (length d) and dL/d(log σ) into `dlog_std` (f × d) for a loss
    /// with dL/d log π(a|s) = `g_logp` and dL/dH = `g_ent`: with s² = v + ε,
    /// d log π/dμ = (a − μ)/s², d log π/ds² = (a − μ)²/(2s⁴) − 1/(2s²), dH/ds² = 1/(2s²),
    /// and ds²_k/d log σ_jk = 2 z_j² σ_jk². Call it once per row; the log-σ gradient sums over
    /// the batch.
    #[allow(clippy::too_many_arguments)]
    pub fn backward<T: Scalar>(
        &self,
        mean: &[T],
        z: &[T],
        log_std: &[T],
        action: &[f64],
        g_logp: f64,
        g_ent: f64,
        grads: (&mut [T], &mut [T]),
    ) {
        let (dmean, dlog_std) = grads;
        let d = mean.len();
        assert!(
            dmean.len() == d && dlog_std.len() == log_std.len() && action.len() == d,
            "gsde: gradient shapes"
        );
        let mut var = vec![0.0; d];
        self.variances(z, log_std, &mut var);
        let mut dvar = vec![0.0; d];
        for k in 0..d {
            let dev = action[k] - mean[k].to_f64();
            dmean[k] += T::from_f64(g_logp * dev / var[k]);
            dvar[k] = g_logp * (dev * dev / (2.0 * var[k] * var[k]) - 0.5 / var[k])
                + g_ent * 0.5 / var[k];
        }
        for (j, zj) in z.iter().enumerate() {
            let z2 = zj.to_f64() * zj.to_f64();
            for k in 0..d {
                let s = math::exp(log_std[j * d + k].to_f64());
                dlog_std[j * d + k] += T::from_f64(dvar[k] * 2.0 * z2 * s * s);
            }
        }
    }
}

/// A categorical distribution over `k` actions given by a row of `k` logits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Categorical {
    /// ε inside the entropy's logarithm, H = −Σ p·ln(p + ε) (≥ 0). 0 gives the exact entropy
    /// (`Categorical.entropy()`); the chapter's A2C writes `-sum(p * log(p + 1e-10))`.
    pub entropy_eps: f64,
}

impl Categorical {
    /// The exact categorical distribution (ε = 0).
    pub const EXACT: Categorical = Categorical { entropy_eps: 0.0 };
    /// The chapter's A2C entropy with ε = 1e-10.
    pub const CHAPTER: Categorical = Categorical { entropy_eps: 1e-10 };

    /// Writes softmax(`logits`) into `probs` (max-subtracted, so any finite logits work).
    pub fn probs<T: Scalar>(&self, logits: &[T], probs: &mut [f64]) {
        assert!(
            !logits.is_empty() && probs.len() == logits.len(),
            "categorical: shapes"
        );
        let m = logits
            .iter()
            .map(|x| x.to_f64())
            .fold(f64::NEG_INFINITY, f64::max);
        let mut z = 0.0;
        for (p, l) in probs.iter_mut().zip(logits) {
            *p = math::exp(l.to_f64() - m);
            z += *p;
        }
        for p in probs.iter_mut() {
            *p /= z;
        }
    }

    /// Samples an action index by inverting the cumulative distribution at one uniform draw
    /// (the last index absorbs rounding, so the result is always < k).
    pub fn sample<T: Scalar>(&self, logits: &[T], rng: &mut Rng) -> usize {
        let mut p = vec![0.0; logits.len()];
        self.probs(logits, &mut p);
        let u: f64 = rng.random();
        let mut c = 0.0;
        for (i, &pi) in p.iter().enumerate() {
            c += pi;
            if u < c {
                return i;
            }
        }
        p.len() - 1
    }

    /// log-softmax of the logits: ln p_i = x_i − m − ln Σ e^{x_j − m}.
    fn log_probs<T: Scalar>(logits: &[T], out: &mut [f64]) {
        let m = logits
            .iter()
            .map(|x| x.to_f64())
            .fold(f64::NEG_INFINITY, f64::max);
        let z: f64 = logits.iter().map(|x| math::exp(x.to_f64() - m)).sum();
        let lz = math::ln(z);
        for (o, l) in out.iter_mut().zip(logits) {
            *o = l.to_f64() - m - lz;
        }
    }

    /// (ln π(a|s), H) in nats for action index `a` < k.
    ///
    /// # Panics
    /// If `a` is not below the number of logits.
    pub fn log_prob_entropy<T: Scalar>(&self, logits: &[T], a: usize) -> (f64, f64) {
        assert!(a < logits.len(), "categorical: action {a} out of range");
        let mut lp = vec![0.0; logits.len()];
        Self::log_probs(logits, &mut lp);
        let h = if self.entropy_eps == 0.0 {
            -lp.iter().map(|l| math::exp(*l) * l).sum::<f64>()
        } else {
            -lp.iter()
                .map(|l| {
                    let p = math::exp(*l);
                    p * math::ln(p + self.entropy_eps)
                })
                .sum::<f64>()
        };
        (lp[a], h)
    }

    /// Adds dL/d(logits) into `dout` for a loss with dL/d ln π(a|s) = `g_logp` and
    /// dL/dH = `g_ent`: d ln p_a/dx_j = [j = a] − p_j and, with
    /// g_i = dH/dp_i = −ln(p_i + ε) − p_i/(p_i + ε), dH/dx_j = p_j·(g_j − Σ_i p_i g_i)
    /// (for ε = 0 this is −p_j·(ln p_j + H)).
    pub fn backward<T: Scalar>(
        &self,
        logits: &[T],
        a: usize,
        g_logp: f64,
        g_ent: f64,
        dout: &mut [T],
    ) {
        let k = logits.len();
        assert!(a < k && dout.len() == k, "categorical: shapes");
        let mut lp = vec![0.0; k];
        Self::log_probs(logits, &mut lp);
        let p: Vec<f64> = lp.iter().map(|l| math::exp(*l)).collect();
        let g: Vec<f64> = if self.entropy_eps == 0.0 {
            lp.iter().map(|l| -l - 1.0).collect()
        } else {
            p.iter()
                .map(|&pi| -math::ln(pi + self.entropy_eps) - pi / (pi + self.entropy_eps))
                .collect()
        };
        let pg: f64 = p.iter().zip(&g).map(|(pi, gi)| pi * gi).sum();
        for j in 0..k {
            let dlogp = if j == a { 1.0 - p[j] } else { -p[j] };
            let dh = p[j] * (g[j] - pg);
            dout[j] += T::from_f64(g_logp * dlogp + g_ent * dh);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::gradcheck::{max_relative_error, numeric_gradient};
    use crate::rng;

    /// Central differences in f64 with h = 1e-5 agree with a correct analytic gradient to
    /// about 1e-9 here (absolute error counting below gradients of 1e-4, where the
    /// difference's ~1e-11 cancellation error dominates); a wrong term gives errors of order 1.
    const TOL: f64 = 1e-6;

    fn check(
        x: &[f64],
        loss: impl Fn(&[f64]) -> f64,
        analytic: impl Fn(&[f64]) -> Vec<f64>,
    ) -> f64 {
        let num = numeric_gradient(x, 1e-5, &loss);
        let an = analytic(x);
        let err = max_relative_error(&an, &num, 1e-4);
        eprintln!("gradient check: max relative error {err:.2e}");
        err
    }

    #[test]
    fn squashed_gaussian_gradients_match_finite_differences() {
        let h = SquashedGaussian::CHAPTER;
        // Two action dimensions, softplus on both sides of 0 and one above the threshold.
        let row = [0.3, -1.2, 0.7, 21.5];
        let action = [0.9, -1.7];
        let (gl, ge) = (-0.8, 0.35);
        let loss = |r: &[f64]| {
            let (lp, ent) = h.log_prob_entropy(r, &action);
            gl * lp + ge * ent
        };
        let err = check(&row, loss, |r| {
            let mut d = vec![0.0; 4];
            h.backward(r, &action, gl, ge, &mut d);
            d
        });
        assert!(err < TOL, "squashed gaussian gradient error {err}");
    }

    #[test]
    fn squashed_gaussian_matches_the_closed_forms() {
        let h = SquashedGaussian::CHAPTER;
        let row = [0.0f32, 0.0];
        let (mut m, mut s) = ([0.0], [0.0]);
        h.mean_std(&row, &mut m, &mut s);
        assert_eq!(m[0], 0.0);
        // softplus(0) = ln 2.
        assert!((s[0] - (std::f64::consts::LN_2 + 1e-5)).abs() < 1e-12);
        let (lp, ent) = h.log_prob_entropy(&row, &[0.0]);
        assert!((lp - (-math::ln(s[0]) - LN_SQRT_2PI)).abs() < 1e-12);
        // ½ + ln √(2π) + ln(ln 2 + 1e-5).
        assert!((ent - 1.052_49).abs() < 1e-4, "{ent}");
    }

    #[test]
    fn squashed_gaussian_samples_have_the_right_moments() {
        let h = SquashedGaussian::CHAPTER;
        let row = [0.5f64, 1.0];
        let (mut m, mut s) = ([0.0], [0.0]);
        h.mean_std(&row, &mut m, &mut s);
        let mut r = rng::stream(3, "sample");
        let n = 20_000;
        let mut a = [0.0];
        let (mut s1, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            h.sample(&row, &mut r, &mut a);
            s1 += a[0];
            s2 += a[0] * a[0];
        }
        let mean = s1 / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!((mean - m[0]).abs() < 4.0 * s[0] / (n as f64).sqrt());
        assert!((var.sqrt() / s[0] - 1.0).abs() < 0.03);
    }

    #[test]
    fn state_dependent_noise_gradients_match_finite_differences() {
        let h = StateDependentNoise::SB3;
        // Two action dimensions, three features; z is a constant of the density.
        let z = [0.6, -0.9, 0.2];
        let action = [0.4, -1.1];
        let (gl, ge) = (-0.7, 0.25);
        // x = [mean (2), log_std (3 × 2)].
        let x = [0.1, -0.5, -2.0, -1.5, 0.3, -0.2, -1.0, 0.1];
        let loss = |x: &[f64]| {
            let (m, ls) = x.split_at(2);
            let (lp, ent) = h.log_prob_entropy(m, &z, ls, &action);
            gl * lp + ge * ent
        };
        let err = check(&x, loss, |x| {
            let (m, ls) = x.split_at(2);
            let (mut dm, mut dls) = (vec![0.0; 2], vec![0.0; 6]);
            h.backward(m, &z, ls, &action, gl, ge, (&mut dm, &mut dls));
            dm.extend(dls);
            dm
        });
        assert!(err < TOL, "gsde gradient error {err}");
    }

    #[test]
    fn state_dependent_noise_draws_have_the_density_it_scores() {
        // One action, two features: zW is normal with variance Σ z_j² σ_j², the variance the
        // log-density uses (less its ε).
        let h = StateDependentNoise::SB3;
        let (z, log_std) = ([0.8f64, -0.5], [-0.3f64, 0.4]);
        let var: f64 = z
            .iter()
            .zip(&log_std)
            .map(|(zj, ls)| zj * zj * math::exp(2.0 * ls))
            .sum();
        let mut r = rng::stream(5, "gsde");
        let (n, mut s2) = (20_000, 0.0);
        let (mut w, mut noise) = ([0.0; 2], [0.0]);
        for _ in 0..n {
            h.sample_matrix(&log_std, &mut r, &mut w);
            h.noise(&z, &w, &mut noise);
            s2 += noise[0] * noise[0];
        }
        assert!(
            (s2 / n as f64 / var - 1.0).abs() < 0.03,
            "{} vs {var}",
            s2 / n as f64
        );
        let (lp, _) = h.log_prob_entropy(&[0.0], &z, &log_std, &[0.0]);
        let s = var + h.epsilon;
        assert!((lp - (-0.5 * math::ln(s) - LN_SQRT_2PI)).abs() < 1e-12);
    }

    #[test]
    fn diag_gaussian_gradients_match_finite_differences() {
        let g = DiagGaussian;
        let action = [0.4, -2.0, 1.1];
        let (gl, ge) = (1.3, -0.2);
        // x = [mean (3), log_std (3)].
        let x = [0.1, -0.5, 2.0, 0.0, -0.7, 0.4];
        let loss = |x: &[f64]| {
            let (m, ls) = x.split_at(3);
            gl * g.log_prob(m, ls, &action) + ge * g.entropy(ls)
        };
        let err = check(&x, loss, |x| {
            let (m, ls) = x.split_at(3);
            let (mut dm, mut dls) = (vec![0.0; 3], vec![0.0; 3]);
            g.backward(m, ls, &action, gl, ge, (&mut dm, &mut dls));
            dm.extend(dls);
            dm
        });
        assert!(err < TOL, "diag gaussian gradient error {err}");
    }

    #[test]
    fn diag_gaussian_agrees_with_the_squashed_closed_form() {
        // With log σ = 0 the density is the standard normal's.
        let g = DiagGaussian;
        let lp = g.log_prob(&[0.0f64], &[0.0], &[1.0]);
        assert!((lp - (-0.5 - LN_SQRT_2PI)).abs() < 1e-15);
        assert!((g.entropy(&[0.0f64, 0.0]) - 2.0 * 1.418_938_533_204_672_7).abs() < 1e-12);
    }

    #[test]
    fn categorical_gradients_match_finite_differences_with_and_without_eps() {
        let logits = [0.2, -1.0, 1.5, 0.0];
        for head in [Categorical::EXACT, Categorical::CHAPTER] {
            for a in 0..4 {
                let (gl, ge) = (-0.7, 0.45);
                let loss = |x: &[f64]| {
                    let (lp, h) = head.log_prob_entropy(x, a);
                    gl * lp + ge * h
                };
                let err = check(&logits, loss, |x| {
                    let mut d = vec![0.0; 4];
                    head.backward(x, a, gl, ge, &mut d);
                    d
                });
                assert!(
                    err < TOL,
                    "categorical eps {} action {a}: {err}",
                    head.entropy_eps
                );
            }
        }
    }

    #[test]
    fn categorical_uniform_logits_have_entropy_ln_k_and_sample_every_action() {
        let logits = [3.0f32; 3];
        let (lp, h) = Categorical::EXACT.log_prob_entropy(&logits, 1);
        assert!((lp + math::ln(3.0)).abs() < 1e-12);
        assert!((h - math::ln(3.0)).abs() < 1e-12);
        let mut r = rng::stream(5, "cat");
        let mut counts = [0usize; 3];
        for _ in 0..3000 {
            counts[Categorical::EXACT.sample(&logits, &mut r)] += 1;
        }
        assert!(
            counts.iter().all(|&c| (900..1100).contains(&c)),
            "{counts:?}"
        );
    }

    #[test]
    fn softplus_is_continuous_at_its_threshold() {
        assert!((softplus(20.0) - 20.0).abs() < 1e-8);
        assert!((softplus_grad(20.0) - 1.0).abs() < 1e-8);
        assert!((softplus(-3.0) - math::ln_1p(math::exp(-3.0))).abs() == 0.0);
    }
}

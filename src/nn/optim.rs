//! Optimisers with PyTorch's update rules (`torch.optim`, single-tensor CPU path), and global
//! gradient-norm clipping (`torch.nn.utils.clip_grad_norm_`).
//!
//! Scalars that PyTorch computes in Python (bias corrections, step sizes) are computed in f64
//! here and rounded to f32 where PyTorch hands them to an f32 kernel. Every elementwise update is
//! written in PyTorch's expression order. We never fuse a multiply-add; PyTorch's vectorised
//! `lerp` may on CPUs with FMA, which is one of the reasons our numbers agree with PyTorch's in
//! distribution, not bit for bit.

use crate::{Error, Result};

/// Something that updates parameters from their gradients.
pub trait Optimizer {
    /// One update of `params` from `grads` (equal lengths, fixed for the optimiser's lifetime).
    fn step(&mut self, params: &mut [f32], grads: &[f32]) -> Result<()>;
    /// Number of updates done so far.
    fn steps(&self) -> u64;
}

fn invalid(field: &'static str, reason: String) -> Error {
    Error::InvalidConfig { field, reason }
}

fn check_len(what: &'static str, n: usize, params: &[f32], grads: &[f32]) -> Result<()> {
    if params.len() != n || grads.len() != n {
        return Err(invalid(
            what,
            format!(
                "built for {n} parameters, got {} parameters and {} gradients",
                params.len(),
                grads.len()
            ),
        ));
    }
    Ok(())
}

/// Settings of [`Adam`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdamConfig {
    /// Learning rate (> 0).
    pub lr: f64,
    /// First-moment decay β1 in [0, 1).
    pub beta1: f64,
    /// Second-moment decay β2 in [0, 1).
    pub beta2: f64,
    /// Term added to the denominator (≥ 0).
    pub eps: f64,
    /// Weight decay (≥ 0): an L2 term added to the gradient for Adam, decoupled (the
    /// parameters shrink by `lr · weight_decay` before the update) for AdamW.
    pub weight_decay: f64,
    /// AdamW's decoupled weight decay instead of Adam's L2 term.
    pub decoupled: bool,
}

impl AdamConfig {
    /// `torch.optim.Adam(lr=lr)`: betas (0.9, 0.999), eps 1e-8, no weight decay.
    pub fn adam(lr: f64) -> Self {
        AdamConfig {
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            weight_decay: 0.0,
            decoupled: false,
        }
    }

    /// `torch.optim.AdamW(lr=lr)`: betas (0.9, 0.999), eps 1e-8, weight decay 0.01 (decoupled).
    pub fn adamw(lr: f64) -> Self {
        AdamConfig {
            weight_decay: 0.01,
            decoupled: true,
            ..Self::adam(lr)
        }
    }

    /// The same settings with `eps` replaced (SB3's PPO uses 1e-5).
    pub fn with_eps(self, eps: f64) -> Self {
        AdamConfig { eps, ..self }
    }

    fn validate(&self) -> Result<()> {
        if !(self.lr.is_finite() && self.lr > 0.0) {
            return Err(invalid(
                "adam lr",
                format!("must be finite and > 0, got {}", self.lr),
            ));
        }
        for (name, b) in [("adam beta1", self.beta1), ("adam beta2", self.beta2)] {
            if !(0.0..1.0).contains(&b) {
                return Err(invalid(name, format!("must be in [0, 1), got {b}")));
            }
        }
        if !(self.eps.is_finite() && self.eps >= 0.0) {
            return Err(invalid(
                "adam eps",
                format!("must be finite and >= 0, got {}", self.eps),
            ));
        }
        if !(self.weight_decay.is_finite() && self.weight_decay >= 0.0) {
            return Err(invalid(
                "adam weight_decay",
                format!("must be finite and >= 0, got {}", self.weight_decay),
            ));
        }
        Ok(())
    }
}

/// Adam and AdamW (`torch.optim.Adam` / `AdamW`, amsgrad off).
///
/// For step t = 1, 2, … and every element (f32):
/// ```text
/// AdamW: p ← p · (1 − lr·λ)          Adam with λ > 0: g ← g + λ·p
/// m ← m + (1 − β1)·(g − m)           (PyTorch's lerp form)
/// v ← v·β2 + (1 − β2)·g·g
/// p ← p + (−lr / (1 − β1^t)) · (m / (√v / √(1 − β2^t) + eps))
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Adam {
    config: AdamConfig,
    m: Vec<f32>,
    v: Vec<f32>,
    t: u64,
}

impl Adam {
    /// An optimiser for `n` parameters, with zero moments. Fails on invalid settings.
    pub fn new(n: usize, config: AdamConfig) -> Result<Self> {
        config.validate()?;
        Ok(Adam {
            config,
            m: vec![0.0; n],
            v: vec![0.0; n],
            t: 0,
        })
    }

    /// The settings.
    pub fn config(&self) -> &AdamConfig {
        &self.config
    }
}

impl Optimizer for Adam {
    fn step(&mut self, params: &mut [f32], grads: &[f32]) -> Result<()> {
        check_len("adam", self.m.len(), params, grads)?;
        crate::cost::add_elements(crate::cost::Elementwise::Adam, params.len() as u64);
        let c = self.config;
        self.t += 1;
        let t = self.t as f64;
        let bc1 = 1.0 - crate::math::pow(c.beta1, t);
        let bc2 = 1.0 - crate::math::pow(c.beta2, t);
        let neg_step = (-(c.lr / bc1)) as f32;
        let bc2_sqrt = bc2.sqrt() as f32;
        let w1 = (1.0 - c.beta1) as f32;
        let b2 = c.beta2 as f32;
        let w2 = (1.0 - c.beta2) as f32;
        let eps = c.eps as f32;
        let wd = c.weight_decay as f32;
        let shrink = (1.0 - c.lr * c.weight_decay) as f32;
        let k = AdamStep {
            neg_step,
            bc2_sqrt,
            w1,
            b2,
            w2,
            eps,
            wd,
            shrink,
            decay: c.weight_decay != 0.0,
            decoupled: c.decoupled,
        };
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has the feature the function is compiled for.
            unsafe { adam_update_x86(&k, params, grads, &mut self.m, &mut self.v) };
            return Ok(());
        }
        adam_update(&k, params, grads, &mut self.m, &mut self.v);
        Ok(())
    }

    fn steps(&self) -> u64 {
        self.t
    }
}

/// The f32 constants of one [`Adam`] step.
struct AdamStep {
    neg_step: f32,
    bc2_sqrt: f32,
    w1: f32,
    b2: f32,
    w2: f32,
    eps: f32,
    wd: f32,
    shrink: f32,
    decay: bool,
    decoupled: bool,
}

/// [`adam_update`] compiled for AVX2: eight lanes per instruction instead of SSE2's four. The
/// same IEEE operations per element in the same order (Rust never contracts `a·b + c` into a
/// fused multiply-add), so the same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn adam_update_x86(
    k: &AdamStep,
    params: &mut [f32],
    grads: &[f32],
    m: &mut [f32],
    v: &mut [f32],
) {
    adam_update(k, params, grads, m, v)
}

/// One Adam step over every parameter, in PyTorch's expression order.
#[inline(always)]
fn adam_update(k: &AdamStep, params: &mut [f32], grads: &[f32], m: &mut [f32], v: &mut [f32]) {
    for (((p, &g0), m), v) in params.iter_mut().zip(grads).zip(m).zip(v) {
        let mut g = g0;
        if k.decay {
            if k.decoupled {
                *p *= k.shrink;
            } else {
                g += k.wd * *p;
            }
        }
        *m += k.w1 * (g - *m);
        *v = *v * k.b2 + k.w2 * g * g;
        let denom = v.sqrt() / k.bc2_sqrt + k.eps;
        *p += k.neg_step * (*m / denom);
    }
}

/// Settings of [`RmsProp`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RmsPropConfig {
    /// Learning rate (> 0).
    pub lr: f64,
    /// Smoothing constant α in [0, 1).
    pub alpha: f64,
    /// Term added to the denominator (≥ 0).
    pub eps: f64,
    /// L2 weight decay added to the gradient (≥ 0).
    pub weight_decay: f64,
    /// Momentum factor in [0, 1) (0: none).
    pub momentum: f64,
    /// Centred RMSprop (normalise by the estimated variance instead of the second moment).
    pub centered: bool,
}

impl RmsPropConfig {
    /// `torch.optim.RMSprop(lr=lr)`: α 0.99, eps 1e-8, no weight decay, no momentum, uncentred.
    pub fn rmsprop(lr: f64) -> Self {
        RmsPropConfig {
            lr,
            alpha: 0.99,
            eps: 1e-8,
            weight_decay: 0.0,
            momentum: 0.0,
            centered: false,
        }
    }

    fn validate(&self) -> Result<()> {
        if !(self.lr.is_finite() && self.lr > 0.0) {
            return Err(invalid(
                "rmsprop lr",
                format!("must be finite and > 0, got {}", self.lr),
            ));
        }
        for (name, x) in [
            ("rmsprop alpha", self.alpha),
            ("rmsprop momentum", self.momentum),
        ] {
            if !(0.0..1.0).contains(&x) {
                return Err(invalid(name, format!("must be in [0, 1), got {x}")));
            }
        }
        for (name, x) in [
            ("rmsprop eps", self.eps),
            ("rmsprop weight_decay", self.weight_decay),
        ] {
            if !(x.is_finite() && x >= 0.0) {
                return Err(invalid(name, format!("must be finite and >= 0, got {x}")));
            }
        }
        Ok(())
    }
}

/// RMSprop (`torch.optim.RMSprop`). Per element (f32):
/// ```text
/// g ← g + λ·p                              (if weight decay λ > 0)
/// s ← s·α + (1 − α)·g·g
/// centred: ḡ ← ḡ + (1 − α)·(g − ḡ);  d ← √(s − ḡ·ḡ) + eps      else d ← √s + eps
/// momentum μ > 0: b ← b·μ + g / d;  p ← p − lr·b                  else p ← p + (−lr)·(g / d)
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct RmsProp {
    config: RmsPropConfig,
    square_avg: Vec<f32>,
    grad_avg: Vec<f32>,
    buf: Vec<f32>,
    t: u64,
}

impl RmsProp {
    /// An optimiser for `n` parameters, with zero state. Fails on invalid settings.
    pub fn new(n: usize, config: RmsPropConfig) -> Result<Self> {
        config.validate()?;
        Ok(RmsProp {
            config,
            square_avg: vec![0.0; n],
            grad_avg: vec![0.0; if config.centered { n } else { 0 }],
            buf: vec![0.0; if config.momentum > 0.0 { n } else { 0 }],
            t: 0,
        })
    }

    /// Sets the learning rate of the next steps, as a schedule does between steps (SB3's
    /// `_update_learning_rate` writes the optimiser's `param_groups[...]["lr"]`).
    pub fn set_lr(&mut self, lr: f64) {
        self.config.lr = lr;
    }
}

impl Optimizer for RmsProp {
    fn step(&mut self, params: &mut [f32], grads: &[f32]) -> Result<()> {
        check_len("rmsprop", self.square_avg.len(), params, grads)?;
        crate::cost::add_elements(crate::cost::Elementwise::RmsProp, params.len() as u64);
        let c = self.config;
        self.t += 1;
        let alpha = c.alpha as f32;
        let w = (1.0 - c.alpha) as f32;
        let eps = c.eps as f32;
        let wd = c.weight_decay as f32;
        let mom = c.momentum as f32;
        let neg_lr = (-c.lr) as f32;
        for i in 0..params.len() {
            let mut g = grads[i];
            if c.weight_decay != 0.0 {
                g += wd * params[i];
            }
            let s = self.square_avg[i] * alpha + w * g * g;
            self.square_avg[i] = s;
            let avg = if c.centered {
                let ga = self.grad_avg[i] + w * (g - self.grad_avg[i]);
                self.grad_avg[i] = ga;
                // PyTorch's addcmul(value=-1): s + (−1·ḡ)·ḡ, which is exactly s − ḡ·ḡ.
                (s - ga * ga).sqrt() + eps
            } else {
                s.sqrt() + eps
            };
            if c.momentum > 0.0 {
                let b = self.buf[i] * mom + g / avg;
                self.buf[i] = b;
                params[i] += neg_lr * b;
            } else {
                params[i] += neg_lr * (g / avg);
            }
        }
        Ok(())
    }

    fn steps(&self) -> u64 {
        self.t
    }
}

/// The order in which [`clip_grad_norm_by`] sums the squared gradients (in f64; squares of
/// float32 values are exact in f64, only the sums round).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SquareSum {
    /// One running sum over the slices in order, element after element: the order of
    /// [`clip_grad_norm`], which REINFORCE and A2C use.
    #[default]
    Sequential,
    /// Eight running sums, element `i` of each slice going to sum `i mod 8` (over the
    /// concatenation in order), then added pairwise: `((s0+s1)+(s2+s3))+((s4+s5)+(s6+s7))`.
    /// About four times faster on a few thousand parameters, because one running sum waits
    /// for each addition to finish before the next; PPO uses it.
    Interleaved,
}

/// `torch.nn.utils.clip_grad_norm_(params, max_norm)` over several gradient slices at once:
/// the global L2 norm over all of them (accumulated in f64, [`SquareSum::Sequential`]), and if
/// it exceeds `max_norm` every gradient is scaled by `max_norm / (norm + 1e-6)`. Returns the
/// norm before clipping. Fails on a non-positive or non-finite `max_norm`.
pub fn clip_grad_norm(grads: &mut [&mut [f32]], max_norm: f64) -> Result<f64> {
    clip_grad_norm_by(grads, max_norm, SquareSum::Sequential)
}

/// [`clip_grad_norm`] with the squares summed in the order `order`.
pub fn clip_grad_norm_by(grads: &mut [&mut [f32]], max_norm: f64, order: SquareSum) -> Result<f64> {
    if !(max_norm.is_finite() && max_norm > 0.0) {
        return Err(invalid(
            "max_grad_norm",
            format!("must be finite and > 0, got {max_norm}"),
        ));
    }
    crate::cost::add_elements(
        match order {
            SquareSum::Sequential => crate::cost::Elementwise::GradNorm,
            SquareSum::Interleaved => crate::cost::Elementwise::GradNormInterleaved,
        },
        grads.iter().map(|g| g.len() as u64).sum(),
    );
    let norm = match order {
        SquareSum::Sequential => {
            let mut sq = 0.0f64;
            for g in grads.iter() {
                for &x in g.iter() {
                    sq += f64::from(x) * f64::from(x);
                }
            }
            sq
        }
        SquareSum::Interleaved => {
            let mut acc = [0.0f64; 8];
            let mut lane = 0;
            for g in grads.iter() {
                // Finish the lanes of the previous slice's partial chunk first, so that lane
                // numbers run on across slices.
                let head = ((8 - lane) % 8).min(g.len());
                for &x in &g[..head] {
                    acc[lane] += f64::from(x) * f64::from(x);
                    lane = (lane + 1) % 8;
                }
                let mut chunks = g[head..].chunks_exact(8);
                for c in &mut chunks {
                    for (a, &x) in acc.iter_mut().zip(c) {
                        *a += f64::from(x) * f64::from(x);
                    }
                }
                for &x in chunks.remainder() {
                    acc[lane] += f64::from(x) * f64::from(x);
                    lane = (lane + 1) % 8;
                }
            }
            ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]))
        }
    }
    .sqrt();
    let coef = (max_norm as f32) / (norm as f32 + 1e-6);
    // PyTorch multiplies by the coefficient clamped to 1; multiplying by 1.0 changes nothing.
    if coef < 1.0 {
        for g in grads.iter_mut() {
            for x in g.iter_mut() {
                *x *= coef;
            }
        }
    }
    Ok(norm)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interleaved_square_sum_follows_its_documented_order() {
        // Slices of lengths that leave a lane partly filled between them.
        let a: Vec<f32> = (0..13).map(|i| 0.1 + i as f32 * 0.37).collect();
        let b: Vec<f32> = (0..6).map(|i| 1e3 - i as f32 * 77.7).collect();
        let c: Vec<f32> = (0..21).map(|i| 1e-3 * i as f32 - 0.01).collect();
        let mut acc = [0.0f64; 8];
        for (i, &x) in a.iter().chain(&b).chain(&c).enumerate() {
            acc[i % 8] += f64::from(x) * f64::from(x);
        }
        let want = (((acc[0] + acc[1]) + (acc[2] + acc[3]))
            + ((acc[4] + acc[5]) + (acc[6] + acc[7])))
            .sqrt();
        let (mut a2, mut b2, mut c2) = (a.clone(), b.clone(), c.clone());
        let got = clip_grad_norm_by(
            &mut [&mut a2, &mut b2, &mut c2],
            1e9,
            SquareSum::Interleaved,
        )
        .unwrap();
        assert_eq!(got.to_bits(), want.to_bits());
        let seq = clip_grad_norm(&mut [&mut a2, &mut b2, &mut c2], 1e9).unwrap();
        assert!((got - seq).abs() <= 1e-12 * seq);
        // Clipping scales by the same coefficient either way.
        let (mut x, mut y) = (a.clone(), a.clone());
        clip_grad_norm_by(&mut [&mut x], 0.5, SquareSum::Interleaved).unwrap();
        clip_grad_norm(&mut [&mut y], 0.5).unwrap();
        let n: f64 = x
            .iter()
            .map(|&v| f64::from(v) * f64::from(v))
            .sum::<f64>()
            .sqrt();
        assert!((n - 0.5).abs() < 1e-5, "{n}");
    }

    #[test]
    fn adam_first_step_moves_each_parameter_by_lr_against_its_gradient_sign() {
        // With zero moments, step 1 gives m/(√v/√bc2) = g/|g| exactly up to eps: a move of lr.
        let mut opt = Adam::new(3, AdamConfig::adam(1e-3)).unwrap();
        let mut p = vec![1.0f32, -2.0, 0.5];
        opt.step(&mut p, &[0.3, -4.0, 1e-3]).unwrap();
        let want = [1.0 - 1e-3, -2.0 + 1e-3, 0.5 - 1e-3];
        for (a, b) in p.iter().zip(want) {
            assert!((a - b).abs() < 2e-6, "{a} vs {b}");
        }
    }

    #[test]
    fn adam_matches_an_f64_reference_over_many_steps() {
        let cfg = AdamConfig::adam(1e-2);
        let mut opt = Adam::new(1, cfg).unwrap();
        let (mut p, mut m, mut v) = ([0.7f32], 0.0f64, 0.0f64);
        let mut pr = 0.7f64;
        for t in 1..=50 {
            let g = 2.0 * pr - 0.3 * (t as f64).sin();
            opt.step(&mut p, &[g as f32]).unwrap();
            m = 0.9 * m + 0.1 * g;
            v = 0.999 * v + 0.001 * g * g;
            let mh = m / (1.0 - 0.9f64.powi(t));
            let vh = v / (1.0 - 0.999f64.powi(t));
            pr -= 1e-2 * mh / (vh.sqrt() + 1e-8);
        }
        assert!((f64::from(p[0]) - pr).abs() < 1e-4, "{} vs {pr}", p[0]);
    }

    #[test]
    fn adamw_decays_decoupled_and_adam_l2_does_not() {
        let mut w = Adam::new(1, AdamConfig::adamw(0.1)).unwrap();
        let mut p = [10.0f32];
        w.step(&mut p, &[0.0]).unwrap();
        // Zero gradient: only the decay acts (the Adam term is 0/(0+eps) = 0).
        assert_eq!(p[0], 10.0 * (1.0 - 0.1 * 0.01) as f32);
        let mut l2 = Adam::new(
            1,
            AdamConfig {
                weight_decay: 0.01,
                ..AdamConfig::adam(0.1)
            },
        )
        .unwrap();
        let mut q = [10.0f32];
        l2.step(&mut q, &[0.0]).unwrap();
        // L2 goes through the normalised step: a full lr-sized move.
        assert!((q[0] - 9.9).abs() < 1e-5, "{}", q[0]);
    }

    #[test]
    fn rmsprop_matches_its_rule() {
        let mut opt = RmsProp::new(1, RmsPropConfig::rmsprop(0.01)).unwrap();
        let mut p = [1.0f32];
        opt.step(&mut p, &[2.0]).unwrap();
        // s = 0.01·4 = 0.04, step = 0.01·2/(0.2 + 1e-8).
        assert!((p[0] - (1.0 - 0.1)).abs() < 1e-6, "{}", p[0]);
        let mut mom = RmsProp::new(
            1,
            RmsPropConfig {
                momentum: 0.9,
                centered: true,
                ..RmsPropConfig::rmsprop(0.01)
            },
        )
        .unwrap();
        let mut q = [1.0f32];
        mom.step(&mut q, &[2.0]).unwrap();
        mom.step(&mut q, &[2.0]).unwrap();
        // Centred: ḡ = 0.02, s = 0.04 → d = √(0.04 − 0.0004); then ḡ = 0.0398, s = 0.0796.
        let d1 = (0.04f64 - 0.0004).sqrt();
        let d2 = (0.0796f64 - 0.0398 * 0.0398).sqrt();
        let b2 = 0.9 * (2.0 / d1) + 2.0 / d2;
        let want = 1.0 - 0.01 * (2.0 / d1) - 0.01 * b2;
        assert!((f64::from(q[0]) - want).abs() < 1e-5, "{} vs {want}", q[0]);
    }

    #[test]
    fn invalid_settings_are_errors() {
        assert!(Adam::new(1, AdamConfig::adam(0.0)).is_err());
        assert!(
            Adam::new(
                1,
                AdamConfig {
                    beta1: 1.0,
                    ..AdamConfig::adam(1e-3)
                }
            )
            .is_err()
        );
        assert!(
            RmsProp::new(
                1,
                RmsPropConfig {
                    alpha: -0.1,
                    ..RmsPropConfig::rmsprop(1e-3)
                }
            )
            .is_err()
        );
        let mut opt = Adam::new(2, AdamConfig::adam(1e-3)).unwrap();
        assert!(opt.step(&mut [0.0; 3], &[0.0; 3]).is_err());
        assert!(clip_grad_norm(&mut [&mut [1.0f32][..]], 0.0).is_err());
    }

    #[test]
    fn clipping_scales_to_the_global_norm() {
        let mut a = [3.0f32, 0.0];
        let mut b = [4.0f32];
        let norm = clip_grad_norm(&mut [&mut a[..], &mut b[..]], 1.0).unwrap();
        assert_eq!(norm, 5.0);
        let after = (a[0] * a[0] + b[0] * b[0]).sqrt();
        assert!((after - 1.0).abs() < 1e-6, "{after}");
        let mut c = [0.3f32];
        clip_grad_norm(&mut [&mut c[..]], 1.0).unwrap();
        assert_eq!(c[0], 0.3, "below the limit nothing changes");
    }
}

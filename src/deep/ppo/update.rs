//! One PPO update on a collected rollout: the clipped surrogate, the value loss, the gradient
//! clip and the Adam steps (stable-baselines3's `PPO.train`).

use super::learner::Ppo;
use crate::env::Env;
use crate::nn::heads::DiagGaussian;
use crate::nn::{Optimizer, SquareSum, Tape, clip_grad_norm_by};
use crate::{Error, Result};
use rand::seq::SliceRandom;

/// What SB3 adds to a minibatch's standard deviation when it normalises the advantages,
/// `(A − mean) / (std + ADVANTAGE_EPS)`: it keeps a minibatch of equal advantages finite.
pub const ADVANTAGE_EPS: f64 = 1e-8;

/// Means over one update's minibatches (SB3's `train/` keys).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct UpdateLog {
    /// Clipped-surrogate loss (−mean min(A·ρ, A·clip ρ)), mean over all minibatches.
    pub policy_loss: f64,
    /// Value MSE, mean over all minibatches.
    pub value_loss: f64,
    /// Approximate KL(old ‖ new), mean over the last epoch's minibatches (nats).
    pub approx_kl: f64,
    /// Share of samples with |ρ − 1| > ε, over all minibatches, in [0, 1].
    pub clip_fraction: f64,
    /// exp(log-std) of the first action dimension after the update.
    pub std: f64,
}

/// Scratch space of the training pass, reused across minibatches.
#[derive(Debug, Clone, Default)]
pub(super) struct Scratch {
    pub(super) obs: Vec<f32>,
    pub(super) adv: Vec<f64>,
    pub(super) dmean: Vec<f32>,
    pub(super) dvalue: Vec<f32>,
    pub(super) gpi: Vec<f32>,
    pub(super) gvf: Vec<f32>,
    pub(super) gls: Vec<f32>,
    pub(super) pi_tape: Tape<f32>,
    pub(super) vf_tape: Tape<f32>,
}

impl<E> Ppo<E>
where
    E: Env<Action = f32>,
    E::Obs: AsRef<[f32]>,
{
    /// One PPO update on the collected rollout (SB3's `PPO.train`). A non-finite loss is an
    /// error naming the update (counted from 1) and stops before the parameters change.
    pub fn train(&mut self) -> Result<UpdateLog> {
        let total = self.cfg.rollout_size();
        if self.buf.log_probs.len() != total {
            return Err(Error::InvalidConfig {
                field: "train",
                reason: "no rollout collected".to_string(),
            });
        }
        self.updates += 1;
        let update = self.updates;
        let mut idx: Vec<usize> = (0..total).collect();
        let mut log = UpdateLog::default();
        let (mut n_mb, mut clipped, mut kl_sum, mut kl_n) = (0usize, 0usize, 0.0, 0usize);
        for epoch in 0..self.cfg.n_epochs {
            idx.shuffle(&mut self.batch_rng);
            if epoch + 1 == self.cfg.n_epochs {
                kl_sum = 0.0;
                kl_n = 0;
            }
            for mb in idx.chunks(self.cfg.batch_size) {
                let s = self.minibatch(mb, update)?;
                log.policy_loss += s.policy_loss;
                log.value_loss += s.value_loss;
                clipped += s.clipped;
                kl_sum += s.approx_kl;
                kl_n += 1;
                n_mb += 1;
            }
        }
        log.policy_loss /= n_mb as f64;
        log.value_loss /= n_mb as f64;
        log.approx_kl = kl_sum / kl_n as f64;
        log.clip_fraction = clipped as f64 / (self.cfg.n_epochs * total) as f64;
        log.std = crate::math::exp(f64::from(self.net.log_std[0]));
        Ok(log)
    }

    fn minibatch(&mut self, mb: &[usize], update: u64) -> Result<MinibatchLog> {
        let log = self.loss_and_grads(mb);
        if !log.loss.is_finite() {
            return Err(Error::NonFinite {
                what: format!(
                    "PPO loss (policy {}, value {}) in update {update}",
                    log.policy_loss, log.value_loss
                ),
                step: update,
            });
        }
        let s = &mut self.scratch;
        // The interleaved sum of squares: the sequential one is bound by addition latency
        // and took 3% of an update.
        clip_grad_norm_by(
            &mut [&mut s.gpi, &mut s.gvf, &mut s.gls],
            self.cfg.max_grad_norm,
            SquareSum::Interleaved,
        )?;
        self.opt_pi.step(self.net.pi.params_mut(), &s.gpi)?;
        self.opt_vf.step(self.net.vf.params_mut(), &s.gvf)?;
        self.opt_ls.step(&mut self.net.log_std, &s.gls)?;
        Ok(log)
    }

    /// The loss of minibatch `mb` (indices into the rollout) and its gradients, left in the
    /// scratch buffers `gpi`, `gvf`, `gls` (unclipped).
    pub(super) fn loss_and_grads(&mut self, mb: &[usize]) -> MinibatchLog {
        let (od, ad, bsz) = (self.obs_dim, self.act_dim, mb.len());
        let eps = self.cfg.clip_range;
        let s = &mut self.scratch;
        let b = &self.buf;
        s.obs.clear();
        s.adv.clear();
        for &i in mb {
            s.obs.extend_from_slice(&b.obs[i * od..(i + 1) * od]);
            s.adv.push(b.advantages[i]);
        }
        if self.cfg.normalize_advantage && bsz > 1 {
            let mean = s.adv.iter().sum::<f64>() / bsz as f64;
            let var = s.adv.iter().map(|a| (a - mean) * (a - mean)).sum::<f64>() / (bsz - 1) as f64;
            let denom = var.sqrt() + ADVANTAGE_EPS;
            for a in &mut s.adv {
                *a = (*a - mean) / denom;
            }
        }
        let head = DiagGaussian;
        let means = self.net.pi.forward(&s.obs, bsz, &mut s.pi_tape);
        let values = self.net.vf.forward(&s.obs, bsz, &mut s.vf_tape);
        s.dmean.clear();
        s.dmean.resize(bsz * ad, 0.0);
        s.dvalue.clear();
        s.dvalue.resize(bsz, 0.0);
        s.gls.clear();
        s.gls.resize(ad, 0.0);
        let inv_b = 1.0 / bsz as f64;
        let (mut pg, mut vl, mut kl, mut clipped) = (0.0, 0.0, 0.0, 0usize);
        for (k, &i) in mb.iter().enumerate() {
            let mean = &means[k * ad..(k + 1) * ad];
            let action = [f64::from(b.actions[i])];
            let logp = head.log_prob(mean, &self.net.log_std, &action);
            let log_ratio = logp - b.log_probs[i];
            let ratio = crate::math::exp(log_ratio);
            let (term, g_ratio) = clipped_surrogate(s.adv[k], ratio, eps);
            pg -= term;
            if (ratio - 1.0).abs() > eps {
                clipped += 1;
            }
            kl += (ratio - 1.0) - log_ratio;
            // dL/dlog π = dL/dρ · ρ with L ∋ −mean(term).
            let g_logp = -inv_b * g_ratio * ratio;
            head.backward(
                mean,
                &self.net.log_std,
                &action,
                g_logp,
                0.0,
                (&mut s.dmean[k * ad..(k + 1) * ad], &mut s.gls),
            );
            let err = f64::from(values[k]) - b.returns[i];
            vl += err * err;
            s.dvalue[k] = (self.cfg.vf_coef * 2.0 * err * inv_b) as f32;
        }
        // ANCHOR: ppo_loss
        let policy_loss = pg * inv_b;
        let value_loss = vl * inv_b;
        let entropy = head.entropy(&self.net.log_std);
        let loss = policy_loss - self.cfg.ent_coef * entropy + self.cfg.vf_coef * value_loss;
        // ANCHOR_END: ppo_loss
        if self.cfg.ent_coef != 0.0 {
            // −ent_coef·mean(H) with H independent of the state: dL/dlog σ_d = −ent_coef.
            for g in &mut s.gls {
                *g -= self.cfg.ent_coef as f32;
            }
        }
        s.gpi.clear();
        s.gpi.resize(self.net.pi.n_params(), 0.0);
        s.gvf.clear();
        s.gvf.resize(self.net.vf.n_params(), 0.0);
        self.net
            .pi
            .backward(&mut s.pi_tape, &s.dmean, &mut s.gpi, None);
        self.net
            .vf
            .backward(&mut s.vf_tape, &s.dvalue, &mut s.gvf, None);
        MinibatchLog {
            loss,
            policy_loss,
            value_loss,
            approx_kl: kl * inv_b,
            clipped,
        }
    }
}

#[derive(Debug, Clone, Copy)]
pub(super) struct MinibatchLog {
    pub(super) loss: f64,
    pub(super) policy_loss: f64,
    pub(super) value_loss: f64,
    pub(super) approx_kl: f64,
    pub(super) clipped: usize,
}

// ANCHOR: ppo_clipped_surrogate
/// The clipped surrogate of one sample, `min(A·ρ, A·clip(ρ, 1 − ε, 1 + ε))`, and its derivative
/// with respect to ρ as autograd computes it: at a tie (ρ inside [1 − ε, 1 + ε], so both terms
/// are equal) each side gets half the upstream gradient, and `clamp` passes gradient on its
/// closed range. The derivative is A where the unclipped term is active and 0 where the clipped
/// one is.
pub fn clipped_surrogate(adv: f64, ratio: f64, eps: f64) -> (f64, f64) {
    let clamped = ratio.clamp(1.0 - eps, 1.0 + eps);
    let l1 = adv * ratio;
    let l2 = adv * clamped;
    let clamp_grad = if (1.0 - eps..=1.0 + eps).contains(&ratio) {
        1.0
    } else {
        0.0
    };
    let (w1, w2) = if l1 < l2 {
        (1.0, 0.0)
    } else if l1 > l2 {
        (0.0, 1.0)
    } else {
        (0.5, 0.5)
    };
    (l1.min(l2), w1 * adv + w2 * adv * clamp_grad)
}
// ANCHOR_END: ppo_clipped_surrogate

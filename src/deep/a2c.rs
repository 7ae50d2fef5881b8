//! The chapter's advantage actor-critic on MountainCar-v0 (13.8.3): one episode, one update.
//!
//! ```text
//! network:   x = norm(s); h = relu(W2 relu(W1 x)) (2-256-256); logits = P h (3); V = C h (1)
//! episode:   a ~ softmax(logits), r' = r + 10·|velocity'|, until the goal or 200 steps
//! then:      the normaliser merges the episode's states (the reset state and every next state);
//!            V_last = V(norm(s_T)) with the updated normaliser, bootstrapped unless terminated
//!            GAE(γ, λ) on r' and V → Â; targets R = Â + V; Â normalised (std with n − 1)
//! loss:      −mean(log π(a|s)·Â) − c_H·mean H + c_V·MSE(V, R), one RMSprop step
//! ```
//! The chapter writes `returns = advantages + values` with `values` still attached to the
//! graph, so MSE(V, R) = mean(Â²) has zero gradient with respect to V: the value head never
//! moves from its initialisation, and the trunk learns from the actor alone. `detach_target =
//! false` keeps that (the critic's gradient is exactly zero, as autograd's is); `true` treats R
//! as a constant, so the critic regresses onto its λ-returns.
//!
//! `critic_into_trunk = false` (not the chapter's) stops the critic's gradient at the value
//! head: with the target detached, the critic's MSE on shaped returns of order −50 has
//! gradients far larger than the actor's normalised ones, and through the shared trunk it
//! decides what the features are for.
//!
//! Categorical log-probabilities and entropies are [`Categorical::CHAPTER`]'s (log of the
//! softmax, entropy −Σ p·ln(p + 1e-10)), computed in f64 from the f32 logits; GAE runs in f64
//! on the f32 values (the chapter's runs in f32). Every matrix product adds its terms with
//! fused multiply-adds ([`Accumulate::Fused`]): one IEEE rounding per term, so the same bits on
//! every machine, at about twice the speed of separate multiplies and adds where the CPU has FMA.

use super::gae::gae;
use super::running_norm::RunningNorm;
use crate::env::{Env, MountainCar};
use crate::nn::heads::Categorical;
use crate::nn::kernels::Accumulate;
use crate::nn::{Activation, Mlp, Optimizer, RmsProp, RmsPropConfig, Tape, argmax};
use crate::rng::Rng;
use crate::{Error, Result};

/// Settings of one A2C learner (the chapter's in [`A2cConfig::chapter`]).
///
/// Serialized inside the `config` of the sections that train it, without the critic's graph
/// (`detach_target`, `critic_into_trunk`): a section's variants choose that, so a recorded
/// config does not state one variant's graph as if every variant ran it; read back, the graph
/// is the chapter's.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct A2cConfig {
    /// Width of both trunk layers.
    pub hidden: usize,
    /// RMSprop learning rate (> 0; alpha 0.99, eps 1e-8 as PyTorch's defaults).
    pub lr: f64,
    /// Discount γ in [0, 1].
    pub gamma: f64,
    /// GAE λ in [0, 1].
    pub lambda: f64,
    /// Weight of the critic's MSE (≥ 0).
    pub vf_coef: f64,
    /// Weight of the entropy bonus (≥ 0).
    pub ent_coef: f64,
    /// Step cap of an episode (≥ 1; MountainCar-v0's own limit is 200).
    pub max_steps: u32,
    /// Shaping coefficient: r' = r + `velocity_bonus`·|velocity after the step| (≥ 0).
    pub velocity_bonus: f64,
    /// Whether the critic's target R = Â + V is a constant (the fix) or keeps V's gradient
    /// (the chapter, which cancels the critic's gradient).
    #[serde(skip)]
    pub detach_target: bool,
    /// Whether the critic's gradient flows into the shared trunk (the chapter's graph) or
    /// stops at the value head, which then fits a linear value on the actor's features.
    #[serde(skip, default = "chapter_graph")]
    pub critic_into_trunk: bool,
}

/// The chapter's `critic_into_trunk`: the critic's gradient flows into the shared trunk.
fn chapter_graph() -> bool {
    true
}

impl A2cConfig {
    /// The chapter's settings, quirk kept: 2-256-256, RMSprop 7e-4, γ 0.99, λ 0.95, c_V 0.5,
    /// c_H 0.01, 200 steps, shaping 10·|v|.
    pub fn chapter() -> Self {
        A2cConfig {
            hidden: 256,
            lr: 7e-4,
            gamma: 0.99,
            lambda: 0.95,
            vf_coef: 0.5,
            ent_coef: 0.01,
            max_steps: 200,
            velocity_bonus: 10.0,
            detach_target: false,
            critic_into_trunk: true,
        }
    }

    fn validate(&self) -> Result<()> {
        let bad = |field: &'static str, reason: String| Err(Error::InvalidConfig { field, reason });
        if self.hidden == 0 || self.max_steps == 0 {
            return bad("a2c sizes", "hidden and max_steps must be > 0".into());
        }
        for (f, v) in [
            ("vf_coef", self.vf_coef),
            ("ent_coef", self.ent_coef),
            ("velocity_bonus", self.velocity_bonus),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return bad(f, format!("must be finite and >= 0, got {v}"));
            }
        }
        if !(0.0..=1.0).contains(&self.gamma) || !(0.0..=1.0).contains(&self.lambda) {
            return bad("gamma/lambda", "must lie in [0, 1]".into());
        }
        Ok(())
    }
}

/// What one training episode measured (serialized: a section's curves, kept with its runs).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EpisodeStats {
    /// Sum of the shaped rewards (what the chapter prints).
    pub shaped_return: f64,
    /// Sum of MountainCar's own rewards: −(steps taken).
    pub env_return: f64,
    /// Whether the car reached the flag (the episode terminated).
    pub reached_goal: bool,
    /// The critic loss MSE(V, R) (shaped-reward units squared).
    pub critic_loss: f64,
}

/// The actor-critic network, its optimiser, the normaliser and the episode buffers.
#[derive(Debug, Clone)]
pub struct A2c {
    cfg: A2cConfig,
    /// The shared trunk 2-h-h (ReLU after both layers).
    pub trunk: Mlp<f32>,
    /// The policy head h-3 (logits).
    pub policy: Mlp<f32>,
    /// The value head h-1.
    pub value: Mlp<f32>,
    opts: [RmsProp; 3],
    /// The state normaliser (updated after every training episode).
    pub norm: RunningNorm,
    env: MountainCar,
    actions: Vec<usize>,
    rewards: Vec<f64>,
    values: Vec<f64>,
    raw_states: Vec<f64>,
    /// Trunk, policy and value: the tapes of one step's forward passes.
    tapes: [Tape<f32>; 3],
    /// The same networks' per-step forward passes over the episode, row after row: the
    /// update's forward passes (the same bits, [`Tape::append`]), taken instead of
    /// recomputed, since neither the parameters nor the inputs (normalised before the
    /// normaliser merges the episode) change in between.
    rollout_tapes: [Tape<f32>; 3],
    grads: [Vec<f32>; 3],
}

const HEAD: Categorical = Categorical::CHAPTER;

impl A2c {
    /// A learner with PyTorch's default init, drawn from `init_rng` in the chapter's module
    /// order (fc1, fc2, actor, critic).
    pub fn new(cfg: &A2cConfig, init_rng: &mut Rng) -> Result<Self> {
        cfg.validate()?;
        let h = cfg.hidden;
        let trunk = Mlp::torch_default(&[2, h, h], Activation::Relu, Activation::Relu, init_rng)?
            .with_accumulate(Accumulate::Fused);
        let policy = Mlp::torch_default(
            &[h, 3],
            Activation::Identity,
            Activation::Identity,
            init_rng,
        )?
        .with_accumulate(Accumulate::Fused);
        let value = Mlp::torch_default(
            &[h, 1],
            Activation::Identity,
            Activation::Identity,
            init_rng,
        )?
        .with_accumulate(Accumulate::Fused);
        let opt = |n| RmsProp::new(n, RmsPropConfig::rmsprop(cfg.lr));
        let opts = [
            opt(trunk.n_params())?,
            opt(policy.n_params())?,
            opt(value.n_params())?,
        ];
        let grads = [
            vec![0.0; trunk.n_params()],
            vec![0.0; policy.n_params()],
            vec![0.0; value.n_params()],
        ];
        let mut env = MountainCar::new();
        env.set_max_steps(Some(cfg.max_steps));
        Ok(A2c {
            cfg: cfg.clone(),
            trunk,
            policy,
            value,
            opts,
            norm: RunningNorm::new(2),
            env,
            actions: Vec::new(),
            rewards: Vec::new(),
            values: Vec::new(),
            raw_states: Vec::new(),
            tapes: [Tape::new(), Tape::new(), Tape::new()],
            rollout_tapes: [Tape::new(), Tape::new(), Tape::new()],
            grads,
        })
    }

    fn normalized(&self, obs: &[f32; 2]) -> [f32; 2] {
        let mut out = [0.0f64; 2];
        self.norm
            .normalize(&[f64::from(obs[0]), f64::from(obs[1])], &mut out);
        [out[0] as f32, out[1] as f32]
    }

    /// (logits, value) of one normalised input.
    fn eval_one(&mut self, x: &[f32; 2]) -> ([f32; 3], f32) {
        let h = self.trunk.forward(x, 1, &mut self.tapes[0]).to_vec();
        let l = self.policy.forward(&h, 1, &mut self.tapes[1]);
        let logits = [l[0], l[1], l[2]];
        let v = self.value.forward(&h, 1, &mut self.tapes[2])[0];
        (logits, v)
    }

    /// Runs one training episode and the update after it; `episode` names it in errors.
    pub fn train_episode(
        &mut self,
        episode: u64,
        env_rng: &mut Rng,
        policy_rng: &mut Rng,
    ) -> Result<EpisodeStats> {
        self.actions.clear();
        self.rewards.clear();
        self.values.clear();
        self.raw_states.clear();
        self.rollout_tapes.iter_mut().for_each(Tape::clear);
        let mut obs = self.env.reset(env_rng)?;
        self.raw_states
            .extend([f64::from(obs[0]), f64::from(obs[1])]);
        let mut env_return = 0.0;
        let terminated = loop {
            let x = self.normalized(&obs);
            let (logits, v) = self.eval_one(&x);
            for (rows, step) in self.rollout_tapes.iter_mut().zip(&self.tapes) {
                rows.append(step);
            }
            let a = HEAD.sample(&logits, policy_rng);
            let step = self.env.step(a)?;
            env_return += step.reward;
            let shaped = step.reward + self.cfg.velocity_bonus * f64::from(step.obs[1]).abs();
            self.actions.push(a);
            self.rewards.push(shaped);
            self.values.push(f64::from(v));
            self.raw_states
                .extend([f64::from(step.obs[0]), f64::from(step.obs[1])]);
            obs = step.obs;
            if step.done() {
                break step.terminated;
            }
        };
        let n = self.rewards.len();
        self.norm.update(&self.raw_states, n + 1);
        let last = self.normalized(&obs);
        let (_, next_value) = self.eval_one(&last);
        let mut dones = vec![false; n];
        dones[n - 1] = terminated;
        let mut adv = vec![0.0; n];
        gae(
            &self.rewards,
            &self.values,
            &dones,
            f64::from(next_value),
            self.cfg.gamma,
            self.cfg.lambda,
            &mut adv,
        )?;
        let loss = self.update(&adv, episode)?;
        Ok(EpisodeStats {
            shaped_return: self.rewards.iter().sum(),
            env_return,
            reached_goal: terminated,
            critic_loss: loss,
        })
    }

    /// The gradient step on the stored episode with raw advantages `adv`; returns the critic
    /// loss.
    fn update(&mut self, adv: &[f64], episode: u64) -> Result<f64> {
        let n = adv.len();
        let targets: Vec<f64> = adv.iter().zip(&self.values).map(|(a, v)| a + v).collect();
        let mean = adv.iter().sum::<f64>() / n as f64;
        // torch's std of one element is NaN; the chapter's episodes always have 2+ steps, and
        // a one-step episode (impossible from MountainCar's start states) would be an error.
        let std = if n > 1 {
            (adv.iter().map(|a| (a - mean) * (a - mean)).sum::<f64>() / (n as f64 - 1.0)).sqrt()
        } else {
            f64::NAN
        };
        let norm_adv: Vec<f64> = adv.iter().map(|a| (a - mean) / (std + 1e-8)).collect();

        // The forward passes over the episode's inputs are the rows recorded while acting.
        assert!(
            self.rollout_tapes.iter().all(|t| t.batch() == n),
            "a2c: one recorded row per step"
        );
        let logits = self.rollout_tapes[1].output().to_vec();
        let values = self.rollout_tapes[2].output().to_vec();
        let mut dlogits = vec![0.0f32; 3 * n];
        let (mut actor, mut ent, mut critic) = (0.0, 0.0, 0.0);
        let inv = 1.0 / n as f64;
        for i in 0..n {
            let row = &logits[3 * i..3 * i + 3];
            let (lp, hh) = HEAD.log_prob_entropy(row, self.actions[i]);
            actor -= lp * norm_adv[i] * inv;
            ent += hh * inv;
            HEAD.backward(
                row,
                self.actions[i],
                -norm_adv[i] * inv,
                -self.cfg.ent_coef * inv,
                &mut dlogits[3 * i..3 * i + 3],
            );
        }
        let mut dvalues = vec![0.0f32; n];
        for i in 0..n {
            let d = f64::from(values[i]) - targets[i];
            critic += d * d * inv;
            if self.cfg.detach_target {
                dvalues[i] = (self.cfg.vf_coef * 2.0 * d * inv) as f32;
            }
            // Otherwise d/dV of (V − (Â + V))² is 2d − 2d = 0 exactly: no gradient.
        }
        let total = actor - self.cfg.ent_coef * ent + self.cfg.vf_coef * critic;
        if !total.is_finite() {
            return Err(Error::NonFinite {
                what: "13.8.3 A2C loss".into(),
                step: episode,
            });
        }
        for g in &mut self.grads {
            g.fill(0.0);
        }
        let mut dh = vec![0.0f32; n * self.cfg.hidden];
        let mut dh_v = vec![0.0f32; n * self.cfg.hidden];
        self.policy.backward(
            &mut self.rollout_tapes[1],
            &dlogits,
            &mut self.grads[1],
            Some(&mut dh),
        );
        self.value.backward(
            &mut self.rollout_tapes[2],
            &dvalues,
            &mut self.grads[2],
            Some(&mut dh_v),
        );
        if self.cfg.critic_into_trunk {
            for (a, b) in dh.iter_mut().zip(&dh_v) {
                *a += *b;
            }
        }
        self.trunk
            .backward(&mut self.rollout_tapes[0], &dh, &mut self.grads[0], None);
        self.opts[0].step(self.trunk.params_mut(), &self.grads[0])?;
        self.opts[1].step(self.policy.params_mut(), &self.grads[1])?;
        self.opts[2].step(self.value.params_mut(), &self.grads[2])?;
        Ok(critic)
    }

    /// Greedy evaluation: `episodes` episodes of MountainCar-v0 (200-step limit) taking the
    /// argmax of the logits, the normaliser frozen. Returns the steps of each episode and
    /// whether it reached the flag.
    pub fn evaluate(&mut self, episodes: usize, rng: &mut Rng) -> Result<Vec<(u32, bool)>> {
        let mut env = MountainCar::new();
        let mut out = Vec::with_capacity(episodes);
        for _ in 0..episodes {
            let mut obs = env.reset(rng)?;
            let mut steps = 0;
            loop {
                let x = self.normalized(&obs);
                let (logits, _) = self.eval_one(&x);
                let step = env.step(argmax(&logits))?;
                steps += 1;
                obs = step.obs;
                if step.done() {
                    out.push((steps, step.terminated));
                    break;
                }
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng;

    fn small(detach_target: bool) -> A2cConfig {
        A2cConfig {
            hidden: 16,
            max_steps: 30,
            detach_target,
            ..A2cConfig::chapter()
        }
    }

    #[test]
    fn faithful_value_head_never_moves_and_corrected_does() {
        for detach in [false, true] {
            let mut l = A2c::new(&small(detach), &mut rng::stream(4, "init")).unwrap();
            let (v0, t0) = (l.value.params().to_vec(), l.trunk.params().to_vec());
            let (mut e, mut p) = (rng::stream(4, "env"), rng::stream(4, "pi"));
            for ep in 0..5 {
                let s = l.train_episode(ep, &mut e, &mut p).unwrap();
                assert_eq!(s.env_return, -30.0);
                assert!(!s.reached_goal);
            }
            assert_ne!(
                l.trunk.params(),
                &t0[..],
                "the actor always trains the trunk"
            );
            assert_eq!(
                l.value.params() == &v0[..],
                !detach,
                "detach_target = {detach}"
            );
        }
    }

    #[test]
    fn a_critic_kept_out_of_the_trunk_leaves_the_trunk_as_the_actor_alone_trains_it() {
        // After one episode both learners have seen the same rollout with the same initial
        // values, so the actor's gradients agree; only the value heads differ.
        let faithful = small(false);
        let shielded = A2cConfig {
            critic_into_trunk: false,
            ..small(true)
        };
        let mut ls: Vec<A2c> = [faithful, shielded]
            .iter()
            .map(|c| A2c::new(c, &mut rng::stream(6, "init")).unwrap())
            .collect();
        for l in &mut ls {
            l.train_episode(0, &mut rng::stream(6, "env"), &mut rng::stream(6, "pi"))
                .unwrap();
        }
        assert_eq!(ls[0].trunk.params(), ls[1].trunk.params());
        assert_ne!(ls[0].value.params(), ls[1].value.params());
    }

    #[test]
    fn normaliser_sees_every_state_of_the_episode() {
        let mut l = A2c::new(&small(false), &mut rng::stream(4, "init")).unwrap();
        l.train_episode(0, &mut rng::stream(4, "env"), &mut rng::stream(4, "pi"))
            .unwrap();
        // 30 steps: the reset state and 30 next states.
        assert!((l.norm.count() - (31.0 + 1e-4)).abs() < 1e-9);
    }

    #[test]
    fn negative_coefficients_are_errors() {
        let mut c = small(true);
        c.ent_coef = -0.1;
        assert!(A2c::new(&c, &mut rng::stream(0, "init")).is_err());
    }
}

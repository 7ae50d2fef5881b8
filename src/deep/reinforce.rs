//! REINFORCE with a learned baseline on Pendulum-v1, as the chapter's 13.8.2 loop, with its two
//! defects switchable.
//!
//! One update ([`Reinforce::collect`] then [`Reinforce::update`]):
//! ```text
//! rollout:    E episodes of T steps (the env's 200-step limit switched off), a ~ N(μ(s), σ(s))
//!             with μ = 2·tanh(u), σ = softplus(v) + 1e-5 (nn::heads::SquashedGaussian)
//! returns:    G_t = r_t + γ·G_{t+1}, backwards over the E·T rewards
//!             faithful: over their concatenation (episode k's returns include episode k+1's
//!             rewards); per_episode_returns: G restarts at 0 at every episode's end;
//!             bootstrap_cut: G restarts at V(s_T) instead, because the episode was cut by
//!             the step count, not ended (Pendulum never terminates)
//! advantage:  Â = (A − mean A)/(std A + 1e-8) with A = G − V(s) (std with n − 1, as torch)
//! actor:      L = −Σ log π · Â − β·mean H, grad-norm clip, AdamW
//!             faithful: the chapter's log-probs have shape [n, 1] and Â shape [n], so the
//!             product broadcasts to n × n and L = −(Σ_i log π_i)(Σ_j Â_j) − β·mean H; since
//!             Σ_j Â_j = 0 up to f32 rounding, only the entropy term and rounding noise move
//!             the policy. per_step_products: the intended Σ_i log π_i·Â_i
//! critic:     MSE(V(s), G), grad-norm clip, AdamW
//! ```
//! Arithmetic as PyTorch's where it matters: returns in f64 (Python floats) then rounded to
//! f32, advantages in f32, the broadcast sum Σ_j Â_j as an f32 pairwise sum (PyTorch's CPU
//! reduction is a cascade of partial sums in an order of its own, so the residual's exact value,
//! though not its size, differs). Every matrix product adds its terms with fused multiply-adds
//! ([`Accumulate::Fused`]): one IEEE rounding per term, the same bits on every machine.

use crate::env::{Env, Pendulum};
use crate::nn::heads::SquashedGaussian;
use crate::nn::kernels::Accumulate;
use crate::nn::{Activation, Adam, AdamConfig, Mlp, Optimizer, Tape, clip_grad_norm, loss};
use crate::rng::{Rng, standard_normal};
use crate::{Error, Result};

/// Settings of one REINFORCE learner (the chapter's in [`ReinforceConfig::chapter`]).
///
/// Serialized inside the `config` of the sections that train it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ReinforceConfig {
    /// Width of both hidden layers of actor and critic.
    pub hidden: usize,
    /// AdamW learning rate of the actor (> 0).
    pub lr_actor: f64,
    /// AdamW learning rate of the critic (> 0).
    pub lr_critic: f64,
    /// Discount γ in [0, 1].
    pub gamma: f64,
    /// Episodes collected per update (≥ 1).
    pub episodes_per_update: usize,
    /// Steps per episode (≥ 2; Pendulum never terminates, so every episode has this length).
    pub steps_per_episode: usize,
    /// Entropy bonus β (≥ 0).
    pub entropy_beta: f64,
    /// Global gradient-norm clip of each network (> 0).
    pub clip: f64,
    /// Fix 1: returns restart at every episode boundary.
    pub per_episode_returns: bool,
    /// Fix 2: the actor loss multiplies each step's log-probability by its own advantage.
    pub per_step_products: bool,
    /// Fix 3 (needs fix 1): an episode's last return bootstraps from the critic, G_{T−1} =
    /// r_{T−1} + γ·V(s_T), since the cut at `steps_per_episode` is a time limit, not an end.
    pub bootstrap_cut: bool,
}

impl ReinforceConfig {
    /// The chapter's settings, both defects kept: 3-128-128, lr 3e-4 / 1e-3, γ 0.99, 4 × 300
    /// steps, β 0.01, clip 1.0.
    pub fn chapter() -> Self {
        ReinforceConfig {
            hidden: 128,
            lr_actor: 3e-4,
            lr_critic: 1e-3,
            gamma: 0.99,
            episodes_per_update: 4,
            steps_per_episode: 300,
            entropy_beta: 0.01,
            clip: 1.0,
            per_episode_returns: false,
            per_step_products: false,
            bootstrap_cut: false,
        }
    }

    fn validate(&self) -> Result<()> {
        let bad = |field: &'static str, reason: String| Err(Error::InvalidConfig { field, reason });
        if self.hidden == 0 || self.episodes_per_update == 0 || self.steps_per_episode < 2 {
            return bad(
                "reinforce sizes",
                format!(
                    "need hidden > 0, episodes_per_update > 0, steps_per_episode >= 2; got {}, {}, {}",
                    self.hidden, self.episodes_per_update, self.steps_per_episode
                ),
            );
        }
        if !(0.0..=1.0).contains(&self.gamma) {
            return bad("gamma", format!("must be in [0, 1], got {}", self.gamma));
        }
        if !(self.entropy_beta >= 0.0 && self.entropy_beta.is_finite()) {
            return bad(
                "entropy_beta",
                format!("must be >= 0, got {}", self.entropy_beta),
            );
        }
        if !(self.clip > 0.0 && self.clip.is_finite()) {
            return bad("clip", format!("must be > 0, got {}", self.clip));
        }
        if self.bootstrap_cut && !self.per_episode_returns {
            return bad(
                "bootstrap_cut",
                "bootstrapping the cut needs per_episode_returns (the concatenated returns have no cut)".into(),
            );
        }
        Ok(())
    }
}

/// What one update measured.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct UpdateStats {
    /// Total reward per episode, averaged over the update's episodes (reward units per
    /// `steps_per_episode` steps; the random policy gets about −1,800 per 300 steps).
    pub avg_reward: f64,
    /// Mean entropy of the policy over the update's steps (nats).
    pub avg_entropy: f64,
    /// The actor loss as the chapter computes it (including its broadcast when faithful).
    pub actor_loss: f64,
    /// The critic's MSE (reward units squared).
    pub critic_loss: f64,
    /// Σ_j Â_j in f32: the factor the faithful broadcast multiplies every log-probability by.
    pub adv_sum: f64,
}

/// REINFORCE with a baseline: actor, critic, their optimisers and the rollout buffers.
#[derive(Debug, Clone)]
pub struct Reinforce {
    cfg: ReinforceConfig,
    head: SquashedGaussian,
    /// The actor 3-h-h-2 (ReLU), whose outputs are the head's `[u, v]`.
    pub actor: Mlp<f32>,
    /// The critic 3-h-h-1 (ReLU).
    pub critic: Mlp<f32>,
    actor_opt: Adam,
    critic_opt: Adam,
    /// One environment per episode of an update, stepped together.
    envs: Vec<Pendulum>,
    /// The rollout's normal draws, episode after episode.
    noise: Vec<f64>,
    obs: Vec<f32>,
    /// The observation after each episode's last step (what the cut bootstraps from).
    final_obs: Vec<f32>,
    actions: Vec<f64>,
    rewards: Vec<f64>,
    tape: Tape<f32>,
    /// The actor's per-step forward passes of the collected episodes, row after row: the
    /// update's forward pass over them, which `update` takes instead of recomputing it (the
    /// parameters have not moved since). Empty once an update has used it.
    rollout_tape: Tape<f32>,
    critic_tape: Tape<f32>,
    actor_grads: Vec<f32>,
    critic_grads: Vec<f32>,
}

/// Pairwise f32 sum (blocks of 8 summed in order, halves combined recursively).
fn pairwise_sum(xs: &[f32]) -> f32 {
    if xs.len() <= 8 {
        let mut s = 0.0f32;
        for &x in xs {
            s += x;
        }
        s
    } else {
        let (a, b) = xs.split_at(xs.len() / 2);
        pairwise_sum(a) + pairwise_sum(b)
    }
}

impl Reinforce {
    /// A learner with PyTorch's default init (actor from `actor_rng`, critic from
    /// `critic_rng`) and AdamW with PyTorch's defaults (weight decay 0.01).
    pub fn new(cfg: &ReinforceConfig, actor_rng: &mut Rng, critic_rng: &mut Rng) -> Result<Self> {
        cfg.validate()?;
        let h = cfg.hidden;
        let actor = Mlp::torch_default(
            &[3, h, h, 2],
            Activation::Relu,
            Activation::Identity,
            actor_rng,
        )?
        .with_accumulate(Accumulate::Fused);
        let critic = Mlp::torch_default(
            &[3, h, h, 1],
            Activation::Relu,
            Activation::Identity,
            critic_rng,
        )?
        .with_accumulate(Accumulate::Fused);
        let actor_opt = Adam::new(actor.n_params(), AdamConfig::adamw(cfg.lr_actor))?;
        let critic_opt = Adam::new(critic.n_params(), AdamConfig::adamw(cfg.lr_critic))?;
        let mut env = Pendulum::new();
        // The chapter's loop reads only `terminated`, so Pendulum's 200-step limit never ends
        // an episode; its own step count does.
        env.set_max_steps(None);
        let n = cfg.episodes_per_update * cfg.steps_per_episode;
        Ok(Reinforce {
            cfg: cfg.clone(),
            head: SquashedGaussian::CHAPTER,
            actor_grads: vec![0.0; actor.n_params()],
            critic_grads: vec![0.0; critic.n_params()],
            actor,
            critic,
            actor_opt,
            critic_opt,
            envs: vec![env; cfg.episodes_per_update],
            noise: Vec::with_capacity(n),
            obs: Vec::with_capacity(3 * n),
            final_obs: Vec::with_capacity(3 * cfg.episodes_per_update),
            actions: Vec::with_capacity(n),
            rewards: Vec::with_capacity(n),
            tape: Tape::new(),
            rollout_tape: Tape::new(),
            critic_tape: Tape::new(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &ReinforceConfig {
        &self.cfg
    }

    /// Collects the update's episodes: starts from `env_rng`, actions from `policy_rng`.
    pub fn collect(&mut self, env_rng: &mut Rng, policy_rng: &mut Rng) -> Result<()> {
        let (episodes, steps) = (self.cfg.episodes_per_update, self.cfg.steps_per_episode);
        let n = episodes * steps;
        // The chapter plays its episodes one after another with one policy; here they step
        // together, one forward pass of `episodes` rows per step, which reads the weights once
        // for all of them. Every random draw is the one the chapter's order makes: the starts
        // come from `env_rng` alone (the steps are deterministic) and the actions' normal
        // draws from `policy_rng` alone, so both are drawn up front in that order, and each
        // row of a product is summed in the same order whatever the batch (Tape::put_row).
        let mut states = std::mem::take(&mut self.final_obs);
        states.clear();
        for env in &mut self.envs {
            states.extend_from_slice(&env.reset(env_rng)?);
        }
        self.noise.clear();
        self.noise
            .extend((0..n).map(|_| standard_normal(policy_rng)));
        // Laid out episode after episode, as the chapter's buffers are.
        let at = |episode: usize, step: usize| episode * steps + step;
        self.obs.clear();
        self.obs.resize(3 * n, 0.0);
        self.actions.clear();
        self.actions.resize(n, 0.0);
        self.rewards.clear();
        self.rewards.resize(n, 0.0);
        let mut a = [0.0f64];
        for t in 0..steps {
            let rows = self.actor.forward(&states, episodes, &mut self.tape);
            for (e, env) in self.envs.iter_mut().enumerate() {
                let i = at(e, t);
                self.head
                    .sample_given(&rows[2 * e..2 * e + 2], &self.noise[i..i + 1], &mut a);
                // `action.item()` of an f32 sample: the log-probability is of the f32 value.
                let u = a[0] as f32;
                let step = env.step(u)?;
                let state = &mut states[3 * e..3 * e + 3];
                self.obs[3 * i..3 * i + 3].copy_from_slice(state);
                self.actions[i] = f64::from(u);
                self.rewards[i] = step.reward;
                state.copy_from_slice(&step.obs);
            }
            if t == 0 {
                self.rollout_tape.zeroed_like(&self.tape, n);
            }
            for e in 0..episodes {
                self.rollout_tape.put_row(at(e, t), &self.tape, e);
            }
        }
        self.final_obs = states;
        Ok(())
    }

    /// The critic's targets G_t (f32), as the variant's fixes say: over the concatenation, per
    /// episode, or per episode with the cut bootstrapped from V(s_T).
    fn returns(&mut self) -> Vec<f32> {
        let cfg = &self.cfg;
        let n = self.rewards.len();
        // V(s_T) of every episode's last observation, before the critic's tape is taken by the
        // batch below.
        let cut_values: Vec<f64> = if cfg.bootstrap_cut {
            self.critic
                .forward(
                    &self.final_obs,
                    cfg.episodes_per_update,
                    &mut self.critic_tape,
                )
                .iter()
                .map(|&v| f64::from(v))
                .collect()
        } else {
            Vec::new()
        };
        // Returns in f64 (the chapter's Python floats), then f32 (`torch.FloatTensor`).
        let mut returns = vec![0.0f32; n];
        let mut g = 0.0f64;
        for t in (0..n).rev() {
            if cfg.per_episode_returns && (t + 1) % cfg.steps_per_episode == 0 {
                g = if cfg.bootstrap_cut {
                    cut_values[t / cfg.steps_per_episode]
                } else {
                    0.0
                };
            }
            g = self.rewards[t] + cfg.gamma * g;
            returns[t] = g as f32;
        }
        returns
    }

    /// One actor and one critic step on the collected episodes; `update` names the update in
    /// errors. Fails with [`Error::NonFinite`] if a loss is not finite.
    pub fn update(&mut self, update: u64) -> Result<UpdateStats> {
        let n = self.rewards.len();
        assert!(n > 0, "reinforce: update before collect");
        let returns = self.returns();
        let cfg = &self.cfg;
        let values = self
            .critic
            .forward(&self.obs, n, &mut self.critic_tape)
            .to_vec();
        // ANCHOR: reinforce_advantage
        let raw: Vec<f32> = returns.iter().zip(&values).map(|(r, v)| r - v).collect();
        let mean = raw.iter().map(|&x| f64::from(x)).sum::<f64>() / n as f64;
        let var = raw
            .iter()
            .map(|&x| {
                let d = f64::from(x) - mean;
                d * d
            })
            .sum::<f64>()
            / (n as f64 - 1.0);
        let (mean32, std32) = (mean as f32, var.sqrt() as f32);
        let adv: Vec<f32> = raw.iter().map(|&x| (x - mean32) / (std32 + 1e-8)).collect();
        let adv_sum = pairwise_sum(&adv);
        // ANCHOR_END: reinforce_advantage

        // ANCHOR: reinforce_estimator
        // Actor: the forward pass over the collected rows is the one `collect` recorded (the
        // same bits, Tape::append), unless an update has already used it.
        if self.rollout_tape.batch() != n {
            self.actor.forward(&self.obs, n, &mut self.rollout_tape);
        }
        let outs = self.rollout_tape.output().to_vec();
        let mut dout = vec![0.0f32; 2 * n];
        let g_ent = -cfg.entropy_beta / n as f64;
        let (mut sum_lp, mut sum_lp_adv, mut sum_h) = (0.0, 0.0, 0.0);
        for i in 0..n {
            let row = &outs[2 * i..2 * i + 2];
            let act = &self.actions[i..i + 1];
            let (lp, h) = self.head.log_prob_entropy(row, act);
            sum_lp += lp;
            sum_lp_adv += lp * f64::from(adv[i]);
            sum_h += h;
            let g_logp = if cfg.per_step_products {
                -f64::from(adv[i])
            } else {
                -f64::from(adv_sum)
            };
            self.head
                .backward(row, act, g_logp, g_ent, &mut dout[2 * i..2 * i + 2]);
        }
        let avg_entropy = sum_h / n as f64;
        let actor_loss = if cfg.per_step_products {
            -sum_lp_adv
        } else {
            -sum_lp * f64::from(adv_sum)
        } - cfg.entropy_beta * avg_entropy;
        // ANCHOR_END: reinforce_estimator
        if !actor_loss.is_finite() {
            return Err(Error::NonFinite {
                what: "13.8.2 REINFORCE actor loss".into(),
                step: update,
            });
        }
        self.actor_grads.fill(0.0);
        self.actor
            .backward(&mut self.rollout_tape, &dout, &mut self.actor_grads, None);
        // The parameters move below: a second update on the same rollout recomputes.
        self.rollout_tape.clear();
        clip_grad_norm(&mut [&mut self.actor_grads], cfg.clip)?;
        self.actor_opt
            .step(self.actor.params_mut(), &self.actor_grads)?;

        // Critic.
        let mut dv = vec![0.0f32; n];
        let critic_loss = loss::mse(&values, &returns, &mut dv);
        if !critic_loss.is_finite() {
            return Err(Error::NonFinite {
                what: "13.8.2 REINFORCE critic loss".into(),
                step: update,
            });
        }
        self.critic_grads.fill(0.0);
        self.critic
            .backward(&mut self.critic_tape, &dv, &mut self.critic_grads, None);
        clip_grad_norm(&mut [&mut self.critic_grads], cfg.clip)?;
        self.critic_opt
            .step(self.critic.params_mut(), &self.critic_grads)?;

        let avg_reward = self.rewards.iter().sum::<f64>() / cfg.episodes_per_update as f64;
        Ok(UpdateStats {
            avg_reward,
            avg_entropy,
            actor_loss,
            critic_loss,
            adv_sum: f64::from(adv_sum),
        })
    }

    /// The deterministic action μ(s) = 2·tanh(u(s)) (Nm, in (−2, 2)).
    pub fn mean_action(&mut self, obs: &[f32; 3]) -> f32 {
        let row = self.actor.forward(obs, 1, &mut self.tape);
        let (mut m, mut s) = ([0.0], [0.0]);
        self.head.mean_std(row, &mut m, &mut s);
        m[0] as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng;

    fn small(per_episode_returns: bool, per_step_products: bool) -> ReinforceConfig {
        ReinforceConfig {
            hidden: 8,
            episodes_per_update: 2,
            steps_per_episode: 5,
            per_episode_returns,
            per_step_products,
            ..ReinforceConfig::chapter()
        }
    }

    fn learner(cfg: &ReinforceConfig) -> Reinforce {
        Reinforce::new(cfg, &mut rng::stream(1, "a"), &mut rng::stream(1, "c")).unwrap()
    }

    #[test]
    fn faithful_broadcast_factor_is_rounding_noise() {
        let mut f = learner(&small(false, false));
        f.collect(&mut rng::stream(2, "env"), &mut rng::stream(2, "pi"))
            .unwrap();
        let s = f.update(0).unwrap();
        // The normalised advantages sum to zero up to f32 rounding of ten values.
        assert!(s.adv_sum.abs() < 1e-5, "{}", s.adv_sum);
        assert!(s.avg_reward < 0.0 && s.critic_loss > 0.0);
    }

    #[test]
    fn per_episode_returns_do_not_leak_across_the_boundary() {
        // With γ = 1 the first step's concatenated return is the sum of all ten rewards, the
        // per-episode one the sum of the first five; the critic loss differs accordingly, and
        // the rollouts (same seeds) are identical.
        let mut cfgs = [small(false, true), small(true, true)];
        for c in &mut cfgs {
            c.gamma = 1.0;
        }
        let mut ls: Vec<Reinforce> = cfgs.iter().map(learner).collect();
        for l in &mut ls {
            l.collect(&mut rng::stream(2, "env"), &mut rng::stream(2, "pi"))
                .unwrap();
        }
        assert_eq!(ls[0].rewards, ls[1].rewards);
        let sa = ls[0].update(0).unwrap();
        let sb = ls[1].update(0).unwrap();
        assert_ne!(sa.critic_loss, sb.critic_loss);
        // The per-episode targets are smaller in magnitude (half the rewards at most).
        assert!(sb.critic_loss < sa.critic_loss);
    }

    #[test]
    fn the_cut_bootstraps_from_the_critic() {
        // Same rollout; with the bootstrap every return of an episode is shifted by
        // γ^(T−t)·V(s_T), so the critic targets (and its loss) change, and the last step's
        // target is exactly r + γ·V(s_T).
        let mut plain = small(true, true);
        plain.gamma = 1.0;
        let boot = ReinforceConfig {
            bootstrap_cut: true,
            ..plain.clone()
        };
        let mut ls = [learner(&plain), learner(&boot)];
        for l in &mut ls {
            l.collect(&mut rng::stream(2, "env"), &mut rng::stream(2, "pi"))
                .unwrap();
        }
        assert_eq!(ls[0].rewards, ls[1].rewards);
        assert_eq!(ls[1].final_obs.len(), 3 * 2);
        let v_last = {
            let l = &mut ls[1];
            let mut tape = Tape::new();
            f64::from(l.critic.forward(&l.final_obs[3..6], 1, &mut tape)[0])
        };
        assert!(v_last != 0.0);
        let (ra, rb) = (ls[0].returns(), ls[1].returns());
        let r_last = *ls[1].rewards.last().unwrap();
        assert_eq!(ra[9], r_last as f32);
        assert_eq!(rb[9], (r_last + v_last) as f32);
        // The first episode's returns shift by V(s_5) of its own cut, not by the second's.
        let v_first = {
            let l = &mut ls[1];
            let mut tape = Tape::new();
            f64::from(l.critic.forward(&l.final_obs[0..3], 1, &mut tape)[0])
        };
        let r4 = ls[1].rewards[4];
        assert_eq!(rb[4], (r4 + v_first) as f32);
        let sa = ls[0].update(0).unwrap();
        let sb = ls[1].update(0).unwrap();
        assert_ne!(sa.critic_loss, sb.critic_loss);
        // Bootstrapping without per-episode returns is refused.
        let bad = ReinforceConfig {
            per_episode_returns: false,
            ..boot
        };
        assert!(Reinforce::new(&bad, &mut rng::stream(1, "a"), &mut rng::stream(1, "c")).is_err());
    }

    #[test]
    fn the_update_reuses_the_rollouts_forward_pass_bit_for_bit() {
        // Widths with register tiles and leftover columns; one learner recomputes the actor's
        // forward pass (its recorded rows dropped), the other takes the rollout's.
        let cfg = ReinforceConfig {
            hidden: 40,
            ..small(false, true)
        };
        let mut kept = learner(&cfg);
        kept.collect(&mut rng::stream(2, "env"), &mut rng::stream(2, "pi"))
            .unwrap();
        let mut recomputed = kept.clone();
        recomputed.rollout_tape.clear();
        let (a, b) = (kept.update(0).unwrap(), recomputed.update(0).unwrap());
        assert_eq!(a, b);
        let bits = |v: &[f32]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(kept.actor.params()), bits(recomputed.actor.params()));
        // A second update on the same rollout sees the moved parameters.
        let (a, b) = (kept.update(1).unwrap(), recomputed.update(1).unwrap());
        assert_eq!(a, b);
        assert_eq!(bits(kept.actor.params()), bits(recomputed.actor.params()));
    }

    #[test]
    fn episodes_stepped_together_are_the_episodes_played_one_after_another() {
        // The chapter's order, written out: each episode from its own reset to its end, one
        // single-row forward pass and one normal draw per step. Widths with register tiles
        // and leftover columns, three episodes.
        let cfg = ReinforceConfig {
            hidden: 40,
            episodes_per_update: 3,
            ..small(false, true)
        };
        let mut l = learner(&cfg);
        l.collect(&mut rng::stream(2, "env"), &mut rng::stream(2, "pi"))
            .unwrap();
        let (mut env_rng, mut pi_rng) = (rng::stream(2, "env"), rng::stream(2, "pi"));
        let mut env = l.envs[0].clone();
        let (mut tape, mut rows) = (Tape::new(), Tape::new());
        let (mut obs, mut actions, mut rewards, mut finals) = (vec![], vec![], vec![], vec![]);
        for _ in 0..cfg.episodes_per_update {
            let mut o = env.reset(&mut env_rng).unwrap();
            for _ in 0..cfg.steps_per_episode {
                let mut a = [0.0];
                let row = l.actor.forward(&o, 1, &mut tape);
                l.head.sample(row, &mut pi_rng, &mut a);
                rows.append(&tape);
                let u = a[0] as f32;
                let step = env.step(u).unwrap();
                obs.extend_from_slice(&o);
                actions.push(f64::from(u));
                rewards.push(step.reward);
                o = step.obs;
            }
            finals.extend_from_slice(&o);
        }
        let bits = |v: &[f32]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&l.obs), bits(&obs));
        assert_eq!(l.actions, actions);
        assert_eq!(l.rewards, rewards);
        assert_eq!(bits(&l.final_obs), bits(&finals));
        assert_eq!(l.rollout_tape.batch(), rows.batch());
        assert_eq!(bits(l.rollout_tape.output()), bits(rows.output()));
        // The episodes differ (their starts and draws do), so the layout is tested.
        assert_ne!(
            bits(&obs[..3]),
            bits(&obs[3 * cfg.steps_per_episode..][..3])
        );
    }

    #[test]
    fn invalid_settings_are_errors() {
        let mut c = small(true, true);
        c.gamma = 1.5;
        assert!(Reinforce::new(&c, &mut rng::stream(1, "a"), &mut rng::stream(1, "c")).is_err());
        let mut c = small(true, true);
        c.steps_per_episode = 1;
        assert!(Reinforce::new(&c, &mut rng::stream(1, "a"), &mut rng::stream(1, "c")).is_err());
    }
}

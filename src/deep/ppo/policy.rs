//! The actor-critic: separate policy and value MLPs and the state-independent log-std.

use crate::Result;
use crate::nn::kernels::Accumulate;
use crate::nn::{Activation, Mlp, Tape};
use crate::rng::Rng;

/// SB3's orthogonal-initialisation gain of every hidden layer of both networks, √2
/// (`ActorCriticPolicy`'s `module_gains`).
pub const HIDDEN_GAIN: f64 = std::f64::consts::SQRT_2;

/// SB3's orthogonal-initialisation gain of the policy network's action head: a small one, so
/// the initial mean is almost zero in every state.
pub const POLICY_HEAD_GAIN: f64 = 0.01;

/// SB3's orthogonal-initialisation gain of the value network's head.
pub const VALUE_HEAD_GAIN: f64 = 1.0;

/// SB3's `ActorCriticPolicy` for Box actions: policy MLP (mean), value MLP, log-std vector.
#[derive(Debug, Clone, PartialEq)]
pub struct ActorCritic {
    /// Policy network `obs → hidden… → act_dim` (tanh hidden, linear mean head).
    pub pi: Mlp<f32>,
    /// Value network `obs → hidden… → 1` (tanh hidden, linear head).
    pub vf: Mlp<f32>,
    /// State-independent log standard deviation per action dimension (nats).
    pub log_std: Vec<f32>,
}

impl ActorCritic {
    /// SB3's initialisation: orthogonal weights ([`HIDDEN_GAIN`] hidden, [`POLICY_HEAD_GAIN`]
    /// action head, [`VALUE_HEAD_GAIN`] value head),
    /// zero biases, log-std `log_std_init`; the policy net is drawn before the value net.
    pub fn sb3(
        obs_dim: usize,
        act_dim: usize,
        hidden: &[usize],
        log_std_init: f64,
        rng: &mut Rng,
    ) -> Result<Self> {
        let sizes = |out: usize| {
            let mut s = vec![obs_dim];
            s.extend_from_slice(hidden);
            s.push(out);
            s
        };
        let gains = |head: f64| {
            let mut g = vec![HIDDEN_GAIN; hidden.len()];
            g.push(head);
            g
        };
        let pi = Mlp::orthogonal(
            &sizes(act_dim),
            Activation::Tanh,
            Activation::Identity,
            &gains(POLICY_HEAD_GAIN),
            rng,
        )?;
        let vf = Mlp::orthogonal(
            &sizes(1),
            Activation::Tanh,
            Activation::Identity,
            &gains(VALUE_HEAD_GAIN),
            rng,
        )?;
        // Fused multiply-adds in every matrix product: half the instructions of separate ones
        // where the CPU has FMA (PyTorch's CPU kernels fuse too), the same bits everywhere.
        Ok(ActorCritic {
            pi: pi.with_accumulate(Accumulate::Fused),
            vf: vf.with_accumulate(Accumulate::Fused),
            log_std: vec![log_std_init as f32; act_dim],
        })
    }

    /// Deterministic action of one observation (the Gaussian mean, unclipped).
    pub fn mean_action(&self, obs: &[f32], tape: &mut Tape<f32>) -> Vec<f32> {
        self.pi.forward(obs, 1, tape).to_vec()
    }

    /// V(obs) of one observation.
    pub fn value(&self, obs: &[f32], tape: &mut Tape<f32>) -> f32 {
        self.vf.forward(obs, 1, tape)[0]
    }
}

//! Deep Q-networks: the Q-network (plain or dueling), a uniform replay buffer, and the learner
//! that does one gradient step per call (plain or Double DQN targets).
//!
//! One training step on a batch of B transitions (s, a, r, s′, d):
//! ```text
//! target:  y = r + (γ · next) · (1 − d),  next = max_a′ Q_target(s′, a′)              (DQN)
//!                                         next = Q_target(s′, argmax_a′ Q_online(s′, a′)) (Double)
//! loss:    L = (1/B) Σ_b (Q_online(s_b, a_b) − y_b)²       then one Adam step on L
//! ```
//! in f32 and in this expression order (the chapter's `rewards + gamma * next_q * (1 - dones)`).
//! A learner can instead fit the Huber loss (PyTorch's `smooth_l1_loss`, δ = 1) and clip the
//! gradient by its global norm before the Adam step ([`Learner::with_objective`]), as
//! stable-baselines3's DQN does.
//! The network's matrix products add their terms with fused multiply-adds
//! ([`Accumulate::Fused`]): one IEEE rounding per term, the same bits on every machine.

use crate::nn::kernels::Accumulate;
use crate::nn::{Activation, Adam, AdamConfig, Mlp, Optimizer, Tape, argmax, clip_grad_norm, loss};
use crate::rng::Rng;
use crate::{Error, Result};
use rand::RngExt;
use serde::{Deserialize, Serialize};

/// The loss a learner fits its predictions Q(s, a) to the targets y with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TdLoss {
    /// Mean squared error (`F.mse_loss`): the chapter's loss and CleanRL's.
    Mse,
    /// Huber with δ = 1 (`F.smooth_l1_loss`): stable-baselines3's DQN loss.
    Huber,
}

impl TdLoss {
    /// The loss of `pred` against `target` (mean over the batch), with dL/dpred in `grad`.
    pub fn apply(self, pred: &[f32], target: &[f32], grad: &mut [f32]) -> f64 {
        match self {
            TdLoss::Mse => loss::mse(pred, target, grad),
            TdLoss::Huber => loss::huber(pred, target, 1.0, grad),
        }
    }
}

/// How the network's last layer becomes Q-values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Head {
    /// The last layer outputs one Q-value per action.
    Plain,
    /// The last layer outputs `[V, A_0, …, A_{k−1}]` (a value and an advantage stream, both
    /// linear on the shared features) and Q = V + (A − mean A).
    Dueling,
}

/// How the bootstrap value of the next state is formed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TargetRule {
    /// max_a′ Q_target(s′, a′).
    Max,
    /// Double DQN: the online network picks a′, the target network values it.
    Double,
}

/// A Q-network: an MLP of f32 with ReLU hidden layers and a [`Head`].
#[derive(Debug, Clone, PartialEq)]
pub struct QNet {
    /// The underlying network (outputs `actions`, or `actions + 1` for a dueling head).
    pub net: Mlp<f32>,
    /// The head.
    pub head: Head,
    /// Number of actions.
    pub actions: usize,
}

impl QNet {
    /// `obs → hidden… → Q` with PyTorch's default Linear init from `rng`. `hidden` may be empty
    /// (a linear Q-function); `actions ≥ 1`.
    pub fn new(
        obs: usize,
        hidden: &[usize],
        actions: usize,
        head: Head,
        rng: &mut Rng,
    ) -> Result<Self> {
        if actions == 0 {
            return Err(Error::InvalidConfig {
                field: "actions",
                reason: "a Q-network needs at least one action".to_string(),
            });
        }
        let outputs = match head {
            Head::Plain => actions,
            Head::Dueling => actions + 1,
        };
        let mut sizes = vec![obs];
        sizes.extend_from_slice(hidden);
        sizes.push(outputs);
        Ok(QNet {
            net: Mlp::torch_default(&sizes, Activation::Relu, Activation::Identity, rng)?
                .with_accumulate(Accumulate::Fused),
            head,
            actions,
        })
    }

    /// Q-values of `batch` observations (`batch × obs`) into `q` (`batch × actions`), recorded
    /// on `tape` for a later [`QNet::backward`].
    pub fn forward(&self, x: &[f32], batch: usize, tape: &mut Tape<f32>, q: &mut Vec<f32>) {
        let out = self.net.forward(x, batch, tape);
        q.clear();
        match self.head {
            Head::Plain => q.extend_from_slice(out),
            Head::Dueling => {
                q.resize(batch * self.actions, 0.0);
                loss::dueling_forward(out, batch, self.actions, q);
            }
        }
    }

    /// Adds dL/dθ into `grads` from dL/dQ (`batch × actions`) for the pass on `tape`;
    /// `scratch` holds the head gradient of a dueling network.
    pub fn backward(
        &self,
        tape: &mut Tape<f32>,
        dq: &[f32],
        grads: &mut [f32],
        scratch: &mut Vec<f32>,
    ) {
        match self.head {
            Head::Plain => self.net.backward(tape, dq, grads, None),
            Head::Dueling => {
                let batch = tape.batch();
                scratch.clear();
                scratch.resize(batch * (self.actions + 1), 0.0);
                loss::dueling_backward(dq, batch, self.actions, scratch);
                self.net.backward(tape, scratch, grads, None);
            }
        }
    }

    /// The greedy action for one observation (first on ties, as `torch.argmax`).
    pub fn greedy(&self, obs: &[f32], tape: &mut Tape<f32>, q: &mut Vec<f32>) -> usize {
        self.forward(obs, 1, tape, q);
        argmax(q)
    }
}

/// A replay buffer of fixed capacity that drops its oldest transition when full (Python's
/// `deque(maxlen=capacity)`), sampled uniformly without replacement (`random.sample`).
#[derive(Debug, Clone)]
pub struct Replay {
    obs_dim: usize,
    capacity: usize,
    next: usize,
    len: usize,
    states: Vec<f32>,
    actions: Vec<usize>,
    rewards: Vec<f32>,
    next_states: Vec<f32>,
    dones: Vec<f32>,
    stamp: Vec<u64>,
    draw: u64,
}

/// A sampled minibatch, reused between steps.
#[derive(Debug, Clone, Default)]
pub struct Batch {
    /// `B × obs` states.
    pub states: Vec<f32>,
    /// Actions taken.
    pub actions: Vec<usize>,
    /// Rewards.
    pub rewards: Vec<f32>,
    /// `B × obs` next states.
    pub next_states: Vec<f32>,
    /// 1.0 where the next state is terminal (no bootstrap), else 0.0.
    pub dones: Vec<f32>,
}

impl Batch {
    /// `n` synthetic CartPole-shaped transitions (states and next states uniform in
    /// [−0.5, 0.5), random actions, reward 1, none terminal), drawn from `rng`: the fixed input
    /// of the DQN-update benchmark and instruction-count workload.
    pub fn synthetic(rng: &mut Rng, n: usize) -> Batch {
        let mut batch = Batch::default();
        for _ in 0..n {
            for _ in 0..4 {
                batch.states.push(rng.random::<f32>() - 0.5);
                batch.next_states.push(rng.random::<f32>() - 0.5);
            }
            batch.actions.push(rng.random_range(0..2));
            batch.rewards.push(1.0);
            batch.dones.push(0.0);
        }
        batch
    }

    /// Number of transitions.
    pub fn len(&self) -> usize {
        self.actions.len()
    }

    /// Whether the batch is empty.
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }
}

impl Replay {
    /// An empty buffer for `capacity ≥ 1` transitions of `obs_dim`-wide observations.
    pub fn new(capacity: usize, obs_dim: usize) -> Result<Self> {
        if capacity == 0 || obs_dim == 0 {
            return Err(Error::InvalidConfig {
                field: "replay",
                reason: format!("capacity {capacity} and obs_dim {obs_dim} must be positive"),
            });
        }
        Ok(Replay {
            obs_dim,
            capacity,
            next: 0,
            len: 0,
            states: vec![0.0; capacity * obs_dim],
            actions: vec![0; capacity],
            rewards: vec![0.0; capacity],
            next_states: vec![0.0; capacity * obs_dim],
            dones: vec![0.0; capacity],
            stamp: vec![0; capacity],
            draw: 0,
        })
    }

    /// Number of stored transitions.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Appends a transition, overwriting the oldest one when full.
    pub fn push(&mut self, s: &[f32], a: usize, r: f32, s2: &[f32], done: bool) {
        let d = self.obs_dim;
        let i = self.next;
        self.states[i * d..(i + 1) * d].copy_from_slice(s);
        self.next_states[i * d..(i + 1) * d].copy_from_slice(s2);
        self.actions[i] = a;
        self.rewards[i] = r;
        self.dones[i] = if done { 1.0 } else { 0.0 };
        self.next = (i + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
    }

    /// Fills `out` with `k ≤ len` distinct transitions, a uniformly random subset (Floyd's
    /// algorithm: exactly k draws from `rng`).
    pub fn sample(&mut self, k: usize, rng: &mut Rng, out: &mut Batch) -> Result<()> {
        if k == 0 || k > self.len {
            return Err(Error::InvalidConfig {
                field: "batch_size",
                reason: format!("cannot sample {k} of {} transitions", self.len),
            });
        }
        // Every sample gets a fresh stamp, so membership needs no clearing.
        self.draw += 1;
        let d = self.obs_dim;
        out.states.clear();
        out.next_states.clear();
        out.actions.clear();
        out.rewards.clear();
        out.dones.clear();
        for j in self.len - k..self.len {
            let t = rng.random_range(0..=j);
            let i = if self.stamp[t] == self.draw { j } else { t };
            self.stamp[i] = self.draw;
            out.states
                .extend_from_slice(&self.states[i * d..(i + 1) * d]);
            out.next_states
                .extend_from_slice(&self.next_states[i * d..(i + 1) * d]);
            out.actions.push(self.actions[i]);
            out.rewards.push(self.rewards[i]);
            out.dones.push(self.dones[i]);
        }
        Ok(())
    }
}

impl Replay {
    /// Fills `out` with `k ≥ 1` transitions drawn uniformly and independently (with
    /// replacement), as stable-baselines3's `ReplayBuffer.sample` does: exactly k draws from
    /// `rng`. Fails on an empty buffer.
    pub fn sample_with_replacement(&self, k: usize, rng: &mut Rng, out: &mut Batch) -> Result<()> {
        if k == 0 || self.len == 0 {
            return Err(Error::InvalidConfig {
                field: "batch_size",
                reason: format!("cannot sample {k} of {} transitions", self.len),
            });
        }
        let d = self.obs_dim;
        out.states.clear();
        out.next_states.clear();
        out.actions.clear();
        out.rewards.clear();
        out.dones.clear();
        for _ in 0..k {
            let i = rng.random_range(0..self.len);
            out.states
                .extend_from_slice(&self.states[i * d..(i + 1) * d]);
            out.next_states
                .extend_from_slice(&self.next_states[i * d..(i + 1) * d]);
            out.actions.push(self.actions[i]);
            out.rewards.push(self.rewards[i]);
            out.dones.push(self.dones[i]);
        }
        Ok(())
    }
}

/// Settings of a [`Learner`].
#[derive(Debug, Clone, PartialEq)]
pub struct LearnerConfig {
    /// Observation width.
    pub obs_dim: usize,
    /// Hidden widths.
    pub hidden: Vec<usize>,
    /// Number of actions.
    pub actions: usize,
    /// Plain or dueling head.
    pub head: Head,
    /// Plain (max) or Double targets.
    pub target: TargetRule,
    /// Discount γ in [0, 1].
    pub gamma: f64,
    /// Adam settings.
    pub adam: AdamConfig,
}

/// An online and a target Q-network with their optimiser and all scratch buffers.
#[derive(Debug, Clone)]
pub struct Learner {
    /// The network that is trained and acts.
    pub online: QNet,
    /// The periodically synchronised copy that values next states.
    pub target: QNet,
    rule: TargetRule,
    gamma: f32,
    opt: Adam,
    grads: Vec<f32>,
    tape: Tape<f32>,
    target_tape: Tape<f32>,
    q: Vec<f32>,
    q_next: Vec<f32>,
    q_next_online: Vec<f32>,
    pred: Vec<f32>,
    y: Vec<f32>,
    dpred: Vec<f32>,
    dq: Vec<f32>,
    scratch: Vec<f32>,
    updates: u64,
    loss: TdLoss,
    max_grad_norm: Option<f64>,
}

impl Learner {
    /// A learner whose online network is drawn from `rng` and whose target is a copy of it.
    /// Fails on γ outside [0, 1] or invalid network or optimiser settings.
    pub fn new(config: &LearnerConfig, rng: &mut Rng) -> Result<Self> {
        if !(0.0..=1.0).contains(&config.gamma) {
            return Err(Error::InvalidConfig {
                field: "gamma",
                reason: format!("must be in [0, 1], got {}", config.gamma),
            });
        }
        let online = QNet::new(
            config.obs_dim,
            &config.hidden,
            config.actions,
            config.head,
            rng,
        )?;
        let target = online.clone();
        let n = online.net.n_params();
        Ok(Learner {
            opt: Adam::new(n, config.adam)?,
            online,
            target,
            rule: config.target,
            gamma: config.gamma as f32,
            grads: vec![0.0; n],
            tape: Tape::new(),
            target_tape: Tape::new(),
            q: Vec::new(),
            q_next: Vec::new(),
            q_next_online: Vec::new(),
            pred: Vec::new(),
            y: Vec::new(),
            dpred: Vec::new(),
            dq: Vec::new(),
            scratch: Vec::new(),
            updates: 0,
            loss: TdLoss::Mse,
            max_grad_norm: None,
        })
    }

    /// The same learner fitting `loss` and, with `Some(m)`, scaling the gradient down to global
    /// L2 norm `m` before each Adam step (`clip_grad_norm_`). A new learner fits the MSE and
    /// does not clip. Fails on a non-positive or non-finite `m`.
    pub fn with_objective(mut self, loss: TdLoss, max_grad_norm: Option<f64>) -> Result<Self> {
        if let Some(m) = max_grad_norm
            && !(m.is_finite() && m > 0.0)
        {
            return Err(Error::InvalidConfig {
                field: "max_grad_norm",
                reason: format!("must be finite and > 0, got {m}"),
            });
        }
        self.loss = loss;
        self.max_grad_norm = max_grad_norm;
        Ok(self)
    }

    /// The gradient of the last step (after any clipping), in the network's parameter order.
    pub fn grads(&self) -> &[f32] {
        &self.grads
    }

    /// The greedy action of the online network for one observation.
    pub fn greedy(&mut self, obs: &[f32]) -> usize {
        self.online.greedy(obs, &mut self.tape, &mut self.q)
    }

    /// Copies the online network into the target network (a hard update).
    pub fn sync_target(&mut self) {
        self.target
            .net
            .params_mut()
            .copy_from_slice(self.online.net.params());
    }

    /// Number of gradient steps done.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// One gradient step on `batch` (see the module docs); returns the loss. A non-finite loss
    /// is an error naming the update number (1-based), and the networks are left unchanged.
    pub fn train_step(&mut self, batch: &Batch) -> Result<f64> {
        let l = self.gradient(batch)?;
        self.opt.step(self.online.net.params_mut(), &self.grads)?;
        Ok(l)
    }

    /// The loss on `batch` and its gradient (clipped if the learner clips), left in
    /// [`Learner::grads`] without a step: [`Learner::train_step`] before the optimiser.
    pub fn gradient(&mut self, batch: &Batch) -> Result<f64> {
        let b = batch.len();
        let k = self.online.actions;
        self.updates += 1;
        self.target.forward(
            &batch.next_states,
            b,
            &mut self.target_tape,
            &mut self.q_next,
        );
        if self.rule == TargetRule::Double {
            self.online.forward(
                &batch.next_states,
                b,
                &mut self.tape,
                &mut self.q_next_online,
            );
        }
        // ANCHOR: dqn_target
        self.y.clear();
        for i in 0..b {
            let row = &self.q_next[i * k..(i + 1) * k];
            let next = match self.rule {
                TargetRule::Max => row.iter().copied().fold(row[0], f32::max),
                TargetRule::Double => row[argmax(&self.q_next_online[i * k..(i + 1) * k])],
            };
            self.y
                .push(batch.rewards[i] + self.gamma * next * (1.0 - batch.dones[i]));
        }
        // ANCHOR_END: dqn_target
        // ANCHOR: dqn_loss
        self.online
            .forward(&batch.states, b, &mut self.tape, &mut self.q);
        self.pred.clear();
        self.pred
            .extend((0..b).map(|i| self.q[i * k + batch.actions[i]]));
        self.dpred.resize(b, 0.0);
        let l = self.loss.apply(&self.pred, &self.y, &mut self.dpred);
        // ANCHOR_END: dqn_loss
        if !l.is_finite() {
            return Err(Error::NonFinite {
                what: "DQN loss".to_string(),
                step: self.updates,
            });
        }
        self.dq.clear();
        self.dq.resize(b * k, 0.0);
        for i in 0..b {
            self.dq[i * k + batch.actions[i]] = self.dpred[i];
        }
        self.grads.fill(0.0);
        self.online
            .backward(&mut self.tape, &self.dq, &mut self.grads, &mut self.scratch);
        if let Some(m) = self.max_grad_norm {
            clip_grad_norm(&mut [&mut self.grads], m)?;
        }
        Ok(l)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng;

    #[test]
    fn replay_samples_distinct_transitions_and_forgets_the_oldest() {
        let mut r = Replay::new(100, 1).unwrap();
        for i in 0..150 {
            r.push(&[i as f32], 0, i as f32, &[0.0], false);
        }
        assert_eq!(r.len(), 100);
        let mut rng = rng::stream(1, "replay");
        let mut b = Batch::default();
        let mut seen = vec![0usize; 150];
        for _ in 0..200 {
            r.sample(64, &mut rng, &mut b).unwrap();
            let mut ids: Vec<usize> = b.rewards.iter().map(|&x| x as usize).collect();
            ids.sort();
            ids.dedup();
            assert_eq!(ids.len(), 64, "without replacement");
            for i in ids {
                seen[i] += 1;
            }
        }
        assert!(
            seen[..50].iter().all(|&c| c == 0),
            "the 50 oldest were dropped"
        );
        // Each kept transition is in a sample with probability 0.64: 128 ± 7 of 200.
        assert!(
            seen[50..].iter().all(|&c| (95..=160).contains(&c)),
            "{:?}",
            &seen[50..]
        );
        assert!(r.sample(101, &mut rng, &mut b).is_err());
    }

    fn toy_batch(n: usize) -> Batch {
        let mut r = rng::stream(4, "toy");
        let mut b = Batch::default();
        for _ in 0..n {
            for _ in 0..4 {
                b.states.push(r.random::<f32>() - 0.5);
                b.next_states.push(r.random::<f32>() - 0.5);
            }
            b.actions.push(r.random_range(0..2));
            b.rewards.push(1.0);
            b.dones
                .push(if r.random::<f64>() < 0.1 { 1.0 } else { 0.0 });
        }
        b
    }

    fn config(head: Head, target: TargetRule) -> LearnerConfig {
        LearnerConfig {
            obs_dim: 4,
            hidden: vec![64, 64],
            actions: 2,
            head,
            target,
            gamma: 0.99,
            adam: AdamConfig::adam(1e-3),
        }
    }

    #[test]
    fn a_fixed_target_is_fitted_by_every_variant() {
        // With the target network frozen, repeated steps on one batch are plain regression:
        // the loss must fall by orders of magnitude.
        for (head, rule) in [
            (Head::Plain, TargetRule::Max),
            (Head::Plain, TargetRule::Double),
            (Head::Dueling, TargetRule::Max),
        ] {
            let mut l = Learner::new(&config(head, rule), &mut rng::stream(2, "init")).unwrap();
            let b = toy_batch(64);
            let first = l.train_step(&b).unwrap();
            let mut last = first;
            for _ in 0..300 {
                last = l.train_step(&b).unwrap();
            }
            assert!(last < first * 1e-2, "{head:?}/{rule:?}: {first} -> {last}");
        }
    }

    #[test]
    fn the_target_is_reward_plus_discounted_bootstrap() {
        let mut l = Learner::new(
            &config(Head::Plain, TargetRule::Max),
            &mut rng::stream(2, "init"),
        )
        .unwrap();
        let b = toy_batch(8);
        l.train_step(&b).unwrap();
        let mut tape = Tape::new();
        let mut q = Vec::new();
        l.target.forward(&b.next_states, 8, &mut tape, &mut q);
        for i in 0..8 {
            let next = q[2 * i].max(q[2 * i + 1]);
            let want = 1.0 + 0.99f32 * next * (1.0 - b.dones[i]);
            assert_eq!(l.y[i], want);
        }
    }

    #[test]
    fn a_non_finite_loss_names_the_step() {
        let mut l = Learner::new(
            &config(Head::Plain, TargetRule::Max),
            &mut rng::stream(2, "init"),
        )
        .unwrap();
        let mut b = toy_batch(8);
        l.train_step(&b).unwrap();
        b.rewards[3] = f32::INFINITY;
        match l.train_step(&b) {
            Err(Error::NonFinite { step, .. }) => assert_eq!(step, 2),
            other => panic!("expected a non-finite error, got {other:?}"),
        }
        assert!(
            Learner::new(
                &LearnerConfig {
                    gamma: 1.5,
                    ..config(Head::Plain, TargetRule::Max)
                },
                &mut rng::stream(2, "init")
            )
            .is_err()
        );
    }
}

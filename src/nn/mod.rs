//! A small deterministic neural-network core for the chapter's tiny networks (4-64-64-2 up to
//! 2-256-256): dense layers, explicit backward passes, PyTorch's initialisers and optimisers.
//!
//! General tensor libraries spend most of the time of such small networks on per-operation
//! overhead, and choose SIMD kernels at run time (with fused multiply-add on some CPUs and not
//! others), so their results differ between machines. Here every sum has a fixed order written
//! in plain scalar code ([`kernels`]); the compiler may vectorise across independent outputs,
//! which changes no rounding. A network may instead accumulate with fused multiply-adds
//! ([`kernels::Accumulate::Fused`], used by PPO): IEEE 754 defines their single rounding, so the
//! FMA instruction picked at run time where the CPU has one changes the speed, never the bits.
//! Transcendentals go through [`crate::math`]. The same seed gives
//! the same bits on every machine and for any number of threads (networks never share state).
//!
//! # API
//!
//! - [`Mlp<T>`] (`T` = `f32` for training, `f64` for gradient checks; see [`Scalar`]): a stack
//!   of dense layers ([`Layer`]) with an [`Activation`] (`Identity`, `Relu`, `Tanh`) each.
//!   All parameters live in one flat buffer, its first weight on a cache-line boundary
//!   ([`Mlp::params`], [`aligned`]); a gradient is a slice of the
//!   same length, owned by the caller, so optimisers and clipping work on plain slices and
//!   several networks (actor and critic, trunk and heads) are just several slices.
//!   - constructors: [`Mlp::new`] (zeros), [`Mlp::torch_default`] (`nn.Linear`'s init),
//!     [`Mlp::orthogonal`] (SB3's orthogonal init with a gain per layer, zero biases),
//!     [`Mlp::set_layer_torch`] to load PyTorch-layout weights;
//!   - [`Mlp::forward`]`(x, batch, &mut tape) -> &[T]`: batched, row-major, recorded on a
//!     reusable [`Tape`];
//!   - [`Mlp::backward`]`(&mut tape, dL/dout, &mut grads, Option<&mut dL/dinput>)`: adds
//!     dL/dθ into `grads` (zero them yourself between steps) and optionally returns dL/dinput,
//!     so networks compose: a head's input gradient is the trunk's output gradient;
//!   - [`Mlp::copy_from`] (hard target update), [`argmax`] (first index on ties, as PyTorch).
//! - Losses and heads ([`loss`]): [`loss::mse`], [`loss::huber`] return the loss (f64) and
//!   write dL/dprediction; [`loss::dueling_forward`] / [`loss::dueling_backward`] map a
//!   `[V, A_0..A_k]` head to Q and back.
//! - Policy heads ([`heads`]): [`heads::SquashedGaussian`] (state-dependent 2·tanh mean and
//!   softplus σ, the chapter's REINFORCE actor), [`heads::DiagGaussian`] (state-independent
//!   log-std, SB3's PPO) and [`heads::Categorical`] over logits. Each maps a network output row
//!   to (log-probability, entropy), and back from dL/d(those) to dL/d(row), which
//!   [`Mlp::backward`] then takes.
//! - Optimisers ([`optim`]): [`Adam`] with [`AdamConfig::adam`] / [`AdamConfig::adamw`]
//!   (PyTorch defaults, eps configurable), [`RmsProp`] with [`RmsPropConfig::rmsprop`], all
//!   behind the [`Optimizer`] trait (`step(&mut params, &grads)`), and
//!   [`clip_grad_norm`] over any number of gradient slices (one global norm; [`clip_grad_norm_by`]
//!   with the squares summed in eight interleaved partial sums, [`SquareSum::Interleaved`]).
//! - [`init`]: the initialisers on their own; [`gradcheck`]: central-difference checks.
//!
//! Shapes are the caller's contract: a mismatched slice is a bug and panics with the name of
//! the operation; bad settings (sizes, learning rates, betas, gains) are [`crate::Error`]s.

pub mod aligned;
pub mod bandwidth;
pub mod gradcheck;
pub mod heads;
pub mod init;
pub mod kernels;
pub mod loss;
mod mlp;
pub mod optim;
pub mod peak;
mod scalar;

pub use mlp::{Activation, Layer, Mlp, Tape, argmax};
pub(crate) use mlp::{activate, activation_grad};
pub use optim::{
    Adam, AdamConfig, Optimizer, RmsProp, RmsPropConfig, SquareSum, clip_grad_norm,
    clip_grad_norm_by,
};
pub use scalar::Scalar;

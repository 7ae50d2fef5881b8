//! How fast one core does each kind of element-wise work ([`Elementwise`]), measured on the
//! code the reproductions run: the rate at which the roofline bound charges a section's counted
//! elements.
//!
//! Each kind runs its own function (the network's activation and gradient loops, the
//! optimisers' steps, the gradient-norm clip, the environments' `step`) over [`ELEMENTS`]
//! f32 elements, or steps its environment with a fixed pattern of actions, resetting when an
//! episode ends. A trial repeats passes until at least [`MIN_TRIAL_S`] has passed; the rate is
//! the best of the trials, because load on a shared machine only ever slows a trial down. The
//! rate is thus the best this code reaches with its operands in the nearest caches, not a
//! property of the processor alone: it is what each element costs when nothing else stands in
//! its way.

use super::Elementwise;
use crate::env::{CartPole, Env, MountainCar, Pendulum};
use crate::nn::{Activation, Adam, AdamConfig, Optimizer, RmsProp, RmsPropConfig, SquareSum};
use crate::{Result, rng};
use std::time::Instant;

/// Elements of one pass of the array kinds: 2,048 f32 (8 KiB per array, so that even Adam's
/// four arrays stay in the first-level cache). The rate is meant as the best this code
/// reaches, a bound, so its operands sit in the nearest cache; a layer's batch of
/// activations or a network's parameters may be larger and slower.
pub const ELEMENTS: usize = 2_048;

/// f32 elements between the end of one operand and the start of the next where two share an
/// allocation: 1 KiB past a multiple of 4 KiB for the array kinds' passes of [`ELEMENTS`].
pub const STAGGER: usize = 256;

/// The shortest trial, in seconds: hundreds of passes of the array, thousands of steps.
pub const MIN_TRIAL_S: f64 = 0.01;

/// Trials per kind; the best is kept.
pub const TRIALS: usize = 10;

/// The best rate of `trials` trials of `kind`, in elements (parameters, steps) per second, on
/// this thread.
pub fn elements_per_s(kind: Elementwise, trials: usize) -> Result<f64> {
    let mut pass = work(kind)?;
    let mut best = 0.0f64;
    for _ in 0..trials.max(1) {
        let start = Instant::now();
        let mut done = 0u64;
        loop {
            done += pass()?;
            let s = start.elapsed().as_secs_f64();
            if s >= MIN_TRIAL_S {
                best = best.max(done as f64 / s);
                break;
            }
        }
    }
    Ok(best)
}

/// One pass of `kind`'s work, returning how many elements it did.
type Pass = Box<dyn FnMut() -> Result<u64>>;

/// The pass of `kind`: its own code on its own operands, which stay between passes.
fn work(kind: Elementwise) -> Result<Pass> {
    let n = ELEMENTS;
    // Values in tanh's curved range, so that no pass sees only zeros or saturated values.
    let ramp = move || -> Vec<f32> { (0..n).map(|i| (i % 61) as f32 / 10.0 - 3.0).collect() };
    Ok(match kind {
        Elementwise::Tanh | Elementwise::Relu => {
            let activation = activation_of(kind);
            // tanh is branch-free, so passes over its own outputs cost what the first did.
            let mut out = ramp();
            Box::new(move || {
                crate::nn::activate(activation, std::hint::black_box(&mut out));
                Ok(n as u64)
            })
        }
        Elementwise::TanhGrad | Elementwise::ReluGrad => {
            let activation = activation_of(kind);
            // Every pass multiplies `delta` by 1 − y² (tanh) or by 0 or 1 (ReLU), so for tanh
            // the outputs are 0 and ±√2, where |1 − y²| = 1 and `delta` neither dies away
            // into subnormals (slow on many cores) nor overflows over many passes.
            let y: Vec<f32> = match activation {
                Activation::Tanh => (0..n)
                    .map(|i| [0.0, std::f32::consts::SQRT_2, -std::f32::consts::SQRT_2][i % 3])
                    .collect(),
                _ => ramp(),
            };
            // `y` and `delta` share one allocation with a gap between them that is not a
            // multiple of 4 KiB, so that a store to `delta[i]` never shares the low 12 bits of
            // its address with the load of `y[i]` (which stalls the load on many x86 cores):
            // otherwise the rate would depend on where the allocator put two arrays.
            let mut both = y;
            both.resize(n + STAGGER, 0.0);
            both.extend(ramp());
            Box::new(move || {
                let (y, delta) = both.split_at_mut(n + STAGGER);
                crate::nn::activation_grad(activation, &y[..n], std::hint::black_box(delta));
                Ok(n as u64)
            })
        }
        Elementwise::Adam | Elementwise::RmsProp => {
            let mut opt: Box<dyn Optimizer> = if kind == Elementwise::Adam {
                Box::new(Adam::new(n, AdamConfig::adam(1e-3))?)
            } else {
                Box::new(RmsProp::new(n, RmsPropConfig::rmsprop(7e-4))?)
            };
            let (mut params, grads) = (ramp(), ramp());
            Box::new(move || {
                opt.step(std::hint::black_box(&mut params), &grads)?;
                Ok(n as u64)
            })
        }
        Elementwise::GradNorm | Elementwise::GradNormInterleaved => {
            let order = if kind == Elementwise::GradNorm {
                SquareSum::Sequential
            } else {
                SquareSum::Interleaved
            };
            let mut grads = ramp();
            Box::new(move || {
                // A norm far above the limit, so that every pass scales every element.
                let g = std::hint::black_box(&mut grads);
                crate::nn::clip_grad_norm_by(&mut [g], 1e-3, order)?;
                grads.iter_mut().for_each(|g| *g *= 1e3);
                Ok(n as u64)
            })
        }
        Elementwise::CartPoleStep => episodes(CartPole::new(), |t| (t % 2) as usize)?,
        Elementwise::MountainCarStep => episodes(MountainCar::new(), |t| (t % 3) as usize)?,
        Elementwise::PendulumStep => episodes(Pendulum::new(), |t| (t % 5) as f32 - 2.0)?,
    })
}

/// The activation whose forward pass or gradient `kind` times: tanh for [`Elementwise::Tanh`]
/// and [`Elementwise::TanhGrad`], ReLU otherwise.
fn activation_of(kind: Elementwise) -> Activation {
    match kind {
        Elementwise::Tanh | Elementwise::TanhGrad => Activation::Tanh,
        _ => Activation::Relu,
    }
}

/// Steps of `env` in batches of 1,000, with `action(t)` at step `t`, reset from a fixed
/// stream whenever an episode ends.
fn episodes<E: Env + 'static>(mut env: E, action: fn(u64) -> E::Action) -> Result<Pass> {
    let mut rng = rng::stream(0, "elementwise rates");
    env.reset(&mut rng)?;
    let mut t = 0u64;
    Ok(Box::new(move || {
        for _ in 0..1000 {
            let step = env.step(action(t))?;
            t += 1;
            if step.terminated || step.truncated {
                env.reset(&mut rng)?;
            }
        }
        Ok(1000)
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every kind runs and gives a positive, finite rate (no timing is asserted: the machine is
    /// shared).
    #[test]
    fn every_kind_has_a_rate() {
        for kind in Elementwise::ALL {
            let r = elements_per_s(kind, 1).unwrap();
            assert!(r.is_finite() && r > 0.0, "{kind:?}: {r}");
        }
    }
}

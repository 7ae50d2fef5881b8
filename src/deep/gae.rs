//! Generalised advantage estimation (Schulman et al. 2016) over one rollout.
//!
//! # API
//!
//! - [`gae`]`(rewards, values, dones, last_value, γ, λ, &mut advantages)`: the advantages
//!   Â_t = Σ_k (γλ)^k δ_{t+k} with δ_t = r_t + γ·V(s_{t+1})·(1 − done_t) − V(s_t), computed
//!   backwards; a `done` cuts both the bootstrap and the accumulation, so one rollout may hold
//!   several episodes. Returns (the critic's targets) are Â_t + V(s_t): [`returns`].
//!
//! `done_t` means the episode ended with step t, so nothing after it belongs to the same
//! episode. For a termination that is all (s_{t+1} is terminal, worth 0). A time-limit
//! truncation also ends the episode inside the rollout, so it too must set `done_t` (otherwise
//! the recursion would bootstrap from the *next* episode's first state); its lost future value
//! goes into the reward instead, r_t + γ·V(final observation), as SB3 does. Only when the
//! rollout itself ends at the cut may `done` stay false with that value passed as `last_value`.

use crate::{Error, Result};

/// Writes the GAE advantages of a rollout of n steps into `advantages`.
///
/// `values[t]` = V(s_t); `last_value` = V(s_n), the state after the last step (ignored if
/// `dones[n − 1]`). γ and λ must lie in [0, 1].
///
/// # Panics
/// If the slices do not all have the same length (a shape bug in the caller).
pub fn gae(
    rewards: &[f64],
    values: &[f64],
    dones: &[bool],
    last_value: f64,
    gamma: f64,
    lambda: f64,
    advantages: &mut [f64],
) -> Result<()> {
    let n = rewards.len();
    assert!(
        values.len() == n && dones.len() == n && advantages.len() == n,
        "gae: shapes"
    );
    for (field, v) in [("gae gamma", gamma), ("gae lambda", lambda)] {
        if !(0.0..=1.0).contains(&v) {
            return Err(Error::InvalidConfig {
                field,
                reason: format!("must lie in [0, 1], got {v}"),
            });
        }
    }
    // ANCHOR: gae_recursion
    let mut acc = 0.0;
    for t in (0..n).rev() {
        let next_value = if t + 1 == n {
            last_value
        } else {
            values[t + 1]
        };
        let live = if dones[t] { 0.0 } else { 1.0 };
        let delta = rewards[t] + gamma * next_value * live - values[t];
        acc = delta + gamma * lambda * live * acc;
        advantages[t] = acc;
    }
    // ANCHOR_END: gae_recursion
    Ok(())
}

/// Â_t + V(s_t) for every t: the λ-return targets of the critic.
///
/// # Panics
/// On different lengths.
pub fn returns(advantages: &[f64], values: &[f64]) -> Vec<f64> {
    assert_eq!(advantages.len(), values.len(), "returns: shapes");
    advantages.iter().zip(values).map(|(a, v)| a + v).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_a_hand_computed_rollout_with_an_episode_boundary() {
        // Steps 0–1 are one episode that terminates at step 1; steps 2–3 start a new one that
        // is cut by the rollout's end and bootstrapped with V = 4.
        let r = [1.0, 2.0, 0.5, -1.0];
        let v = [0.5, 1.0, 2.0, 3.0];
        let d = [false, true, false, false];
        let (g, l) = (0.9, 0.5);
        let mut a = [0.0; 4];
        gae(&r, &v, &d, 4.0, g, l, &mut a).unwrap();
        // δ3 = −1 + 0.9·4 − 3 = −0.4; Â3 = −0.4.
        // δ2 = 0.5 + 0.9·3 − 2 = 1.2; Â2 = 1.2 + 0.45·(−0.4) = 1.02.
        // δ1 = 2 − 1 = 1 (terminal); Â1 = 1 (the next episode does not leak in).
        // δ0 = 1 + 0.9·1 − 0.5 = 1.4; Â0 = 1.4 + 0.45·1 = 1.85.
        let want = [1.85, 1.0, 1.02, -0.4];
        for (x, w) in a.iter().zip(want) {
            assert!((x - w).abs() < 1e-12, "{a:?} vs {want:?}");
        }
        let ret = returns(&a, &v);
        assert!((ret[0] - 2.35).abs() < 1e-12);
    }

    #[test]
    fn lambda_one_gives_discounted_returns_minus_values_and_zero_gives_td_errors() {
        let r = [1.0, 1.0, 1.0];
        let v = [0.3, 0.2, 0.1];
        let d = [false; 3];
        let mut a = [0.0; 3];
        gae(&r, &v, &d, 0.0, 0.5, 1.0, &mut a).unwrap();
        // G0 = 1 + 0.5 + 0.25 = 1.75.
        assert!((a[0] - (1.75 - 0.3)).abs() < 1e-12);
        gae(&r, &v, &d, 0.0, 0.5, 0.0, &mut a).unwrap();
        assert!((a[0] - (1.0 + 0.5 * 0.2 - 0.3)).abs() < 1e-12);
    }

    #[test]
    fn rejects_gamma_or_lambda_outside_the_unit_interval() {
        let mut a = [0.0];
        assert!(gae(&[0.0], &[0.0], &[false], 0.0, 1.1, 0.9, &mut a).is_err());
        assert!(gae(&[0.0], &[0.0], &[false], 0.0, 0.9, -0.1, &mut a).is_err());
    }
}

//! Exact policy evaluation: V^π as the solution of the linear system (I − γP_π)V = R_π,
//! solved by LU decomposition (nalgebra). Terminal states are fixed at 0.

use super::TabularMdp;
use crate::{Error, Result};
use nalgebra::{DMatrix, DVector};

/// V^π for a stochastic policy given as `probs[s * n_actions + a]` = π(a | s).
pub fn evaluate_stochastic(mdp: &TabularMdp, probs: &[f64], gamma: f64) -> Result<Vec<f64>> {
    let (n, na) = (mdp.n_states(), mdp.n_actions());
    if probs.len() != n * na {
        return Err(Error::InvalidConfig {
            field: "policy",
            reason: format!(
                "{} probabilities for {n} states × {na} actions",
                probs.len()
            ),
        });
    }
    let mut a_mat = DMatrix::<f64>::identity(n, n);
    let mut b = DVector::<f64>::zeros(n);
    for s in 0..n {
        if mdp.is_terminal(s) {
            continue;
        }
        for a in 0..na {
            let pa = probs[s * na + a];
            if pa == 0.0 {
                continue;
            }
            for t in mdp.transitions(s, a) {
                b[s] += pa * t.prob * t.reward;
                if !t.done {
                    a_mat[(s, t.next)] -= gamma * pa * t.prob;
                }
            }
        }
    }
    let x = a_mat
        .lu()
        .solve(&b)
        .ok_or_else(|| Error::Singular(format!("I - γP_π for {n} states (γ = {gamma})")))?;
    if let Some(i) = x.iter().position(|v| !v.is_finite()) {
        return Err(Error::Singular(format!("non-finite value at state {i}")));
    }
    Ok(x.iter().copied().collect())
}

/// V^π for a deterministic policy (`policy[s]` is the action taken in `s`).
pub fn evaluate_deterministic(mdp: &TabularMdp, policy: &[usize], gamma: f64) -> Result<Vec<f64>> {
    let na = mdp.n_actions();
    let mut probs = vec![0.0; mdp.n_states() * na];
    for (s, &a) in policy.iter().enumerate() {
        if a >= na {
            return Err(Error::InvalidConfig {
                field: "policy",
                reason: format!("action {a} in state {s}, but there are {na} actions"),
            });
        }
        probs[s * na + a] = 1.0;
    }
    evaluate_stochastic(mdp, &probs, gamma)
}

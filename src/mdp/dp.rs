//! Dynamic programming on a known [`TabularMdp`], with the chapter's semantics: sweeps update
//! values in place (Gauss–Seidel: a state sees values already updated in the same sweep), a
//! sweep ends the loop when its largest change is below θ, terminal states keep value 0, and
//! argmax ties go to the lowest action index (as `np.argmax`).

use super::TabularMdp;
use crate::{Error, Result};

/// Checks γ ∈ [0, 1] and θ > 0.
pub fn validate(gamma: f64, theta: f64) -> Result<()> {
    if !(0.0..=1.0).contains(&gamma) {
        return Err(Error::InvalidConfig {
            field: "gamma",
            reason: format!("{gamma} is outside [0, 1]"),
        });
    }
    if !(theta > 0.0 && theta.is_finite()) {
        return Err(Error::InvalidConfig {
            field: "theta",
            reason: format!("{theta} must be a positive finite number"),
        });
    }
    Ok(())
}

/// The index of the largest value, the lowest index among ties (NumPy's `argmax`).
pub fn argmax(values: &[f64]) -> usize {
    let mut best = 0;
    for (i, &x) in values.iter().enumerate().skip(1) {
        if x > values[best] {
            best = i;
        }
    }
    best
}

/// The largest Q(s, ·) and the greedy action (lowest index on ties) under `v`.
pub fn greedy_action(mdp: &TabularMdp, s: usize, v: &[f64], gamma: f64) -> (usize, f64) {
    let mut best = (0, mdp.q_value(s, 0, v, gamma));
    for a in 1..mdp.n_actions() {
        let q = mdp.q_value(s, a, v, gamma);
        if q > best.1 {
            best = (a, q);
        }
    }
    best
}

/// Outcome of an iterative method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Convergence {
    /// Number of full sweeps performed (the last one had max change < θ).
    pub sweeps: usize,
    /// The largest change in the last sweep.
    pub last_delta: f64,
}

// ANCHOR: policy_evaluation
/// Iterative policy evaluation of the deterministic `policy`, in place on `v`, until a sweep
/// changes no value by θ or more. Fails after `max_sweeps` sweeps or on a non-finite value.
pub fn evaluate_policy(
    mdp: &TabularMdp,
    policy: &[usize],
    v: &mut [f64],
    gamma: f64,
    theta: f64,
    max_sweeps: usize,
) -> Result<Convergence> {
    validate(gamma, theta)?;
    for sweep in 1..=max_sweeps {
        let mut delta: f64 = 0.0;
        for s in 0..mdp.n_states() {
            if mdp.is_terminal(s) {
                continue;
            }
            let old = v[s];
            v[s] = mdp.q_value(s, policy[s], v, gamma);
            delta = delta.max((old - v[s]).abs());
        }
        crate::error::ensure_finite(delta, "policy evaluation", sweep as u64)?;
        if delta < theta {
            return Ok(Convergence {
                sweeps: sweep,
                last_delta: delta,
            });
        }
    }
    Err(Error::NoConvergence {
        what: "policy evaluation",
        sweeps: max_sweeps,
    })
}
// ANCHOR_END: policy_evaluation

// ANCHOR: policy_improvement
/// Makes `policy` greedy with respect to `v` in every non-terminal state; returns whether no
/// action changed (the chapter's `policy_stable`).
pub fn improve_policy(mdp: &TabularMdp, policy: &mut [usize], v: &[f64], gamma: f64) -> bool {
    let mut stable = true;
    for s in 0..mdp.n_states() {
        if mdp.is_terminal(s) {
            continue;
        }
        let (a, _) = greedy_action(mdp, s, v, gamma);
        if a != policy[s] {
            stable = false;
        }
        policy[s] = a;
    }
    stable
}
// ANCHOR_END: policy_improvement

/// The greedy policy under `v` (action 0 in terminal states).
pub fn greedy_policy(mdp: &TabularMdp, v: &[f64], gamma: f64) -> Vec<usize> {
    (0..mdp.n_states())
        .map(|s| {
            if mdp.is_terminal(s) {
                0
            } else {
                greedy_action(mdp, s, v, gamma).0
            }
        })
        .collect()
}

/// One step of policy iteration as the chapter prints it.
#[derive(Debug, Clone, PartialEq)]
pub struct PolicyIterationStep {
    /// V after this step's evaluation (of the policy before improvement).
    pub values: Vec<f64>,
    /// The policy after this step's improvement.
    pub policy: Vec<usize>,
    /// Sweeps the evaluation took.
    pub sweeps: usize,
    /// Whether improvement changed nothing (the loop's last step).
    pub stable: bool,
}

/// Policy iteration from `initial` with V = 0, the value array carried over between steps (not
/// reset), stopping after the first step whose improvement changes nothing. Fails after
/// `max_steps` steps.
pub fn policy_iteration(
    mdp: &TabularMdp,
    initial: &[usize],
    gamma: f64,
    theta: f64,
    max_steps: usize,
) -> Result<Vec<PolicyIterationStep>> {
    let mut policy = initial.to_vec();
    let mut v = vec![0.0; mdp.n_states()];
    let mut steps = Vec::new();
    while steps.len() < max_steps {
        let conv = evaluate_policy(mdp, &policy, &mut v, gamma, theta, 1_000_000)?;
        let stable = improve_policy(mdp, &mut policy, &v, gamma);
        steps.push(PolicyIterationStep {
            values: v.clone(),
            policy: policy.clone(),
            sweeps: conv.sweeps,
            stable,
        });
        if stable {
            return Ok(steps);
        }
    }
    Err(Error::NoConvergence {
        what: "policy iteration",
        sweeps: max_steps,
    })
}

// ANCHOR: value_iteration_sweep
/// One in-place value-iteration sweep V(s) ← max_a Q(s, a) over all non-terminal states;
/// returns the largest change.
pub fn value_iteration_sweep(mdp: &TabularMdp, v: &mut [f64], gamma: f64) -> f64 {
    let mut delta: f64 = 0.0;
    for s in 0..mdp.n_states() {
        if mdp.is_terminal(s) {
            continue;
        }
        let old = v[s];
        v[s] = greedy_action(mdp, s, v, gamma).1;
        delta = delta.max((old - v[s]).abs());
    }
    delta
}
// ANCHOR_END: value_iteration_sweep

/// In-place value iteration on `v` until a sweep changes no value by θ or more; `on_sweep` sees
/// the values after every sweep. Fails after `max_sweeps` sweeps or on a non-finite value.
pub fn value_iteration(
    mdp: &TabularMdp,
    v: &mut [f64],
    gamma: f64,
    theta: f64,
    max_sweeps: usize,
    mut on_sweep: impl FnMut(usize, &[f64]),
) -> Result<Convergence> {
    validate(gamma, theta)?;
    for sweep in 1..=max_sweeps {
        let delta = value_iteration_sweep(mdp, v, gamma);
        crate::error::ensure_finite(delta, "value iteration", sweep as u64)?;
        on_sweep(sweep, v);
        if delta < theta {
            return Ok(Convergence {
                sweeps: sweep,
                last_delta: delta,
            });
        }
    }
    Err(Error::NoConvergence {
        what: "value iteration",
        sweeps: max_sweeps,
    })
}

/// Q(s, a) from `v` for every state and action, flattened `s * n_actions + a` (0 in terminal
/// states), and whether each action is within `tol` of its state's best (never in a terminal
/// state).
pub fn optimal_actions(mdp: &TabularMdp, v: &[f64], gamma: f64, tol: f64) -> (Vec<f64>, Vec<bool>) {
    let na = mdp.n_actions();
    let mut q = vec![0.0; mdp.n_states() * na];
    let mut optimal = vec![false; q.len()];
    for s in (0..mdp.n_states()).filter(|&s| !mdp.is_terminal(s)) {
        let row = &mut q[s * na..(s + 1) * na];
        for (a, x) in row.iter_mut().enumerate() {
            *x = mdp.q_value(s, a, v, gamma);
        }
        let best = row.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        for a in 0..na {
            optimal[s * na + a] = best - row[a] < tol;
        }
    }
    (q, optimal)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mdp::Transition;

    fn chain() -> TabularMdp {
        // 0 -> 1 -> 2 (terminal), reward 1 on entering 2; action 1 stays put with reward 0.
        TabularMdp::from_fn(3, 2, vec![false, false, true], |s, a| {
            let next = if a == 0 { s + 1 } else { s };
            vec![Transition {
                prob: 1.0,
                next,
                reward: if next == 2 { 1.0 } else { 0.0 },
                done: next == 2,
            }]
        })
        .unwrap()
    }

    #[test]
    fn argmax_takes_the_lowest_index_on_ties() {
        assert_eq!(argmax(&[1.0, 3.0, 3.0, 2.0]), 1);
        assert_eq!(argmax(&[0.0, 0.0]), 0);
    }

    #[test]
    fn value_iteration_solves_a_chain() {
        let m = chain();
        let mut v = vec![0.0; 3];
        value_iteration(&m, &mut v, 0.5, 1e-12, 100, |_, _| {}).unwrap();
        assert_eq!(v, vec![0.5, 1.0, 0.0]);
        assert_eq!(greedy_policy(&m, &v, 0.5), vec![0, 0, 0]);
    }

    #[test]
    fn bad_configs_are_errors() {
        let m = chain();
        let mut v = vec![0.0; 3];
        assert!(matches!(
            evaluate_policy(&m, &[0, 0, 0], &mut v, 1.5, 1e-4, 10),
            Err(Error::InvalidConfig { field: "gamma", .. })
        ));
        assert!(matches!(
            evaluate_policy(&m, &[0, 0, 0], &mut v, 0.9, 0.0, 10),
            Err(Error::InvalidConfig { field: "theta", .. })
        ));
        // With γ = 1 the stay-put policy never converges from a non-zero start... it does: V stays 0.
        // A policy that never terminates under γ = 1 with a reward per step diverges:
        let m2 = TabularMdp::from_fn(1, 1, vec![false], |_, _| {
            vec![Transition {
                prob: 1.0,
                next: 0,
                reward: -1.0,
                done: false,
            }]
        })
        .unwrap();
        let mut v = vec![0.0];
        assert!(matches!(
            evaluate_policy(&m2, &[0], &mut v, 1.0, 1e-4, 50),
            Err(Error::NoConvergence { .. })
        ));
    }
}

//! Counterexamples: for a claim whose sentence is written in its page, a change to the section's
//! committed data (the per-seed table as `derive` reads it, or the summary) that makes the
//! sentence false; the claim's check must then fail. A check that still holds on such data does
//! not decide its sentence.
//!
//! The coverage test asks one of every claim of a *migrated* section: one with a claim whose
//! sentence is in the page (`{{#claim <id> <name>}}…{{/claim}}`, stored without `text`). The
//! sections whose claims all still carry their sentence in code are left out until they move.

use rlbook::report::claims::Claim;
use rlbook::reproductions::REGISTRY;
use rlbook::results::{self, Section};
use std::path::Path;

fn results_dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("results")
}

/// A change to one section's data that makes one claim's sentence false.
struct Counterexample {
    /// The section.
    section: &'static str,
    /// The claim whose sentence the change falsifies.
    claim: &'static str,
    /// Changes the section's data.
    perturb: fn(&mut Section),
}

/// Rewrites column `col` of table `table`'s rows whose `variant` (or, in 13.6.3, `algo`) is
/// `variant`: `f` gets the row's rank among those rows and its cell, and returns the new cell.
fn rewrite(
    s: &mut Section,
    table: &str,
    variant: &str,
    col: &str,
    f: impl Fn(usize, &str) -> String,
) {
    let t = s.tables.get_mut(table).expect("the table");
    let (v, j) = (
        t.columns
            .iter()
            .position(|c| c == "variant" || c == "algo")
            .expect("variant"),
        t.columns.iter().position(|c| c == col).expect("the column"),
    );
    for (rank, row) in t.rows.iter_mut().filter(|r| r[v] == variant).enumerate() {
        row[j] = f(rank, &row[j]);
    }
}

/// Sets the first row of `variant` in `per_seed` to `cell` in `col`.
fn first_seed(s: &mut Section, variant: &str, col: &str, cell: &str) {
    rewrite(s, "per_seed", variant, col, |i, old| {
        if i == 0 {
            cell.to_string()
        } else {
            old.to_string()
        }
    });
}

/// Exchanges column `col` of table `table` between the rows of variants `a` and `b` (which
/// must have as many rows each).
fn swap(s: &mut Section, table: &str, col: &str, a: &str, b: &str) {
    let t = &s.tables[table];
    let key = if t.columns.iter().any(|c| c == "algo") {
        "algo"
    } else {
        "variant"
    };
    let cells = |v: &str| -> Vec<String> {
        t.filter(key, v)
            .unwrap()
            .strs(col)
            .unwrap()
            .into_iter()
            .map(str::to_string)
            .collect()
    };
    let (xa, xb) = (cells(a), cells(b));
    rewrite(s, table, a, col, |i, _| xb[i].clone());
    rewrite(s, table, b, col, |i, _| xa[i].clone());
}

/// Adds `by` to column `col` of every row of `variant` in `per_seed`.
fn shift(s: &mut Section, variant: &str, col: &str, by: f64) {
    rewrite(s, "per_seed", variant, col, |_, x| {
        (x.parse::<f64>().unwrap() + by).to_string()
    });
}

/// Sets column `col` of row `row` (counting from 0) of table `table`.
fn set_cell(s: &mut Section, table: &str, row: usize, col: &str, cell: &str) {
    let t = s.tables.get_mut(table).expect("the table");
    let j = t.columns.iter().position(|c| c == col).expect("the column");
    t.rows[row][j] = cell.to_string();
}

/// The 13.9.2 counterexamples (a safety shield on CliffWalking).
const S13_9_2: &[Counterexample] = &[
    // "more than 100 times in every seed": one seed that falls exactly 100 times.
    Counterexample {
        section: "13.9.2",
        claim: "unshielded_falls",
        perturb: |s| first_seed(s, "unshielded", "falls_in_training", "100.0"),
    },
    // "the shielded one never falls": one shielded seed that fell once.
    Counterexample {
        section: "13.9.2",
        claim: "shielded_never_falls",
        perturb: |s| first_seed(s, "shielded", "falls_in_training", "1.0"),
    },
    // "the shielded learner's mean training return is higher": the two learners' returns
    // exchanged.
    Counterexample {
        section: "13.9.2",
        claim: "shielded_return_higher",
        perturb: |s| {
            swap(
                s,
                "per_seed",
                "mean_training_return",
                "unshielded",
                "shielded",
            )
        },
    },
    // "the penalties of the falls are most of the gap": the unshielded returns 100 lower
    // every episode, a gap the falls' penalties (unchanged) are far from most of.
    Counterexample {
        section: "13.9.2",
        claim: "falls_explain_gap",
        perturb: |s| shift(s, "unshielded", "mean_training_return", -100.0),
    },
    // … and not more than all of it: the unshielded returns 5 higher, a gap of 32.2 that the
    // falls' penalties of 35.5 per episode exceed.
    Counterexample {
        section: "13.9.2",
        claim: "falls_explain_gap",
        perturb: |s| shift(s, "unshielded", "mean_training_return", 5.0),
    },
    // "both end with the optimal path ... in all runs": one shielded run's greedy path two
    // steps longer.
    Counterexample {
        section: "13.9.2",
        claim: "both_optimal",
        perturb: |s| first_seed(s, "shielded", "greedy_return_deployed", "-15.0"),
    },
    // "its never-tried cliff actions still hold the initial 0, the largest value": one seed
    // whose table holds a larger value.
    Counterexample {
        section: "13.9.2",
        claim: "vetoed_hold_max",
        perturb: |s| first_seed(s, "shielded", "table_q_max", "0.5"),
    },
    // "walks straight into the cliff ... 200 times in a 200-step evaluation, in every seed":
    // one seed that falls one time fewer.
    Counterexample {
        section: "13.9.2",
        claim: "removed_into_cliff",
        perturb: |s| first_seed(s, "shielded", "greedy_falls_removed", "199"),
    },
];

/// The 13.9.3 counterexamples (potential-based reward shaping on a 5x5 grid).
const S13_9_3: &[Counterexample] = &[
    // "the plotted total exceeds its environment return by 8.28 or more in every one of its
    // 500 episodes": one episode of seed 0's shaped run plotted far below its return.
    Counterexample {
        section: "13.9.3",
        claim: "shaping_inflates_total",
        perturb: |s| {
            rewrite(s, "chapter_run", "shaped", "plotted_total", |i, x| {
                if i == 0 { "-1000.0".into() } else { x.into() }
            })
        },
    },
    // "the baseline needs more [steps over the first 50 episodes]": the two learners' early
    // steps exchanged.
    Counterexample {
        section: "13.9.3",
        claim: "early_steps",
        perturb: |s| swap(s, "per_seed", "steps_first_50", "baseline", "shaped"),
    },
    // The shaped learner's moving average falls to 10 first: the two exchanged.
    Counterexample {
        section: "13.9.3",
        claim: "reach_sooner",
        perturb: |s| {
            let col = "episodes_until_steps_at_most_10";
            swap(s, "per_seed", col, "baseline", "shaped")
        },
    },
    // "the same return within 0.1": the shaped learner's late returns 0.2 lower in every seed.
    Counterexample {
        section: "13.9.3",
        claim: "late_same",
        perturb: |s| shift(s, "shaped", "return_last_100", -0.2),
    },
    // "and so the same path length": the shaped learner's late episodes half a step longer
    // with its returns unchanged.
    Counterexample {
        section: "13.9.3",
        claim: "late_steps_follow",
        perturb: |s| shift(s, "shaped", "steps_last_100", 0.5),
    },
    // "both lie between −6.89 and −6.78": the baseline's late returns 0.2 higher.
    Counterexample {
        section: "13.9.3",
        claim: "late_set_by_exploration",
        perturb: |s| shift(s, "baseline", "return_last_100", 0.2),
    },
    // "the sets of optimal actions agree in all 24 non-terminal states": at the start the
    // shaped Q* prefers up alone where the plain one ties up and right.
    Counterexample {
        section: "13.9.3",
        claim: "sets_agree",
        perturb: |s| set_cell(s, "exact_q", 0, "q_star_shaped", "100.0"),
    },
    // "zero up to floating-point rounding (< 1e-12)": one shaped value off by 1e-10, too little
    // to change which actions are optimal.
    Counterexample {
        section: "13.9.3",
        claim: "shift_exact",
        perturb: |s| {
            let t = &s.tables["exact_q"];
            let j = t.columns.iter().position(|c| c == "q_star_shaped").unwrap();
            let moved = t.rows[0][j].parse::<f64>().unwrap() + 1e-10;
            set_cell(s, "exact_q", 0, "q_star_shaped", &moved.to_string())
        },
    },
    // "in most baseline seeds": at most 40 of 100 baseline seeds all optimal.
    Counterexample {
        section: "13.9.3",
        claim: "baseline_mostly_optimal",
        perturb: |s| {
            rewrite(
                s,
                "per_seed",
                "baseline",
                "optimal_greedy_states",
                |i, x| {
                    if i < 40 { x.into() } else { "23".into() }
                },
            )
        },
    },
    // "... but not in all": every shaped seed all optimal.
    Counterexample {
        section: "13.9.3",
        claim: "shaped_mostly_optimal",
        perturb: |s| {
            rewrite(s, "per_seed", "shaped", "optimal_greedy_states", |_, x| {
                x.replace("23", "24")
            })
        },
    },
    // "each of the others is wrong in a single state": one baseline seed wrong in two.
    Counterexample {
        section: "13.9.3",
        claim: "misses_one_state",
        perturb: |s| first_seed(s, "baseline", "optimal_greedy_states", "22"),
    },
    // "the shaped learner's runs are shorter": the two learners' run lengths exchanged.
    Counterexample {
        section: "13.9.3",
        claim: "shorter_episodes",
        perturb: |s| swap(s, "per_seed", "total_steps", "baseline", "shaped"),
    },
];

/// Sets the summary's number at `path` (dot-separated keys under `scalars`).
fn set_scalar(s: &mut Section, path: &str, x: f64) {
    let mut keys = path.split('.');
    let mut v = s.scalars.get_mut(keys.next().unwrap()).expect("the scalar");
    for k in keys {
        v = v.get_mut(k).expect("the scalar");
    }
    *v = serde_json::json!(x);
}

/// Sets SARSA's first per-seed row whose greedy path runs along the top row to `cell` in
/// `col` (13.6.3's seed 0 is one).
fn first_top_row_sarsa(s: &mut Section, col: &str, cell: &str) {
    let t = &s.tables["per_seed"];
    let sarsa = t.filter("algo", "sarsa").unwrap();
    assert_eq!(sarsa.strs("greedy_top_row").unwrap()[0], "0");
    assert_eq!(sarsa.strs("greedy_reaches_goal").unwrap()[0], "true");
    first_seed(s, "sarsa", col, cell);
}

/// The 13.6.3 counterexamples (SARSA and Q-learning on CliffWalking).
const S13_6_3: &[Counterexample] = &[
    // "V*(start) = −13: up one cell, along the edge, down into the goal": a value-iteration
    // optimum of −15, which that path does not earn.
    Counterexample {
        section: "13.6.3",
        claim: "optimum",
        perturb: |s| set_scalar(s, "exact.optimal_return_from_start", -15.0),
    },
    // "the edge is the worst corridor": one of SARSA's top-row policies earning −50 under
    // exploration, below the edge's −45.8.
    Counterexample {
        section: "13.6.3",
        claim: "soft_beats_edge",
        perturb: |s| first_top_row_sarsa(s, "epsilon_greedy_return_exact", "-50.0"),
    },
    // "In most seeds … along the top row": 60 of the seeds along row 1 instead.
    Counterexample {
        section: "13.6.3",
        claim: "sarsa_top_row",
        perturb: |s| {
            rewrite(s, "per_seed", "sarsa", "greedy_top_row", |i, x| {
                if i < 60 { "1".into() } else { x.into() }
            })
        },
    },
    // "That [the top row] is safer than it needs to be: the ε-soft path takes 15 steps": one
    // top-row path of 15 steps (the median stays at 17).
    Counterexample {
        section: "13.6.3",
        claim: "sarsa_longer_than_soft",
        perturb: |s| first_top_row_sarsa(s, "greedy_return", "-15.0"),
    },
    // "In the other seeds the greedy path never reaches the goal": a seed whose path reaches
    // it along row 1, neither a top-row seed nor one of the others.
    Counterexample {
        section: "13.6.3",
        claim: "sarsa_no_goal",
        perturb: |s| first_top_row_sarsa(s, "greedy_top_row", "1"),
    },
    // "… its exact expected return is finite in every seed": one that is not.
    Counterexample {
        section: "13.6.3",
        claim: "sarsa_no_goal",
        perturb: |s| first_top_row_sarsa(s, "epsilon_greedy_return_exact", "-inf"),
    },
    // "in 100 of 100 seeds the greedy path is the −13 path along the edge": one two steps
    // longer.
    Counterexample {
        section: "13.6.3",
        claim: "q_learning_edge",
        perturb: |s| first_seed(s, "q_learning", "greedy_return", "-15.0"),
    },
    // "Its online return … is lower than SARSA's": the two exchanged.
    Counterexample {
        section: "13.6.3",
        claim: "q_learning_earns_less",
        perturb: |s| swap(s, "per_seed", "mean_return_last_100", "sarsa", "q_learning"),
    },
    // "even below the exact ε-greedy value of walking the edge, −45.8": Q-learning 10 higher.
    Counterexample {
        section: "13.6.3",
        claim: "q_learning_below_edge",
        perturb: |s| shift(s, "q_learning", "mean_return_last_100", 10.0),
    },
    // "below the exact best ε-soft value, −20.7": SARSA 10 higher.
    Counterexample {
        section: "13.6.3",
        claim: "sarsa_below_soft",
        perturb: |s| shift(s, "sarsa", "mean_return_last_100", 10.0),
    },
];

/// Sets entry `key` of step `step` of 13.5's `exact.per_step` summary.
fn set_step(s: &mut Section, step: usize, key: &str, x: f64) {
    s.scalars.get_mut("exact").expect("the exact results")["per_step"][step][key] =
        serde_json::json!(x);
}

/// Adds `by` to column `col` of row `row` of table `table`.
fn nudge(s: &mut Section, table: &str, row: usize, col: &str, by: f64) {
    let t = &s.tables[table];
    let j = t.columns.iter().position(|c| c == col).expect("the column");
    let moved = t.rows[row][j].parse::<f64>().unwrap() + by;
    set_cell(s, table, row, col, &moved.to_string());
}

/// The 13.5 counterexamples (policy and value iteration on the chapter's 3x3 gridworld). Its
/// tables hold nine rows (cells 0 to 8) per step; policy iteration's last step is step 4.
const S13_5: &[Counterexample] = &[
    // "each of the 4 later evaluations takes only 2 sweeps": the third one takes 3.
    Counterexample {
        section: "13.5",
        claim: "later_two_sweeps",
        perturb: |s| set_step(s, 2, "sweeps_theta_1e-4", 3.0),
    },
    // "... where from V = 0 each would take more": the second one would take 2 from zero too.
    Counterexample {
        section: "13.5",
        claim: "later_two_sweeps",
        perturb: |s| set_step(s, 1, "sweeps_theta_1e-4_from_zero", 2.0),
    },
    // "its trace is the chapter's character for character": step 0's value of cell 0 one
    // printed digit lower, so its first line reads -0.0991273.
    Counterexample {
        section: "13.5",
        claim: "trace_identical",
        perturb: |s| nudge(s, "policy_iteration", 0, "value", -1e-7),
    },
    // "each of the 108 numbers the chapter prints agrees with ours": the final value of cell 6
    // (printed 0.89) off by 6e-9, past its eighth decimal.
    Counterexample {
        section: "13.5",
        claim: "printed_digits",
        perturb: |s| nudge(s, "policy_iteration", 4 * 9 + 6, "value", 6e-9),
    },
    // "From cell 0 the optimal policy goes down the left column": its last policy moves right
    // from cell 0, along the top row.
    Counterexample {
        section: "13.5",
        claim: "route_from_0",
        perturb: |s| set_cell(s, "policy_iteration", 4 * 9, "action", "3"),
    },
    // "V*(0) = 0.7019 is that route's discounted return": a V*(0) of 0.8.
    Counterexample {
        section: "13.5",
        claim: "v0_is_route_return",
        perturb: |s| {
            s.scalars.get_mut("exact").unwrap()["optimal_values"][0] = serde_json::json!(0.8)
        },
    },
    // "From cell 1 it goes right and down the right-hand column": it moves down from cell 1.
    Counterexample {
        section: "13.5",
        claim: "route_from_1",
        perturb: |s| set_cell(s, "policy_iteration", 4 * 9 + 1, "action", "1"),
    },
    // "Both routes avoid the hole": the route from cell 1 moves down into it.
    Counterexample {
        section: "13.5",
        claim: "routes_avoid_hole",
        perturb: |s| set_cell(s, "policy_iteration", 4 * 9 + 1, "action", "1"),
    },
    // "The first policy moves up in all 7 non-terminal cells": it moves right in cell 3.
    Counterexample {
        section: "13.5",
        claim: "first_policy_up",
        perturb: |s| set_cell(s, "exact_evaluation", 3, "action", "3"),
    },
    // "a walk that starts in the top row never leaves it": the first policy moves down from
    // cell 2.
    Counterexample {
        section: "13.5",
        claim: "all_up_stays_top",
        perturb: |s| set_cell(s, "exact_evaluation", 2, "action", "1"),
    },
    // "its exact value in each of the 3 top-row cells is the geometric sum": cell 1's is -0.2.
    Counterexample {
        section: "13.5",
        claim: "all_up_geometric",
        perturb: |s| set_cell(s, "exact_evaluation", 1, "value_exact", "-0.2"),
    },
    // "... as are the values of every later evaluation": step 1's value of cell 0 1e-2 off.
    Counterexample {
        section: "13.5",
        claim: "first_error_within_bound",
        perturb: |s| nudge(s, "exact_evaluation", 9, "value_theta_1e-4", 1e-2),
    },
    // "in all 5 steps the improvement picks the same actions from the exact V^π": at the last
    // step, an exact value of 10 in cell 1 that would turn cell 0 right.
    Counterexample {
        section: "13.5",
        claim: "same_decisions",
        perturb: |s| set_cell(s, "exact_evaluation", 4 * 9 + 1, "value_exact", "10.0"),
    },
    // "the iterative values agree with the linear solve to 8.6e-12, well within 1e-9": one
    // tight value 1e-6 off.
    Counterexample {
        section: "13.5",
        claim: "tight_agrees",
        perturb: |s| nudge(s, "exact_evaluation", 0, "value_theta_1e-12", 1e-6),
    },
    // "reaches the same values ... in all 9 cells": value iteration's V(0) 1e-6 higher.
    Counterexample {
        section: "13.5",
        claim: "vi_same",
        perturb: |s| nudge(s, "value_iteration_policy", 0, "value", 1e-6),
    },
    // "... and greedy actions": value iteration's greedy action in cell 0 is right.
    Counterexample {
        section: "13.5",
        claim: "vi_same",
        perturb: |s| set_cell(s, "value_iteration_policy", 0, "action", "3"),
    },
    // "the values stop changing after sweep 4": the last sweep changes V(0) too.
    Counterexample {
        section: "13.5",
        claim: "vi_stops",
        perturb: |s| {
            let last = s.tables["value_iteration"].rows.len() - 9;
            nudge(s, "value_iteration", last, "value", 1e-6)
        },
    },
    // "the one from cell 0 (every other start is closer to the goal)": cell 2's last action
    // moves left, so its route runs 2 -> 1 -> 2 -> ... and never arrives.
    Counterexample {
        section: "13.5",
        claim: "longest_from_0",
        perturb: |s| set_cell(s, "policy_iteration", 4 * 9 + 2, "action", "2"),
    },
];

/// Sets 13.6.4's exact optimal action set of snippet state `state` to `set`.
fn set_optimal(s: &mut Section, state: usize, set: &[u64]) {
    s.scalars.get_mut("exact").expect("the exact results")["first_ten_optimal_actions"][state] =
        serde_json::json!(set);
}

/// The 13.6.4 counterexamples (Q-learning on Taxi-v3, the faithful and the corrected loop).
const S13_6_4: &[Counterexample] = &[
    // "In all 200 runs ... the mean return of the last 100 episodes is negative": one is 0.5.
    Counterexample {
        section: "13.6.4",
        claim: "last100_negative",
        perturb: |s| first_seed(s, "corrected", "last_100_mean_return", "0.5"),
    },
    // "the optimal policy ... expects only 7.93 ..., just below 8": an optimum of 8.5.
    Counterexample {
        section: "13.6.4",
        claim: "optimum_below_chapter",
        perturb: |s| set_scalar(s, "exact.optimal_return_from_start_undiscounted", 8.5),
    },
    // "followed ε-greedily ... it expects 2.41, far below [8]": 9 instead.
    Counterexample {
        section: "13.6.4",
        claim: "eps_optimum",
        perturb: |s| set_scalar(s, "exact.epsilon_greedy_optimal_return_undiscounted", 9.0),
    },
    // "The faithful loop's last-100 mean ... is below even that": 10 higher in every seed.
    Counterexample {
        section: "13.6.4",
        claim: "faithful_below_eps_optimum",
        perturb: |s| shift(s, "faithful", "last_100_mean_return", 10.0),
    },
    // "and so is the corrected loop's": 20 higher in every seed.
    Counterexample {
        section: "13.6.4",
        claim: "corrected_below_eps_optimum",
        perturb: |s| shift(s, "corrected", "last_100_mean_return", 20.0),
    },
    // "negative in all 200 runs": one greedy policy earning 1.
    Counterexample {
        section: "13.6.4",
        claim: "greedy_negative",
        perturb: |s| first_seed(s, "faithful", "greedy_return_discounted", "1.0"),
    },
    // "Every faithful run has episodes longer than the 200-step limit": one without.
    Counterexample {
        section: "13.6.4",
        claim: "faithful_runs_long",
        perturb: |s| first_seed(s, "faithful", "episodes_over_200_steps", "0"),
    },
    // "the faithful loop takes [more] steps": the two loops' steps exchanged.
    Counterexample {
        section: "13.6.4",
        claim: "faithful_more_steps",
        perturb: |s| swap(s, "per_seed", "total_steps", "faithful", "corrected"),
    },
    // "The faithful loop ends with more optimal greedy actions": the shares exchanged.
    Counterexample {
        section: "13.6.4",
        claim: "faithful_more_optimal",
        perturb: |s| {
            swap(
                s,
                "per_seed",
                "agreement_with_optimal",
                "faithful",
                "corrected",
            )
        },
    },
    // "and with a higher mean return over its last 100 episodes": the returns exchanged.
    Counterexample {
        section: "13.6.4",
        claim: "faithful_better_last100",
        perturb: |s| {
            swap(
                s,
                "per_seed",
                "last_100_mean_return",
                "faithful",
                "corrected",
            )
        },
    },
    // "s = 0 and s = 5 are ... the ones no episode reaches": state 5 reachable.
    Counterexample {
        section: "13.6.4",
        claim: "terminal_states",
        perturb: |s| {
            s.scalars.get_mut("exact").unwrap()["first_ten_never_visited"] = serde_json::json!([0])
        },
    },
    // "`np.argmax` of a row of zeros prints `0` ... in all 200 of ours": one run prints 5 in
    // state 0.
    Counterexample {
        section: "13.6.4",
        claim: "terminal_prints_zero",
        perturb: |s| first_seed(s, "faithful", "first_ten", "[5 4 4 4 3 0 2 0 0 3]"),
    },
    // "States s = 1 to 3 ... have a single optimal action, pickup": north ties in state 2.
    Counterexample {
        section: "13.6.4",
        claim: "pickup_states",
        perturb: |s| set_optimal(s, 2, &[1, 4]),
    },
    // "the snippet's first four entries are the chapter's in all 200 of our runs": one run
    // moves north in state 3.
    Counterexample {
        section: "13.6.4",
        claim: "first_four_stable",
        perturb: |s| first_seed(s, "corrected", "first_ten", "[0 4 4 1 0 0 0 0 0 0]"),
    },
    // "in s = 8 and 9 one is (south)": east ties with south in state 8.
    Counterexample {
        section: "13.6.4",
        claim: "tied_states",
        perturb: |s| set_optimal(s, 8, &[0, 2]),
    },
    // "their entries are usually not optimal": every faithful run optimal in all five.
    Counterexample {
        section: "13.6.4",
        claim: "corner_wrong",
        perturb: |s| {
            rewrite(s, "per_seed", "faithful", "first_ten", |_, _| {
                "[0 4 4 4 0 0 0 0 0 0]".into()
            })
        },
    },
    // "On seed 0 the faithful loop picks west (`3`) in states s = 4 and 9": south in 4.
    Counterexample {
        section: "13.6.4",
        claim: "seed0_and_chapter_picks",
        perturb: |s| first_seed(s, "faithful", "first_ten", "[0 4 4 4 0 0 2 0 0 3]"),
    },
    // "none of these four is optimal": west optimal in state 9 too.
    Counterexample {
        section: "13.6.4",
        claim: "seed0_and_chapter_wrong",
        perturb: |s| set_optimal(s, 9, &[0, 3]),
    },
    // "The snippets change from run to run": every run prints the same one.
    Counterexample {
        section: "13.6.4",
        claim: "snippets_differ",
        perturb: |s| {
            for v in ["faithful", "corrected"] {
                rewrite(s, "per_seed", v, "first_ten", |_, _| {
                    "[0 4 4 4 3 0 2 0 0 3]".into()
                })
            }
        },
    },
    // "just 1 of the 200 is the chapter's snippet exactly": a second run prints it.
    Counterexample {
        section: "13.6.4",
        claim: "snippets_vary",
        perturb: |s| {
            rewrite(s, "per_seed", "faithful", "first_ten", |i, x| {
                if i < 2 {
                    "[0 4 4 4 2 0 1 1 0 2]".into()
                } else {
                    x.into()
                }
            })
        },
    },
    // "satisfies the Bellman optimality equation to within 1e-9": a residual of 1e-6.
    Counterexample {
        section: "13.6.4",
        claim: "bellman",
        perturb: |s| set_scalar(s, "exact.bellman_residual", 1e-6),
    },
    // "400 of the 500: as many as have the passenger not yet delivered": 399 reachable.
    Counterexample {
        section: "13.6.4",
        claim: "reachable",
        perturb: |s| set_scalar(s, "exact.reachable_states", 399.0),
    },
];

/// Sets 13.6.1's `policy` action of `variant` in the state (usable ace, sum, dealer card).
fn set_policy(s: &mut Section, variant: &str, state: (u8, u8, u8), action: &str) {
    let t = s.tables.get_mut("policy").expect("the policy table");
    let col = |c: &str| t.columns.iter().position(|x| x == c).expect("the column");
    let (v, ace, sum, d, a) = (
        col("variant"),
        col("usable_ace"),
        col("player_sum"),
        col("dealer_showing"),
        col("action"),
    );
    let (u, p, c) = (
        state.0.to_string(),
        state.1.to_string(),
        state.2.to_string(),
    );
    let row = t
        .rows
        .iter_mut()
        .find(|r| r[v] == variant && r[ace] == u && r[sum] == p && r[d] == c)
        .expect("the state");
    row[a] = action.to_string();
}

/// Copies the optimum's actions of `policy` onto `variant`'s rows whose usable-ace flag is
/// `ace` (both variants list the same states in the same order).
fn play_optimally(s: &mut Section, variant: &str, ace: &str) {
    let t = &s.tables["policy"];
    let col = |c: &str| t.columns.iter().position(|x| x == c).unwrap();
    let (v, u, a) = (col("variant"), col("usable_ace"), col("action"));
    let best: Vec<String> = t
        .rows
        .iter()
        .filter(|r| r[v] == "optimal" && r[u] == ace)
        .map(|r| r[a].clone())
        .collect();
    let t = s.tables.get_mut("policy").unwrap();
    for (row, b) in t
        .rows
        .iter_mut()
        .filter(|r| r[v] == variant && r[u] == ace)
        .zip(best)
    {
        row[a] = b;
    }
}

/// Sets the summary's exact optimal action (0 stick, 1 hit) without a usable ace.
fn set_optimum_no_ace(s: &mut Section, sum: usize, card: usize, action: u64) {
    s.scalars.get_mut("exact").expect("the exact results")["optimal_policy_no_ace"][sum - 12]
        [card - 1] = serde_json::json!(action);
}

/// The 13.6.1 counterexamples (every-visit Monte-Carlo control on Blackjack-v1).
const S13_6_1: &[Counterexample] = &[
    // "the faithful loop's action in each of the 80 hard states with sums 4 to 11 is its
    // action for the sum whose row it shares": a hand of 8 against a 5 that hits while 18
    // sticks.
    Counterexample {
        section: "13.6.1",
        claim: "aliasing",
        perturb: |s| set_policy(s, "faithful", (0, 8, 5), "1"),
    },
    // "stick on s >= 17 always": an optimum that hits 17 against an ace.
    Counterexample {
        section: "13.6.1",
        claim: "basic_strategy",
        perturb: |s| set_optimum_no_ace(s, 17, 1, 1),
    },
    // "it gives the committed optimum": a committed optimum of -0.05.
    Counterexample {
        section: "13.6.1",
        claim: "optimum_recomputed",
        perturb: |s| set_scalar(s, "exact.optimal_return_from_deal", -0.05),
    },
    // "even perfect play loses": an optimum that wins 0.01 a hand.
    Counterexample {
        section: "13.6.1",
        claim: "optimum_loses",
        perturb: |s| set_scalar(s, "exact.optimal_return_from_deal", 0.01),
    },
    // "inside the 2-cent margin": the corrected loop 3 cents a hand worse in every seed.
    Counterexample {
        section: "13.6.1",
        claim: "corrected_near_optimal",
        perturb: |s| shift(s, "corrected", "expected_return_exact", -0.03),
    },
    // "these lean towards close calls": seed 0 also wrong on every hard 20 and 21, far from
    // close, which moves the median of its wrong states above that of all.
    Counterexample {
        section: "13.6.1",
        claim: "wrong_states_gaps",
        perturb: |s| {
            for sum in [20, 21] {
                for d in 1..=10 {
                    set_policy(s, "corrected", (0, sum, d), "1");
                }
            }
        },
    },
    // "But some are far from close": seed 0 right everywhere, so none is.
    Counterexample {
        section: "13.6.1",
        claim: "wrong_states_not_all_close",
        perturb: |s| {
            play_optimally(s, "corrected", "0");
            play_optimally(s, "corrected", "1");
        },
    },
    // "Most of them ... are hands with a usable ace": seed 0 right in every ace hand.
    Counterexample {
        section: "13.6.1",
        claim: "wrong_states_ace",
        perturb: |s| play_optimally(s, "corrected", "1"),
    },
    // "a loss more than 3 times the optimum's": the faithful loop 5 cents a hand better.
    Counterexample {
        section: "13.6.1",
        claim: "faithful_loses",
        perturb: |s| shift(s, "faithful", "expected_return_exact", 0.05),
    },
    // "(every visit to a sum below 12) land in other rows": only 21,000 of seed 0's do.
    Counterexample {
        section: "13.6.1",
        claim: "faithful_aliased_updates",
        perturb: |s| {
            set_scalar(
                s,
                "variants.faithful.seed0.low_sum_updates_aliased",
                21000.0,
            )
        },
    },
    // "sticks on 8 against every dealer card": it hits 8 against a 10.
    Counterexample {
        section: "13.6.1",
        claim: "faithful_sticks_low",
        perturb: |s| set_policy(s, "faithful", (0, 8, 10), "1"),
    },
    // "where the optimum hits in all 80 of 80 states": it sticks on 11 against a 6.
    Counterexample {
        section: "13.6.1",
        claim: "optimum_hits_low",
        perturb: |s| set_policy(s, "optimal", (0, 11, 6), "0"),
    },
    // "fewer than the corrected loop's": the two loops' agreements exchanged.
    Counterexample {
        section: "13.6.1",
        claim: "faithful_agreement",
        perturb: |s| swap(s, "per_seed", "agreement_of_200", "faithful", "corrected"),
    },
    // "optimal in 90 of its 100 entries, most of them": every printed entry flipped.
    Counterexample {
        section: "13.6.1",
        claim: "faithful_printed",
        perturb: |s| {
            for sum in 12..=21 {
                for d in 1..=10 {
                    let t = &s.tables["policy"];
                    let row = t
                        .rows
                        .iter()
                        .find(|r| {
                            r[0] == "faithful"
                                && r[1] == "0"
                                && r[2] == sum.to_string()
                                && r[3] == d.to_string()
                        })
                        .unwrap();
                    let flipped = if row[4] == "0" { "1" } else { "0" };
                    set_policy(s, "faithful", (0, sum, d), flipped);
                }
            }
        },
    },
    // "is right for hard hands only against a strong dealer card, d >= 7 or an ace": an
    // optimum that sticks on 16 against a 7.
    Counterexample {
        section: "13.6.1",
        claim: "chapter_rule",
        perturb: |s| set_optimum_no_ace(s, 16, 7, 0),
    },
    // "against 2 <= d <= 6 the optimum sticks from s = 13": it hits 13 against a 2.
    Counterexample {
        section: "13.6.1",
        claim: "weak_dealer_sticks",
        perturb: |s| set_optimum_no_ace(s, 13, 2, 1),
    },
];

/// Every counterexample, of every migrated section.
const ALL: &[&[Counterexample]] = &[S13_9_2, S13_9_3, S13_6_3, S13_5, S13_6_4, S13_6_1];

fn all() -> Vec<&'static Counterexample> {
    ALL.iter().flat_map(|s| s.iter()).collect()
}

fn derive(section: &Section) -> Vec<Claim> {
    let r = REGISTRY
        .iter()
        .find(|r| r.id == section.id)
        .expect("a registered section");
    (r.derive)(section)
        .unwrap_or_else(|e| panic!("{}: {e}", section.id))
        .claims
}

fn holds(claims: &[Claim], section: &str, name: &str) -> bool {
    claims
        .iter()
        .find(|c| c.id == name)
        .unwrap_or_else(|| panic!("{section}: no claim {name}"))
        .holds
}

#[test]
fn every_counterexample_makes_its_check_fail() {
    let mut wrong = Vec::new();
    for x in all() {
        let mut s = Section::load(&results_dir(), x.section).unwrap();
        // The committed data backs the sentence; the changed data must not.
        assert!(
            holds(&derive(&s), x.section, x.claim),
            "{} {}: does not hold on the committed data",
            x.section,
            x.claim
        );
        let before = s.clone();
        (x.perturb)(&mut s);
        assert!(
            s != before,
            "{} {}: the change changed nothing",
            x.section,
            x.claim
        );
        if holds(&derive(&s), x.section, x.claim) {
            wrong.push(format!(
                "{} {}: still holds on data that makes its sentence false",
                x.section, x.claim
            ));
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

/// The claims of `section` without a counterexample, if the section is migrated (has a claim
/// whose sentence is in the page); none for a section not yet migrated.
fn uncovered(section: &str, claims: &[Claim], examples: &[&Counterexample]) -> Vec<String> {
    if !claims.iter().any(Claim::in_page) {
        return Vec::new();
    }
    claims
        .iter()
        .filter(|c| {
            !examples
                .iter()
                .any(|x| x.section == section && x.claim == c.id)
        })
        .map(|c| format!("{section} {}: no counterexample", c.id))
        .collect()
}

#[test]
fn every_claim_of_a_migrated_section_has_a_counterexample() {
    let mut missing = Vec::new();
    let mut migrated = 0;
    for r in REGISTRY {
        let claims = results::load_claims(&results_dir(), r.id).unwrap();
        migrated += usize::from(claims.iter().any(Claim::in_page));
        missing.extend(uncovered(r.id, &claims, &all()));
    }
    assert!(
        migrated >= 1,
        "no section has its claims' sentences in its page"
    );
    assert!(missing.is_empty(), "{}", missing.join("\n"));
}

#[test]
fn the_coverage_test_names_a_claim_without_a_counterexample() {
    let mut claims = results::load_claims(&results_dir(), "13.9.2").unwrap();
    let mut extra = claims[0].clone();
    extra.id = "a_new_claim".into();
    claims.push(extra);
    assert_eq!(
        uncovered("13.9.2", &claims, &all()),
        vec!["13.9.2 a_new_claim: no counterexample".to_string()]
    );
    // A section whose sentences are all in code is not asked (yet): the same claims, each
    // with its sentence in code.
    let mut unmigrated = claims;
    for c in &mut unmigrated {
        c.text = "a sentence in code".into();
    }
    assert!(uncovered("13.9.2", &unmigrated, &all()).is_empty());
}

#[test]
fn every_claim_whose_sentence_is_in_a_page_is_written_in_one() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("book/src");
    let mut pages = String::new();
    for e in std::fs::read_dir(&src).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "md") {
            pages += &std::fs::read_to_string(&p).unwrap();
        }
    }
    let mut unwritten = Vec::new();
    for r in REGISTRY {
        for c in results::load_claims(&results_dir(), r.id).unwrap() {
            if c.in_page() && !pages.contains(&format!("{{{{#claim {} {}}}}}", r.id, c.id)) {
                unwritten.push(format!(
                    "{} {}: a check no page writes a sentence for",
                    r.id, c.id
                ));
            }
        }
    }
    assert!(unwritten.is_empty(), "{}", unwritten.join("\n"));
}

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

/// Rewrites column `col` of table `table`'s rows whose `key` cell is `value` (compared as text,
/// or as numbers when both read as one): `f` gets the row's rank among those rows and its cell.
fn rewrite_where(
    s: &mut Section,
    table: &str,
    (key, value): (&str, &str),
    col: &str,
    f: impl Fn(usize, &str) -> String,
) {
    let t = s.tables.get_mut(table).expect("the table");
    let (k, j) = (
        t.columns.iter().position(|c| c == key).expect("the key"),
        t.columns.iter().position(|c| c == col).expect("the column"),
    );
    let same = |cell: &str| {
        cell == value
            || matches!((cell.parse::<f64>(), value.parse::<f64>()), (Ok(a), Ok(b)) if a == b)
    };
    let rows: Vec<&mut Vec<String>> = t.rows.iter_mut().filter(|r| same(&r[k])).collect();
    assert!(!rows.is_empty(), "{table}: no row with {key} = {value}");
    for (rank, row) in rows.into_iter().enumerate() {
        row[j] = f(rank, &row[j]);
    }
}

/// Exchanges 13.6.2's `rms_final` of two methods, run by run.
fn swap_finals(s: &mut Section, a: &str, b: &str) {
    let t = &s.tables["per_run"];
    let cells = |m: &str| -> Vec<String> {
        t.filter("method", m)
            .unwrap()
            .strs("rms_final")
            .unwrap()
            .into_iter()
            .map(str::to_string)
            .collect()
    };
    let (xa, xb) = (cells(a), cells(b));
    rewrite_where(s, "per_run", ("method", a), "rms_final", |i, _| {
        xb[i].clone()
    });
    rewrite_where(s, "per_run", ("method", b), "rms_final", |i, _| {
        xa[i].clone()
    });
}

/// The 13.6.2 counterexamples (TD(0), constant-α MC and TD(λ) on random walks).
const S13_6_2: &[Counterexample] = &[
    // "Every TD(0) step size ends below every constant-α MC step size": MC with α = 0.04 ends
    // at 0.05 in every run, below TD(0) with α = 0.1 and 0.15, so two of the twelve pairs are
    // the wrong way round.
    Counterexample {
        section: "13.6.2",
        claim: "td_below_mc",
        perturb: |s| {
            rewrite_where(
                s,
                "per_run",
                ("method", "MC α=0.04"),
                "rms_final",
                |_, _| "0.05".into(),
            )
        },
    },
    // "even the largest TD(0) error … is below the smallest MC error": the two exchanged.
    Counterexample {
        section: "13.6.2",
        claim: "td_below_mc_closest",
        perturb: |s| swap_finals(s, "TD(0) α=0.15", "MC α=0.02"),
    },
    // "lower the smaller α is: … at α = 0.05": α = 0.05 and 0.1 exchanged.
    Counterexample {
        section: "13.6.2",
        claim: "td_smaller_lower_1",
        perturb: |s| swap_finals(s, "TD(0) α=0.05", "TD(0) α=0.1"),
    },
    // "… at α = 0.1 and … at α = 0.15": the two exchanged.
    Counterexample {
        section: "13.6.2",
        claim: "td_smaller_lower_2",
        perturb: |s| swap_finals(s, "TD(0) α=0.1", "TD(0) α=0.15"),
    },
    // "TD(0) with α = 0.05 goes from … half way to …": half way at zero error in every run.
    Counterexample {
        section: "13.6.2",
        claim: "td_smallest_lower_at_end",
        perturb: |s| {
            rewrite_where(
                s,
                "per_run",
                ("method", "TD(0) α=0.05"),
                "rms_half",
                |_, _| "0.0".into(),
            )
        },
    },
    // "MC with α = 0.01 from … to …": the same for MC.
    Counterexample {
        section: "13.6.2",
        claim: "mc_smallest_lower_at_end",
        perturb: |s| {
            rewrite_where(
                s,
                "per_run",
                ("method", "MC α=0.01"),
                "rms_half",
                |_, _| "0.0".into(),
            )
        },
    },
    // "α = 0.01 ends above α = 0.02": the two exchanged.
    Counterexample {
        section: "13.6.2",
        claim: "mc_smallest_not_lowest",
        perturb: |s| swap_finals(s, "MC α=0.01", "MC α=0.02"),
    },
    // "λ = 0.8 … below TD(0) (λ = 0)": λ = 0 at 0.1 in every run.
    Counterexample {
        section: "13.6.2",
        claim: "lambda_beats_td0",
        perturb: |s| {
            rewrite_where(s, "lambda_best_per_run", ("lambda", "0"), "rms", |_, _| {
                "0.1".into()
            })
        },
    },
    // "and below λ = 1": λ = 1 at 0.1 in every run.
    Counterexample {
        section: "13.6.2",
        claim: "lambda_beats_mc",
        perturb: |s| {
            rewrite_where(s, "lambda_best_per_run", ("lambda", "1"), "rms", |_, _| {
                "0.1".into()
            })
        },
    },
    // "the best α on the grid never rises as λ grows": λ = 1's best α at 0.9.
    Counterexample {
        section: "13.6.2",
        claim: "best_alpha_falls",
        perturb: |s| {
            rewrite_where(
                s,
                "lambda_best_per_run",
                ("lambda", "1"),
                "alpha",
                |_, _| "0.9".into(),
            )
        },
    },
    // "No run diverges for λ up to 0.8 at any α": one run diverged at λ = 0.4, α = 1.
    Counterexample {
        section: "13.6.2",
        claim: "no_divergence_to_mid",
        perturb: |s| {
            rewrite_where(
                s,
                "lambda_sweep",
                ("lambda", "0.4"),
                "diverged_runs",
                |i, x| {
                    if i == 19 { "1".into() } else { x.into() }
                },
            )
        },
    },
    // "from λ = 0.9 on, some run diverges at every λ": none diverges at λ = 0.95.
    Counterexample {
        section: "13.6.2",
        claim: "divergence_beyond_mid",
        perturb: |s| {
            rewrite_where(
                s,
                "lambda_sweep",
                ("lambda", "0.95"),
                "diverged_runs",
                |_, _| "0".into(),
            )
        },
    },
    // "the smallest α at which one does falls at every step of λ": at λ = 1 runs diverge only
    // from α = 0.9 on, above λ = 0.99's smallest.
    Counterexample {
        section: "13.6.2",
        claim: "diverging_alpha_falls",
        perturb: |s| {
            rewrite_where(
                s,
                "lambda_sweep",
                ("lambda", "1"),
                "diverged_runs",
                |i, _| {
                    if i >= 17 { "1".into() } else { "0".into() }
                },
            )
        },
    },
];

/// Rewrites the rows of table `table` whose `key` column is `value`: `f` gets the table's
/// columns, the row's rank among those rows and the row.
fn edit_rows(
    s: &mut Section,
    table: &str,
    key: &str,
    value: &str,
    f: impl Fn(&[String], usize, &mut Vec<String>),
) {
    let t = s.tables.get_mut(table).expect("the table");
    let k = t.columns.iter().position(|c| c == key).expect("the key");
    let columns = t.columns.clone();
    for (rank, row) in t.rows.iter_mut().filter(|r| r[k] == value).enumerate() {
        f(&columns, rank, row);
    }
}

/// A row's cell in column `col`, as a number.
fn cell(columns: &[String], row: &[String], col: &str) -> f64 {
    let j = columns.iter().position(|c| c == col).expect("the column");
    row[j].parse().expect("a number")
}

/// Sets a row's cell in column `col`.
fn set(columns: &[String], row: &mut [String], col: &str, x: impl ToString) {
    let j = columns.iter().position(|c| c == col).expect("the column");
    row[j] = x.to_string();
}

/// Adds `by` to column `col` of every row of 13.9.1's strategy `strategy` in `table`.
fn shift_strategy(s: &mut Section, table: &str, strategy: &str, col: &str, by: f64) {
    edit_rows(s, table, "strategy", strategy, |c, _, r| {
        let x = cell(c, r, col) + by;
        set(c, r, col, x)
    });
}

/// Exchanges column `col` of `table` between 13.9.1's strategies `a` and `b` (their rows in
/// seed order).
fn swap_strategies(s: &mut Section, table: &str, col: &str, a: &str, b: &str) {
    let t = &s.tables[table];
    let cells = |v: &str| -> Vec<String> {
        t.filter("strategy", v)
            .unwrap()
            .strs(col)
            .unwrap()
            .into_iter()
            .map(str::to_string)
            .collect()
    };
    let (xa, xb) = (cells(a), cells(b));
    edit_rows(s, table, "strategy", a, |c, i, r| set(c, r, col, &xb[i]));
    edit_rows(s, table, "strategy", b, |c, i, r| set(c, r, col, &xa[i]));
}

/// Sets 13.9.1's long runs of `strategy` to add `factor` times the increase of the doubling
/// before over the last doubling (2 is linear growth, 1 logarithmic).
fn last_doubling(s: &mut Section, strategy: &str, factor: f64) {
    edit_rows(s, "long_per_run", "strategy", strategy, |c, _, r| {
        let (q, h) = (cell(c, r, "regret_quarter"), cell(c, r, "regret_half"));
        set(c, r, "regret_end", h + factor * (h - q))
    });
}

/// Sets the setting `name` of 13.9.1's strategy `strategy` in the recorded config.
fn set_strategy_setting(s: &mut Section, strategy: &str, name: &str, x: f64) {
    let list = s.scalars.get_mut("config").expect("the config")["strategies"]
        .as_array_mut()
        .expect("the strategies");
    let st = list
        .iter_mut()
        .find(|st| st["strategy"] == strategy)
        .expect("the strategy");
    st[name] = serde_json::json!(x);
}

/// The 13.9.1 counterexamples (exploration on a five-armed bandit).
const S13_9_1: &[Counterexample] = &[
    // "For the chapter's means C = 20.83": a recorded constant of 21.
    Counterexample {
        section: "13.9.1",
        claim: "lai_robbins_exact",
        perturb: |s| set_scalar(s, "exact.lai_robbins_constant", 21.0),
    },
    // "sit below C ln T = 143.9: ε-greedy at 99.8": every run 100 higher.
    Counterexample {
        section: "13.9.1",
        claim: "eps_below_bound",
        perturb: |s| shift_strategy(s, "per_run", "epsilon_greedy", "regret", 100.0),
    },
    // "UCB1 at 74.7": every run 100 higher.
    Counterexample {
        section: "13.9.1",
        claim: "ucb_below_bound",
        perturb: |s| shift_strategy(s, "per_run", "ucb1", "regret", 100.0),
    },
    // "and Thompson sampling at 59.1": every run 100 higher.
    Counterexample {
        section: "13.9.1",
        claim: "ts_below_bound",
        perturb: |s| shift_strategy(s, "per_run", "thompson", "regret", 100.0),
    },
    // "softmax, at 307.5, is above it": every run 200 lower.
    Counterexample {
        section: "13.9.1",
        claim: "softmax_above_bound",
        perturb: |s| shift_strategy(s, "per_run", "softmax", "regret", -200.0),
    },
    // "Thompson sampling's [slope], 15.8, is below C": 10 more regret at the end of every long
    // run, 14.4 more per unit of ln t.
    Counterexample {
        section: "13.9.1",
        claim: "ts_slope_below_c",
        perturb: |s| shift_strategy(s, "long_per_run", "thompson", "regret_end", 10.0),
    },
    // "UCB1's, 30.3, is above it": the last doubling's increase halved in every long run.
    Counterexample {
        section: "13.9.1",
        claim: "ucb_slope_above_c",
        perturb: |s| {
            edit_rows(s, "long_per_run", "strategy", "ucb1", |c, _, r| {
                let (h, e) = (cell(c, r, "regret_half"), cell(c, r, "regret_end"));
                set(c, r, "regret_end", h + 0.5 * (e - h))
            })
        },
    },
    // "most of them [random pulls] in the first 300 pulls": a decay of 0.9999 per pull, which
    // spends under a third of the budget there.
    Counterexample {
        section: "13.9.1",
        claim: "eps_budget_early",
        perturb: |s| set_strategy_setting(s, "epsilon_greedy", "decay", 0.9999),
    },
    // "after pull 1,000 fewer than one remains": ε starting at 1, which leaves 1.33.
    Counterexample {
        section: "13.9.1",
        claim: "eps_budget_left",
        perturb: |s| set_strategy_setting(s, "epsilon_greedy", "epsilon", 1.0),
    },
    // "the median regret is less than half the mean": every run 100 higher (median 135.4, half
    // the mean 99.9).
    Counterexample {
        section: "13.9.1",
        claim: "eps_mean_above_median",
        perturb: |s| shift_strategy(s, "per_run", "epsilon_greedy", "regret", 100.0),
    },
    // "the runs that spent fewer than half their pulls on the best arm carry most of the total
    // regret": every run 1000 higher, which leaves them about a third of it.
    Counterexample {
        section: "13.9.1",
        claim: "eps_low_runs_carry_mean",
        perturb: |s| shift_strategy(s, "per_run", "epsilon_greedy", "regret", 1000.0),
    },
    // "Some of the long runs ... are off the best arm": every long run on it.
    Counterexample {
        section: "13.9.1",
        claim: "eps_stuck_long",
        perturb: |s| {
            edit_rows(
                s,
                "long_per_run",
                "strategy",
                "epsilon_greedy",
                |c, _, r| set(c, r, "late_best_share", "1.0"),
            )
        },
    },
    // "... though fewer than half": 600 of the 1,000 off it.
    Counterexample {
        section: "13.9.1",
        claim: "eps_stuck_long",
        perturb: |s| {
            edit_rows(
                s,
                "long_per_run",
                "strategy",
                "epsilon_greedy",
                |c, i, r| {
                    if i < 600 {
                        set(c, r, "late_best_share", "0.0")
                    }
                },
            )
        },
    },
    // "most of them on the 0.7 arm": every long run ending on the 0.5 arm (index 1).
    Counterexample {
        section: "13.9.1",
        claim: "eps_stuck_on_second",
        perturb: |s| {
            edit_rows(
                s,
                "long_per_run",
                "strategy",
                "epsilon_greedy",
                |c, _, r| set(c, r, "late_top_arm", "1"),
            )
        },
    },
    // "the temperature is 0.72, larger than the gap of 0.2": τ₀ = 0.1, which leaves 0.014.
    Counterexample {
        section: "13.9.1",
        claim: "softmax_tau_above_gap",
        perturb: |s| set_strategy_setting(s, "softmax", "tau0", 0.1),
    },
    // "falls only from 0.31 to 0.26, where ln t growth would bring it to 0.022": no regret
    // after the first 300 in any long run (0.015 per pull).
    Counterexample {
        section: "13.9.1",
        claim: "softmax_nearly_linear",
        perturb: |s| {
            edit_rows(s, "long_per_run", "strategy", "softmax", |c, _, r| {
                for col in ["regret_quarter", "regret_half", "regret_end"] {
                    set(c, r, col, "300.0")
                }
            })
        },
    },
    // ... and "falls": 2,000 more regret at the end of every long run (0.36 per pull).
    Counterexample {
        section: "13.9.1",
        claim: "softmax_nearly_linear",
        perturb: |s| shift_strategy(s, "long_per_run", "softmax", "regret_end", 2000.0),
    },
    // "the highest regret of the four ... at t = 1,000": softmax's and ε-greedy's exchanged.
    Counterexample {
        section: "13.9.1",
        claim: "softmax_highest_short",
        perturb: |s| swap_strategies(s, "per_run", "regret", "softmax", "epsilon_greedy"),
    },
    // "... and at t = 20,000": the two exchanged in the long runs.
    Counterexample {
        section: "13.9.1",
        claim: "softmax_highest_long",
        perturb: |s| swap_strategies(s, "long_per_run", "regret_end", "softmax", "epsilon_greedy"),
    },
    // "ε-greedy grows closer to linearly than logarithmically": the same increase over both
    // doublings in every long run.
    Counterexample {
        section: "13.9.1",
        claim: "eps_soft_linear",
        perturb: |s| last_doubling(s, "epsilon_greedy", 1.0),
    },
    // "softmax [grows closer to linearly] 3,684.8 after 1,908.2": the same.
    Counterexample {
        section: "13.9.1",
        claim: "soft_linear",
        perturb: |s| last_doubling(s, "softmax", 1.0),
    },
    // "UCB1's regret grows closer to logarithmically": twice the increase over the last
    // doubling, as linear growth gives.
    Counterexample {
        section: "13.9.1",
        claim: "ucb_log",
        perturb: |s| last_doubling(s, "ucb1", 2.0),
    },
    // "and so does Thompson sampling's": the same.
    Counterexample {
        section: "13.9.1",
        claim: "ts_log",
        perturb: |s| last_doubling(s, "thompson", 2.0),
    },
    // "none of their long runs ends off the best arm": one UCB1 run that does.
    Counterexample {
        section: "13.9.1",
        claim: "none_stuck",
        perturb: |s| {
            edit_rows(s, "long_per_run", "strategy", "ucb1", |c, i, r| {
                if i == 0 {
                    set(c, r, "late_best_share", "0.1")
                }
            })
        },
    },
];

/// Sets column `col` of seed `seed`'s row of 13.8.3's variant `variant` in `per_seed.csv`.
fn a2c_seed(s: &mut Section, variant: &str, seed: usize, col: &str, x: f64) {
    rewrite(s, "per_seed", variant, col, |i, old| {
        if i == seed {
            format!("{x}")
        } else {
            old.to_string()
        }
    });
}

/// The 13.8.3 counterexamples (advantage actor-critic on MountainCar).
const S13_8_3: &[Counterexample] = &[
    // "The chapter's agent reaches the flag in every seed": one faithful seed that never does.
    Counterexample {
        section: "13.8.3",
        claim: "faithful_every_seed",
        perturb: |s| a2c_seed(s, "faithful", 0, "training_episodes_reaching_goal", 0.0),
    },
    // "in 160 steps on average, below the 200-step cap": every greedy episode at the cap.
    Counterexample {
        section: "13.8.3",
        claim: "faithful_greedy",
        perturb: |s| {
            for i in 0..10 {
                a2c_seed(s, "faithful", i, "greedy_mean_steps", 200.0)
            }
        },
    },
    // "bit-for-bit their initial values in every faithful run": one head that moved by 1e-7.
    Counterexample {
        section: "13.8.3",
        claim: "faithful_head_frozen",
        perturb: |s| a2c_seed(s, "faithful", 0, "value_head_max_change", 1e-7),
    },
    // "as in every one of our faithful runs" (beside the PyTorch peer's printout): one faithful
    // seed whose head moved.
    Counterexample {
        section: "13.8.3",
        claim: "torch_head_frozen",
        perturb: |s| a2c_seed(s, "faithful", 0, "value_head_max_change", 0.5),
    },
    // "the critic learns in every seed": one corrected head that did not move.
    Counterexample {
        section: "13.8.3",
        claim: "corrected_critic_learns",
        perturb: |s| a2c_seed(s, "corrected", 0, "value_head_max_change", 0.0),
    },
    // "in most seeds, 8 of the 10, the greedy policy never reaches the flag": three of them
    // reaching it half of the time, which leaves 5.
    Counterexample {
        section: "13.8.3",
        claim: "corrected_mostly_fails",
        perturb: |s| {
            for i in 0..3 {
                a2c_seed(s, "corrected", i, "greedy_successes", 50.0)
            }
        },
    },
    // "The corrected learner can get there": neither of its two greedy successes.
    Counterexample {
        section: "13.8.3",
        claim: "corrected_some_succeed",
        perturb: |s| {
            for i in [3, 9] {
                a2c_seed(s, "corrected", i, "greedy_successes", 0.0)
            }
        },
    },
    // "... each as reliably as the best faithful seed": one of them at 0.9, below the faithful
    // seeds' 1.
    Counterexample {
        section: "13.8.3",
        claim: "corrected_some_succeed",
        perturb: |s| a2c_seed(s, "corrected", 3, "greedy_successes", 90.0),
    },
    // "their first training successes come later than every faithful seed's": corrected seed 3
    // at the flag in episode 500, before most faithful seeds' first.
    Counterexample {
        section: "13.8.3",
        claim: "corrected_late",
        perturb: |s| {
            edit_rows(s, "curves", "variant", "corrected", |c, _, r| {
                if cell(c, r, "seed") == 3.0 && cell(c, r, "episode") == 500.0 {
                    set(c, r, "reached_goal", "true")
                }
            })
        },
    },
    // "the faithful agent's greedy success is higher than the corrected one's": the two
    // exchanged.
    Counterexample {
        section: "13.8.3",
        claim: "fix_worse_greedy",
        perturb: |s| swap(s, "per_seed", "greedy_successes", "faithful", "corrected"),
    },
    // "these ten paired seeds do not show that its share ... is higher": every faithful seed at
    // the flag in all of its last episodes, which they would show.
    Counterexample {
        section: "13.8.3",
        claim: "fix_worse_share",
        perturb: |s| {
            for i in 0..10 {
                a2c_seed(s, "faithful", i, "tail_goal_episodes", 500.0)
            }
        },
    },
    // "the value head moves more in every seed than in any corrected seed": one shielded head
    // that moved by 0.5, less than corrected seed 3's 0.58.
    Counterexample {
        section: "13.8.3",
        claim: "shielded_head_moves_more",
        perturb: |s| a2c_seed(s, "shielded-trunk", 0, "value_head_max_change", 0.5),
    },
    // "fewer [training episodes at the flag] in every shielded seed than in any faithful one":
    // one shielded seed with 3,000, more than faithful seed 4's 2,602.
    Counterexample {
        section: "13.8.3",
        claim: "shielded_fails",
        perturb: |s| {
            a2c_seed(
                s,
                "shielded-trunk",
                0,
                "training_episodes_reaching_goal",
                3000.0,
            )
        },
    },
    // "Its greedy policy reaches the flag in none of the 10 shielded runs": one that does once.
    Counterexample {
        section: "13.8.3",
        claim: "shielded_no_late_success",
        perturb: |s| a2c_seed(s, "shielded-trunk", 0, "greedy_successes", 1.0),
    },
];

/// Sets the greedy mean steps of every seed of 13.8.3's `zoo` reference to `f(i)`, the seed's
/// place in order (its mean greedy return is minus that).
fn a2c_zoo_steps(s: &mut Section, f: impl Fn(usize) -> f64) {
    for i in 0..10 {
        a2c_seed(s, "zoo", i, "greedy_mean_steps", f(i));
    }
}

/// Sets the setting `key` of 13.8.3's `zoo` reference in the recorded config.
fn a2c_zoo_setting(s: &mut Section, key: &str, x: serde_json::Value) {
    s.scalars.get_mut("config").expect("the config")["zoo"][key] = x;
}

/// 13.8.3's `zoo` reference claims, against stable-baselines3's committed runs (which the
/// changes leave as they are: only our side moves).
const S13_8_3_ZOO: &[Counterexample] = &[
    // "reaches the flag in most seeds" (or "only k of n"): every seed missing once, or none.
    Counterexample {
        section: "13.8.3",
        claim: "zoo_reaches_flag_most_seeds",
        perturb: |s| {
            let most = shown(&derive(s), "13.8.3", "zoo_reaches_flag_most_seeds") == Some(true);
            let k = if most { 99.0 } else { 100.0 };
            (0..10).for_each(|i| a2c_seed(s, "zoo", i, "greedy_successes", k));
        },
    },
    // "Ours does so in every one of its seeds" (or "not in every seed"): one seed's greedy
    // policy short of the flag in one evaluation episode, or every seed at the flag in all.
    Counterexample {
        section: "13.8.3",
        claim: "zoo_reaches_flag_every_seed",
        perturb: |s| {
            let every = shown(&derive(s), "13.8.3", "zoo_reaches_flag_every_seed") == Some(true);
            (0..10).for_each(|i| {
                let k = if every && i == 0 { 99.0 } else { 100.0 };
                a2c_seed(s, "zoo", i, "greedy_successes", k)
            });
        },
    },
    // "has it inside its interval" (or "does not"): our seeds near −150, or spread evenly
    // around the published −111.263.
    Counterexample {
        section: "13.8.3",
        claim: "zoo_published_inside",
        perturb: |s| {
            let inside = shown(&derive(s), "13.8.3", "zoo_published_inside") == Some(true);
            if inside {
                a2c_zoo_steps(s, |i| 150.0 + i as f64 * 0.5);
            } else {
                a2c_zoo_steps(s, |i| 111.263 + (i as f64 - 4.5));
            }
        },
    },
    // "ten seeds a side cannot tell from chance" (or "finds below the 5% level"): ours at
    // 190 to 194.5 steps, far below every SB3 seed, or ours equal to SB3's.
    Counterexample {
        section: "13.8.3",
        claim: "zoo_sb3_returns_not_told_apart",
        perturb: |s| {
            let apart = shown(&derive(s), "13.8.3", "zoo_sb3_returns_not_told_apart");
            if apart == Some(true) {
                a2c_zoo_steps(s, |i| 190.0 + i as f64 * 0.5);
            } else {
                let sb3 = rlbook::reproductions::s13_08_3_a2c::zoo::peer()
                    .expect("the committed SB3 runs")
                    .0
                    .evals;
                a2c_zoo_steps(s, |i| -sb3[i % sb3.len()]);
            }
        },
    },
    // "Both sides play the same 100 greedy episodes per seed": ours recorded with 50.
    Counterexample {
        section: "13.8.3",
        claim: "zoo_sb3_same_evaluation",
        perturb: |s| {
            s.scalars.get_mut("config").expect("the config")["eval_episodes"] =
                serde_json::json!(50)
        },
    },
    // "is above the best trivial baseline's" (or "not established"): every baseline episode
    // at the flag a million times over, or at minus a million.
    Counterexample {
        section: "13.8.3",
        claim: "zoo_vs_baseline",
        perturb: |s| flip_baselines(s, "zoo_vs_baseline", "greedy_success"),
    },
    // "its steps are fewer than those of a faithful run" (or "no smaller"): a budget of ten
    // million steps, or of a thousand.
    Counterexample {
        section: "13.8.3",
        claim: "zoo_budget_below_faithful",
        perturb: |s| {
            let fewer = shown(&derive(s), "13.8.3", "zoo_budget_below_faithful") == Some(true);
            let steps = if fewer { 10_000_000 } else { 1_000 };
            a2c_zoo_setting(s, "total_timesteps", serde_json::json!(steps))
        },
    },
    // "the hidden width, GAE's λ, the entropy weight, ... differ": the zoo with the chapter's
    // entropy weight.
    Counterexample {
        section: "13.8.3",
        claim: "zoo_settings_differ",
        perturb: |s| a2c_zoo_setting(s, "ent_coef", serde_json::json!(0.01)),
    },
    // "the learning rate, γ, the value weight and RMSprop's α are the same in both": a zoo
    // learning rate of 1e-3.
    Counterexample {
        section: "13.8.3",
        claim: "zoo_settings_shared",
        perturb: |s| a2c_zoo_setting(s, "learning_rate", serde_json::json!(1e-3)),
    },
];

/// Adds `by` to the return of every episode from `from` on of 13.7.2's variant `variant`, in
/// every seed.
fn dqn_late_returns(s: &mut Section, variant: &str, from: f64, by: f64) {
    edit_rows(s, "curves", "variant", variant, |c, _, r| {
        if cell(c, r, "episode") >= from {
            let x = cell(c, r, "return") + by;
            set(c, r, "return", x)
        }
    });
}

/// Adds `by` to the greedy evaluation return of every seed of 13.7.2's variant `variant`.
fn dqn_eval(s: &mut Section, variant: &str, by: f64) {
    edit_rows(s, "per_seed", "variant", variant, |c, _, r| {
        let x = cell(c, r, "greedy_eval_return") + by;
        set(c, r, "greedy_eval_return", x)
    });
}

/// Sets the returns of 13.7.2's variant `variant`, seed `seed`, from episode `from` on to the
/// time limit, 500.
fn dqn_holds_from(s: &mut Section, variant: &str, seed: f64, from: f64) {
    edit_rows(s, "curves", "variant", variant, |c, _, r| {
        if cell(c, r, "seed") == seed && cell(c, r, "episode") >= from {
            set(c, r, "return", "500.0")
        }
    });
}

/// The 13.7.2 counterexamples (DQN and its variants on CartPole).
const S13_7_2: &[Counterexample] = &[
    // "No seed of the corrected loop, nor of Double or Dueling, ends with a last-100 mean of
    // 475 or more": corrected seed 0 holding the pole for its last 100 episodes.
    Counterexample {
        section: "13.7.2",
        claim: "not_solved",
        perturb: |s| dqn_holds_from(s, "corrected", 0.0, 400.0),
    },
    // "Double's gain ... 11, is less than half the difference ten paired seeds detect": Double
    // 100 higher over the last 50 episodes of every seed.
    Counterexample {
        section: "13.7.2",
        claim: "double_gap_below_mdd",
        perturb: |s| dqn_late_returns(s, "double", 450.0, 100.0),
    },
    // "a rise that ten paired seeds establish for none of the three": the corrected loop 100
    // higher over episodes 450–499 in every seed.
    Counterexample {
        section: "13.7.2",
        claim: "no_clear_trend",
        perturb: |s| dqn_late_returns(s, "corrected", 450.0, 100.0),
    },
    // "no paired test of either against the corrected loop ... establishes that it is better":
    // Dueling's greedy evaluation 300 higher in every seed.
    Counterexample {
        section: "13.7.2",
        claim: "no_clear_improvement",
        perturb: |s| dqn_eval(s, "dueling", 300.0),
    },
    // "which ten paired seeds do not establish as higher": Double 100 higher over the last 50
    // episodes of every seed.
    Counterexample {
        section: "13.7.2",
        claim: "double_above_corrected",
        perturb: |s| dqn_late_returns(s, "double", 450.0, 100.0),
    },
    // "7 of its 10 seeds never reach a 500-step episode, against 3 ..., a difference ten seeds
    // do not establish": no Double seed ever reaching 500, where 7 corrected seeds do.
    Counterexample {
        section: "13.7.2",
        claim: "double_reaches_500",
        perturb: |s| {
            edit_rows(s, "curves", "variant", "double", |c, _, r| {
                if cell(c, r, "return") >= 500.0 {
                    set(c, r, "return", "499.0")
                }
            })
        },
    },
    // "Its greedy evaluation averages 205 against 200, a difference that ten seeds do not
    // establish": Double 300 higher in every seed.
    Counterexample {
        section: "13.7.2",
        claim: "double_eval_not_separable",
        perturb: |s| dqn_eval(s, "double", 300.0),
    },
    // "an earlier start that ten paired seeds do not establish": every Dueling seed at the
    // limit in episode 10.
    Counterexample {
        section: "13.7.2",
        claim: "dueling_first_500",
        perturb: |s| {
            edit_rows(s, "curves", "variant", "dueling", |c, _, r| {
                if cell(c, r, "episode") == 10.0 {
                    set(c, r, "return", "500.0")
                }
            })
        },
    },
    // "ten paired seeds do not distinguish it from the plain corrected loop": Dueling 300
    // higher over the last 50 episodes of every seed.
    Counterexample {
        section: "13.7.2",
        claim: "dueling_like_corrected",
        perturb: |s| dqn_late_returns(s, "dueling", 450.0, 300.0),
    },
    // "Its episodes are not cut at 500: 53 ... ran past 500 steps": none that did.
    Counterexample {
        section: "13.7.2",
        claim: "faithful_long_episodes",
        perturb: |s| {
            edit_rows(s, "curves", "variant", "faithful", |c, _, r| {
                if cell(c, r, "length") > 500.0 {
                    set(c, r, "length", 500)
                }
            })
        },
    },
    // "none of its seeds is 'solved' either": faithful seed 0 holding the pole for its last
    // 100 episodes.
    Counterexample {
        section: "13.7.2",
        claim: "faithful_only_solved",
        perturb: |s| dqn_holds_from(s, "faithful", 0.0, 400.0),
    },
    // "Such episodes inflate its last-50 mean": no faithful episode returns more than 500.
    Counterexample {
        section: "13.7.2",
        claim: "faithful_long_episodes_inflate",
        perturb: |s| {
            edit_rows(s, "curves", "variant", "faithful", |c, _, r| {
                let x = cell(c, r, "return").min(500.0);
                set(c, r, "return", format!("{x:?}"))
            })
        },
    },
    // "ten paired seeds do not distinguish it from the corrected loop": the faithful loop's
    // greedy evaluation 300 higher in every seed.
    Counterexample {
        section: "13.7.2",
        claim: "faithful_eval_like_corrected",
        perturb: |s| dqn_eval(s, "faithful", 300.0),
    },
    // "in each of them the runs are identical, episode for episode": the first episode of the
    // faithful run one step longer in the first seed whose corrected run never reaches 500.
    Counterexample {
        section: "13.7.2",
        claim: "identical_when_short",
        perturb: |s| {
            let t = s.tables["curves"].filter("variant", "corrected").unwrap();
            let (seeds, returns) = (t.f64s("seed").unwrap(), t.f64s("return").unwrap());
            let short = (0..10)
                .map(f64::from)
                .find(|&k| (0..seeds.len()).all(|i| seeds[i] != k || returns[i] < 500.0))
                .expect("a corrected seed that never reaches 500");
            edit_rows(s, "curves", "variant", "faithful", |c, _, r| {
                if cell(c, r, "seed") == short && cell(c, r, "episode") == 0.0 {
                    let x = cell(c, r, "return") + 1.0;
                    set(c, r, "return", x)
                }
            })
        },
    },
];

/// Sets the setting `key` of 13.7.2's `cleanrl` reference in the recorded config.
fn dqn_reference_setting(s: &mut Section, key: &str, x: serde_json::Value) {
    s.scalars.get_mut("config").expect("the config")["cleanrl"][key] = x;
}

/// Sets the greedy evaluation return of every seed of 13.7.2's reference to `f(i)`, the seed's
/// place in order.
fn dqn_reference_evals(s: &mut Section, f: impl Fn(usize) -> f64) {
    edit_rows(s, "per_seed", "variant", "cleanrl", |c, i, r| {
        set(c, r, "greedy_eval_return", format!("{:?}", f(i)))
    });
}

/// 13.7.2's reference claims, each with a sentence for either verdict where the data decides:
/// the changes move the greedy evaluations to the other side of the sentence shown.
const S13_7_2_REFERENCE: &[Counterexample] = &[
    // "solves CartPole-v1: the mean greedy return is at least 475" (or "does not"): every seed
    // at 100 where it solves, at 500 where it does not.
    Counterexample {
        section: "13.7.2",
        claim: "cleanrl_solves",
        perturb: |s| {
            let solves = shown(&derive(s), "13.7.2", "cleanrl_solves") == Some(true);
            dqn_reference_evals(s, |_| if solves { 100.0 } else { 500.0 });
        },
    },
    // "Most seeds solve it on their own" (or "not most"): the same change.
    Counterexample {
        section: "13.7.2",
        claim: "cleanrl_solves_most_seeds",
        perturb: |s| {
            let set: SetScores = |s, f| dqn_reference_evals(s, f);
            most_seeds_flip(s, "cleanrl_solves_most_seeds", set, (100.0, 500.0))
        },
    },
    // "That is every seed" (or "not every seed does"): one seed at 100 and the rest at 500 where
    // every seed solves it, every seed at 500 where one does not.
    Counterexample {
        section: "13.7.2",
        claim: "cleanrl_solves_every_seed",
        perturb: |s| {
            let set: SetScores = |s, f| dqn_reference_evals(s, f);
            every_seed_flip(s, "cleanrl_solves_every_seed", set, (100.0, 500.0))
        },
    },
    // "Each of our seeds scores above that mean" (or "only k of n"): one seed 10 below CleanRL's
    // 488.69 where each is above; every seed at 500 where some are not.
    Counterexample {
        section: "13.7.2",
        claim: "cleanrl_every_seed_above_published",
        perturb: |s| {
            let each = shown(&derive(s), "13.7.2", "cleanrl_every_seed_above_published");
            if each == Some(true) {
                dqn_reference_evals(s, |i| if i == 0 { 478.69 } else { 500.0 });
            } else {
                dqn_reference_evals(s, |_| 500.0);
            }
        },
    },
    // "the learning rate, the minibatch, the hidden widths and the floor of ε differ": the
    // reference with the chapter's learning rate.
    Counterexample {
        section: "13.7.2",
        claim: "cleanrl_settings_differ",
        perturb: |s| dqn_reference_setting(s, "lr", serde_json::json!(1e-3)),
    },
    // "the replay's size and γ are the same in both": a reference replay of 20,000.
    Counterexample {
        section: "13.7.2",
        claim: "cleanrl_settings_shared",
        perturb: |s| dqn_reference_setting(s, "buffer", serde_json::json!(20_000)),
    },
    // "the reference trains far longer": a budget of 1,000 steps.
    Counterexample {
        section: "13.7.2",
        claim: "cleanrl_trains_longer",
        perturb: |s| dqn_reference_setting(s, "steps", serde_json::json!(1_000)),
    },
];

/// Sets the setting `key` of 13.7.2's `zoo` reference in the recorded config.
fn dqn_zoo_setting(s: &mut Section, key: &str, x: serde_json::Value) {
    s.scalars.get_mut("config").expect("the config")["zoo"][key] = x;
}

/// Sets the greedy evaluation return of every seed of 13.7.2's `zoo` reference to `f(i)`, the
/// seed's place in order.
fn dqn_zoo_evals(s: &mut Section, f: impl Fn(usize) -> f64) {
    edit_rows(s, "per_seed", "variant", "zoo", |c, i, r| {
        set(c, r, "greedy_eval_return", format!("{:?}", f(i)))
    });
}

/// stable-baselines3's committed greedy returns of the zoo's settings, seed by seed.
fn sb3_zoo_evals() -> Vec<f64> {
    rlbook::reproductions::s13_07_2_dqn::zoo::peer()
        .expect("the committed SB3 runs")
        .evals
}

/// Our zoo seeds given either SB3's own returns (a difference no test can find) where the page
/// says the two cannot be told apart, or returns of 9 to 18, below every SB3 seed and solving
/// none, where it says they differ.
fn dqn_zoo_against_sb3(s: &mut Section, claim: &str) {
    if shown(&derive(s), "13.7.2", claim) == Some(true) {
        dqn_zoo_evals(s, |i| 9.0 + i as f64);
    } else {
        let sb3 = sb3_zoo_evals();
        dqn_zoo_evals(s, |i| sb3[i % sb3.len()]);
    }
}

/// 13.7.2's `zoo` reference claims, against stable-baselines3's committed runs (which the
/// changes leave as they are: only our side moves).
const S13_7_2_ZOO: &[Counterexample] = &[
    // "our code solves CartPole-v1" (or "does not"): every seed at 100, or at 500.
    Counterexample {
        section: "13.7.2",
        claim: "zoo_solves",
        perturb: |s| {
            let solves = shown(&derive(s), "13.7.2", "zoo_solves") == Some(true);
            dqn_zoo_evals(s, |_| if solves { 100.0 } else { 500.0 });
        },
    },
    // "Most seeds solve it on their own" (or "not most"): the same change.
    Counterexample {
        section: "13.7.2",
        claim: "zoo_solves_most_seeds",
        perturb: |s| {
            let set: SetScores = |s, f| dqn_zoo_evals(s, f);
            most_seeds_flip(s, "zoo_solves_most_seeds", set, (100.0, 500.0))
        },
    },
    // "That is every seed" (or "not every seed does"): the same change.
    Counterexample {
        section: "13.7.2",
        claim: "zoo_solves_every_seed",
        perturb: |s| {
            let set: SetScores = |s, f| dqn_zoo_evals(s, f);
            every_seed_flip(s, "zoo_solves_every_seed", set, (100.0, 500.0))
        },
    },
    // "Neither mean has an interval" (or "a mean shown without one has none"): our seeds spread
    // evenly from 100 to 370, which have a Student-t interval; or every one at 500, which has
    // none beside SB3's.
    Counterexample {
        section: "13.7.2",
        claim: "zoo_means_without_interval",
        perturb: |s| {
            let neither = shown(&derive(s), "13.7.2", "zoo_means_without_interval") == Some(true);
            if neither {
                dqn_zoo_evals(s, |i| 100.0 + 30.0 * i as f64);
            } else {
                dqn_zoo_evals(s, |_| 500.0);
            }
        },
    },
    // "ten seeds a side cannot tell from chance" (or "finds below the 5% level"): ours far
    // below SB3's in every seed, or ours equal to SB3's.
    Counterexample {
        section: "13.7.2",
        claim: "zoo_sb3_returns_not_told_apart",
        perturb: |s| dqn_zoo_against_sb3(s, "zoo_sb3_returns_not_told_apart"),
    },
    // "which ten seeds a side cannot tell apart either" (or "a difference the test finds"): no
    // seed of ours solved against SB3's solved ones, or ours equal to SB3's.
    Counterexample {
        section: "13.7.2",
        claim: "zoo_sb3_solve_rates_not_told_apart",
        perturb: |s| dqn_zoo_against_sb3(s, "zoo_sb3_solve_rates_not_told_apart"),
    },
    // "Every one of our seeds scores it" (or "k of our n"): one seed at 499, or all at 500.
    Counterexample {
        section: "13.7.2",
        claim: "zoo_every_seed_at_published",
        perturb: |s| {
            let each = shown(&derive(s), "13.7.2", "zoo_every_seed_at_published");
            if each == Some(true) {
                dqn_zoo_evals(s, |i| if i == 0 { 499.0 } else { 500.0 });
            } else {
                dqn_zoo_evals(s, |_| 500.0);
            }
        },
    },
    // "Both sides play the same 100 greedy episodes per seed": ours recorded with 50.
    Counterexample {
        section: "13.7.2",
        claim: "zoo_sb3_same_evaluation",
        perturb: |s| {
            s.scalars.get_mut("config").expect("the config")["eval_episodes"] =
                serde_json::json!(50)
        },
    },
    // "the learning rate, the replay's size, ... differ": the zoo with the chapter's rate.
    Counterexample {
        section: "13.7.2",
        claim: "zoo_settings_differ",
        perturb: |s| dqn_zoo_setting(s, "lr", serde_json::json!(1e-3)),
    },
    // "the minibatch and γ are the same in both": a zoo minibatch of 128.
    Counterexample {
        section: "13.7.2",
        claim: "zoo_settings_shared",
        perturb: |s| dqn_zoo_setting(s, "batch", serde_json::json!(128)),
    },
    // "its steps are fewer than those of a corrected run" (or "no smaller"): a budget of
    // 100,000 steps, or of 1,000.
    Counterexample {
        section: "13.7.2",
        claim: "zoo_budget_below_corrected",
        perturb: |s| {
            let fewer = shown(&derive(s), "13.7.2", "zoo_budget_below_corrected") == Some(true);
            let steps = if fewer { 100_000 } else { 1_000 };
            dqn_zoo_setting(s, "steps", serde_json::json!(steps))
        },
    },
];

/// Sets field `key` of step `step`'s sweeps in 13.5's typed `solution`.
fn set_step(s: &mut Section, step: usize, key: &str, x: u64) {
    s.scalars.get_mut("solution").expect("the solution")["steps"][step][key] = serde_json::json!(x);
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
        perturb: |s| set_step(s, 2, "sweeps", 3),
    },
    // "... where from V = 0 each would take more": the second one would take 2 from zero too.
    Counterexample {
        section: "13.5",
        claim: "later_two_sweeps",
        perturb: |s| set_step(s, 1, "cold_sweeps", 2),
    },
    // "its trace is the chapter's character for character": the trace the page shows has
    // step 0's value of cell 0 one printed digit lower, -0.0991273.
    Counterexample {
        section: "13.5",
        claim: "trace_identical",
        perturb: |s| {
            let t = s
                .texts
                .get_mut("trace.txt")
                .expect("the trace the page shows");
            *t = t.replacen("-0.0991272", "-0.0991273", 1);
        },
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
            s.scalars.get_mut("solution").unwrap()["optimal_values"][0] = serde_json::json!(0.8)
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
    // "none of these five is optimal": west optimal in state 9 too.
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
        // A count of states: the typed summary reads it as an integer.
        perturb: |s| {
            s.scalars.get_mut("exact").unwrap()["reachable_states"] = serde_json::json!(399)
        },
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
    // "(every visit to a sum below 12) land in other rows": seed 0 made no such visit, so
    // nothing shows that they do.
    Counterexample {
        section: "13.6.1",
        claim: "faithful_aliased_updates",
        perturb: |s| set_cell(s, "per_seed", 0, "low_sum_updates", "0"),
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

/// Rewrites column `col` of 13.8.2 REINFORCE's per-update table `table` (`progress` or
/// `losses`) in the rows of `variant`: `f` gets the row's seed, its update and the cell.
fn pg_rewrite(
    s: &mut Section,
    table: &str,
    variant: &str,
    col: &str,
    f: impl Fn(f64, f64, f64) -> f64,
) {
    edit_rows(s, table, "variant", variant, |c, _, r| {
        let x = f(cell(c, r, "seed"), cell(c, r, "update"), cell(c, r, col));
        set(c, r, col, x)
    });
}

/// Rewrites the deterministic evaluation return of every seed of 13.8.2 REINFORCE's
/// `variant` in its per-seed table: `f` gets the seed's index and its return.
fn pg_eval(s: &mut Section, variant: &str, f: impl Fn(usize, f64) -> f64) {
    rewrite(s, "per_seed", variant, "eval_return", |i, x| {
        format!("{:?}", f(i, x.parse::<f64>().expect("a return")))
    });
}

/// The 13.8.2 REINFORCE counterexamples (REINFORCE with a baseline on Pendulum-v1).
const S13_8_2_REINFORCE: &[Counterexample] = &[
    // "With 10 seeds ... can reach a one-sided p ... small enough to survive Holm's
    // adjustment": five seeds, whose smallest p (1/32) times the page's comparisons does not.
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "seeds_can_decide",
        perturb: |s| {
            // The trivial baselines are paired with the variants by seed: the same five.
            for t in ["progress", "losses", "baselines", "per_seed"] {
                let t = s.tables.get_mut(t).expect("the table");
                let j = t.columns.iter().position(|c| c == "seed").expect("seed");
                t.rows.retain(|r| r[j].parse::<f64>().unwrap() < 5.0);
            }
        },
    },
    // "The observed gap ... is below the first": corrected 100 higher in every seed, a gap of
    // 254 with the same spread of differences, above the detectable 215.
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "corrected_gap_below_mdd",
        perturb: |s| pg_eval(s, "corrected", |_, x| x + 100.0),
    },
    // "The gap between `bootstrapped` and `corrected` ... is below the second": bootstrapped
    // 300 higher in every seed, a gap of 547 above the detectable 451.
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "bootstrapped_gap_below_mdd",
        perturb: |s| pg_eval(s, "bootstrapped", |_, x| x + 300.0),
    },
    // "the chapter's printed reward lies inside the range of our seeds in 24 of its 30 rows":
    // every faithful reward 1,000 higher, above every printed row.
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "faithful_like_chapter",
        perturb: |s| {
            pg_rewrite(s, "progress", "faithful", "avg_reward", |_, _, x| {
                x + 1000.0
            })
        },
    },
    // "higher at the end than at the start in 10 of 10 seeds": seed 0's entropy at 0 over its
    // last 200 updates.
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "faithful_entropy_path",
        perturb: |s| {
            pg_rewrite(s, "progress", "faithful", "avg_entropy", |seed, u, x| {
                if seed == 0.0 && u >= 2800.0 { 0.0 } else { x }
            })
        },
    },
    // "the chapter's entropy lies below our lowest seed in 27 of its 30 printed rows": every
    // faithful entropy 5 nats lower.
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "faithful_faster_than_chapter",
        perturb: |s| pg_rewrite(s, "progress", "faithful", "avg_entropy", |_, _, x| x - 5.0),
    },
    // "never reaches 0.001 in absolute value in any of the updates": one update at 0.01.
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "faithful_adv_sum_tiny",
        perturb: |s| {
            pg_rewrite(s, "losses", "faithful", "adv_sum", |seed, u, x| {
                if seed == 3.0 && u == 1500.0 { 0.01 } else { x }
            })
        },
    },
    // "the actor loss ... is the entropy term to within a hundredth": the loss 0.05 higher.
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "faithful_actor_loss_is_entropy",
        perturb: |s| pg_rewrite(s, "losses", "faithful", "actor_loss", |_, _, x| x + 0.05),
    },
    // "its entropy rises faster ... higher in 10 of 10 seeds": returns-fixed's entropy 1 nat
    // lower, below faithful's.
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "returns_fixed_entropy_faster",
        perturb: |s| {
            pg_rewrite(s, "progress", "returns-fixed", "avg_entropy", |_, _, x| {
                x - 1.0
            })
        },
    },
    // "The entropy goes down ... from 0.98 over the first 100 updates to -0.66 over the last
    // 100": the last 100 updates 5 nats higher.
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "corrected_entropy_falls",
        perturb: |s| {
            pg_rewrite(s, "progress", "corrected", "avg_entropy", |_, u, x| {
                if u >= 2900.0 { x + 5.0 } else { x }
            })
        },
    },
    // "7 of them below the lowest faithful seed": every corrected reward 2,000 higher.
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "corrected_mixed_seeds",
        perturb: |s| {
            pg_rewrite(s, "progress", "corrected", "avg_reward", |_, _, x| {
                x + 2000.0
            })
        },
    },
    // "the deterministic policy earns ... against faithful's ...: better": the two exchanged.
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "corrected_eval_better",
        perturb: |s| swap(s, "per_seed", "eval_return", "faithful", "corrected"),
    },
    // "an RMS error of 164 in return units, so the baseline removes little": a squared error
    // of 100 over updates 1,000-1,099, an RMS error of 10.
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "corrected_critic_slow",
        perturb: |s| {
            pg_rewrite(s, "losses", "corrected", "critic_loss", |_, u, x| {
                if (1000.0..1100.0).contains(&u) {
                    100.0
                } else {
                    x
                }
            })
        },
    },
    // "ten seeds do not establish it": bootstrapped 500 higher in every seed, which they do.
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "bootstrapped_eval",
        perturb: |s| pg_eval(s, "bootstrapped", |_, x| x + 500.0),
    },
    // "higher in 7 of 10 seeds (... not established either)": bootstrapped's reward 2,000
    // higher in every update, which ten seeds establish.
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "bootstrapped_tail_reward",
        perturb: |s| {
            pg_rewrite(s, "progress", "bootstrapped", "avg_reward", |_, _, x| {
                x + 2000.0
            })
        },
    },
    // "2 of 10 seeds end above -1,000": every bootstrapped reward 2,000 lower.
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "bootstrapped_threshold",
        perturb: |s| {
            pg_rewrite(s, "progress", "bootstrapped", "avg_reward", |_, _, x| {
                x - 2000.0
            })
        },
    },
    // "the smoothed mean reward falls back by 435 late in training": a constant reward from
    // update 1,900 to 2,900.
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "bootstrapped_unstable",
        perturb: |s| {
            pg_rewrite(s, "progress", "bootstrapped", "avg_reward", |_, u, x| {
                if (1900.0..2900.0).contains(&u) {
                    -1000.0
                } else {
                    x
                }
            })
        },
    },
    // "the critic's squared error after update 500 ... below `corrected`'s": bootstrapped's
    // 100,000 higher in every update.
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "bootstrapped_critic_better",
        perturb: |s| {
            pg_rewrite(s, "losses", "bootstrapped", "critic_loss", |_, _, x| {
                x + 100000.0
            })
        },
    },
];

/// Adds `by` to column `col` of every row of 13.8.2 PPO's config `config` in `table`
/// (`progress` or `eval`).
fn ppo_shift(s: &mut Section, table: &str, config: &str, col: &str, by: f64) {
    edit_rows(s, table, "config", config, |c, _, r| {
        let x = cell(c, r, col) + by;
        set(c, r, col, x)
    });
}

/// Sets the setting at `path` (slash-separated, e.g. `ppo/n_epochs`) of 13.8.2 PPO's config
/// number `config` (0 is A, 1 is B) in the recorded config.
fn ppo_setting(s: &mut Section, config: usize, path: &str, x: f64) {
    let v = s
        .scalars
        .get_mut("config")
        .expect("the config")
        .pointer_mut(&format!("/configs/{config}/{path}"))
        .expect("the setting");
    // A whole number as an integer, so that a count setting still reads back typed.
    *v = if x.fract() == 0.0 {
        serde_json::json!(x as i64)
    } else {
        serde_json::json!(x)
    };
}

/// The 13.8.2 PPO counterexamples (PPO on Pendulum-v1, against stable-baselines3's runs).
/// SB3's runs are committed with the peer, not with the section, so a sentence about them
/// alone is falsified through what the section records beside them: the chapter's numbers and
/// the configs.
const S13_8_2_PPO: &[Counterexample] = &[
    // "so 300,000 becomes 37 × 8,192 = 303,104 steps": the runs of A logged last at 300,000.
    Counterexample {
        section: "13.8.2-ppo",
        claim: "whole_rollouts",
        perturb: |s| {
            edit_rows(s, "progress", "config", "A", |c, _, r| {
                if cell(c, r, "timesteps") == 303_104.0 {
                    set(c, r, "timesteps", 300_000)
                }
            })
        },
    },
    // "two one-sided tests do not establish ... that the two agree": our A seeds end at SB3's
    // mean, give or take a tenth, which they establish.
    Counterexample {
        section: "13.8.2-ppo",
        claim: "train_a_agrees",
        perturb: |s| {
            edit_rows(s, "progress", "config", "A", |c, _, r| {
                if cell(c, r, "timesteps") == 303_104.0 {
                    let wiggle = 0.1 * (cell(c, r, "seed") % 3.0 - 1.0);
                    set(c, r, "ep_rew_mean", -192.4 + wiggle)
                }
            })
        },
    },
    // "In B the difference ... is not significant": our B training rewards 150 higher.
    Counterexample {
        section: "13.8.2-ppo",
        claim: "train_b_undecided",
        perturb: |s| ppo_shift(s, "progress", "B", "ep_rew_mean", 150.0),
    },
    // "1 of SB3's 14 seeds ends below our lowest": our B training rewards 300 lower, below
    // every SB3 seed.
    Counterexample {
        section: "13.8.2-ppo",
        claim: "b_low_seeds",
        perturb: |s| ppo_shift(s, "progress", "B", "ep_rew_mean", -300.0),
    },
    // "without it the standard deviation ... falls ... to less than half": the same change
    // leaves no SB3 seed below ours to set aside.
    Counterexample {
        section: "13.8.2-ppo",
        claim: "b_spread_from_low_seeds",
        perturb: |s| ppo_shift(s, "progress", "B", "ep_rew_mean", -300.0),
    },
    // "A: ... (Welch p ..., not below 0.05)": our A evaluations 40 higher.
    Counterexample {
        section: "13.8.2-ppo",
        claim: "eval_a_undecided",
        perturb: |s| ppo_shift(s, "eval", "A", "mean_reward", 40.0),
    },
    // "B: ... not below 0.05 either": our B evaluations 150 lower.
    Counterexample {
        section: "13.8.2-ppo",
        claim: "eval_b_undecided",
        perturb: |s| ppo_shift(s, "eval", "B", "mean_reward", -150.0),
    },
    // "The chapter's config B evaluation ... lies inside the 95% prediction interval for one
    // run of ours": a chapter evaluation of -400, below it.
    Counterexample {
        section: "13.8.2-ppo",
        claim: "chapter_b_inside",
        perturb: |s| ppo_setting(s, 1, "chapter_eval", -400.0),
    },
    // "Its config A evaluation ... is above the mean of our A seeds": ours 50 higher.
    Counterexample {
        section: "13.8.2-ppo",
        claim: "chapter_a_above_ours",
        perturb: |s| ppo_shift(s, "eval", "A", "mean_reward", 50.0),
    },
    // "and above SB3's": a chapter evaluation of -250, below SB3's every seed.
    Counterexample {
        section: "13.8.2-ppo",
        claim: "chapter_a_above_sb3",
        perturb: |s| ppo_setting(s, 0, "chapter_eval", -250.0),
    },
    // "4 of our 20 are above ..., some but fewer than half": ours 100 higher, all above.
    Counterexample {
        section: "13.8.2-ppo",
        claim: "chapter_a_few_seeds",
        perturb: |s| ppo_shift(s, "eval", "A", "mean_reward", 100.0),
    },
    // ... and none: ours 100 lower, none above.
    Counterexample {
        section: "13.8.2-ppo",
        claim: "chapter_a_few_seeds",
        perturb: |s| ppo_shift(s, "eval", "A", "mean_reward", -100.0),
    },
    // "SB3's evaluate between ..., none of its 16 above": a chapter evaluation of -250.
    Counterexample {
        section: "13.8.2-ppo",
        claim: "chapter_a_no_sb3_seed",
        perturb: |s| ppo_setting(s, 0, "chapter_eval", -250.0),
    },
    // "closer to its speed in A than to the speed the update arithmetic alone would give it":
    // config B with A's 10 epochs, where that speed is A's own, above B's.
    Counterexample {
        section: "13.8.2-ppo",
        claim: "sb3_b_speed_nearer_a",
        perturb: |s| ppo_setting(s, 1, "ppo/n_epochs", 10.0),
    },
    // "Both configs take 1,280 minibatch steps per rollout": config B with minibatches of 64.
    Counterexample {
        section: "13.8.2-ppo",
        claim: "same_minibatch_steps",
        perturb: |s| ppo_setting(s, 1, "ppo/batch_size", 64.0),
    },
];

/// The deep pages' trivial-baseline claims ("beats the best trivial baseline", each with a
/// sentence for either verdict) and 13.8.2 PPO's check of the chapter's "from about −1500 to
/// about −100": a start below −1500 (every ep_rew_mean 1000 lower) or an end above −100 (300
/// higher) falsifies its half.
const BASELINES: &[Counterexample] = &[
    Counterexample {
        section: "13.7.2",
        claim: "faithful_vs_baseline",
        perturb: |s| flip_baselines(s, "faithful_vs_baseline", "greedy_eval_return"),
    },
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "faithful_below_baseline",
        perturb: |s| flip_below(s, "faithful_below_baseline", "eval_return"),
    },
    Counterexample {
        section: "13.7.2",
        claim: "corrected_vs_baseline",
        perturb: |s| flip_baselines(s, "corrected_vs_baseline", "greedy_eval_return"),
    },
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "corrected_below_baseline",
        perturb: |s| flip_below(s, "corrected_below_baseline", "eval_return"),
    },
    Counterexample {
        section: "13.7.2",
        claim: "double_vs_baseline",
        perturb: |s| flip_baselines(s, "double_vs_baseline", "greedy_eval_return"),
    },
    Counterexample {
        section: "13.7.2",
        claim: "dueling_vs_baseline",
        perturb: |s| flip_baselines(s, "dueling_vs_baseline", "greedy_eval_return"),
    },
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "faithful_vs_baseline",
        perturb: |s| flip_baselines(s, "faithful_vs_baseline", "eval_return"),
    },
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "returns_fixed_vs_baseline",
        perturb: |s| flip_baselines(s, "returns_fixed_vs_baseline", "eval_return"),
    },
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "returns_fixed_below_baseline",
        perturb: |s| flip_below(s, "returns_fixed_below_baseline", "eval_return"),
    },
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "corrected_vs_baseline",
        perturb: |s| flip_baselines(s, "corrected_vs_baseline", "eval_return"),
    },
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "bootstrapped_vs_baseline",
        perturb: |s| flip_baselines(s, "bootstrapped_vs_baseline", "eval_return"),
    },
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "bootstrapped_below_baseline",
        perturb: |s| flip_below(s, "bootstrapped_below_baseline", "eval_return"),
    },
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "zoo_gamma_vs_baseline",
        perturb: |s| flip_baselines(s, "zoo_gamma_vs_baseline", "eval_return"),
    },
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "no_setting_beats_baseline",
        perturb: |s| {
            // The trivial baselines far below every setting (all five shown above them) where
            // the page says none is, far above (none shown) where it says some are.
            let none = shown(&derive(s), "13.8.2-reinforce", "no_setting_beats_baseline")
                .expect("a claim with two sentences");
            let to = if none { -1e6 } else { 1e6 };
            let t = s.tables.get_mut("baselines").expect("the baselines");
            let j = t
                .columns
                .iter()
                .position(|c| c == "eval_return")
                .expect("the column");
            for row in &mut t.rows {
                row[j] = format!("{to:?}");
            }
        },
    },
    // "one row and one column per step of the update's 1200": our updates of two episodes, not
    // the peer's four.
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "torch_broadcast",
        perturb: |s| {
            let learner = &mut s.scalars.get_mut("config").expect("the config")["learner"];
            learner["episodes_per_update"] = serde_json::json!(2);
        },
    },
    Counterexample {
        section: "13.8.2-ppo",
        claim: "reinforce_protocol_a_vs_baseline",
        perturb: |s| {
            // The trivial policies' rows of the second evaluation, past config A's either way.
            let beats = shown(&derive(s), "13.8.2-ppo", "reinforce_protocol_a_vs_baseline")
                .expect("a claim with two sentences");
            let to = if beats { 1e6 } else { -1e6 };
            for policy in ["random", "zero_torque"] {
                edit_rows(s, "reinforce_protocol", "policy", policy, |c, _, r| {
                    set(c, r, "eval_return", format!("{to:?}"))
                });
            }
        },
    },
    Counterexample {
        section: "13.8.2-ppo",
        claim: "reinforce_protocol_a_at_zoo",
        perturb: |s| {
            // Config A's second evaluation moved onto the zoo's figure (every seed at it, no
            // spread: inside) or 300 away from it (outside), whichever reverses the verdict.
            let inside = shown(&derive(s), "13.8.2-ppo", "reinforce_protocol_a_at_zoo")
                .expect("a claim with two sentences");
            edit_rows(s, "reinforce_protocol", "policy", "A", |c, rank, r| {
                let x = if inside {
                    cell(c, r, "eval_return") - 300.0
                } else {
                    -172.225 + if rank % 2 == 0 { 1.0 } else { -1.0 }
                };
                set(c, r, "eval_return", format!("{x:?}"))
            });
        },
    },
    Counterexample {
        section: "13.8.3",
        claim: "faithful_vs_baseline",
        perturb: |s| flip_baselines(s, "faithful_vs_baseline", "greedy_success"),
    },
    Counterexample {
        section: "13.8.3",
        claim: "corrected_vs_baseline",
        perturb: |s| flip_baselines(s, "corrected_vs_baseline", "greedy_success"),
    },
    Counterexample {
        section: "13.8.3",
        claim: "shielded_trunk_vs_baseline",
        perturb: |s| flip_baselines(s, "shielded_trunk_vs_baseline", "greedy_success"),
    },
    Counterexample {
        section: "13.8.2-ppo",
        claim: "ours_a_vs_baseline",
        perturb: |s| flip_baselines(s, "ours_a_vs_baseline", "mean_reward"),
    },
    Counterexample {
        section: "13.8.2-ppo",
        claim: "chapter_start_a",
        perturb: |s| ppo_shift(s, "progress", "A", "ep_rew_mean", -1000.0),
    },
    Counterexample {
        section: "13.8.2-ppo",
        claim: "chapter_end_a",
        perturb: |s| ppo_shift(s, "progress", "A", "ep_rew_mean", 300.0),
    },
    Counterexample {
        section: "13.8.2-ppo",
        claim: "ours_b_vs_baseline",
        perturb: |s| flip_baselines(s, "ours_b_vs_baseline", "mean_reward"),
    },
    Counterexample {
        section: "13.8.2-ppo",
        claim: "chapter_start_b",
        perturb: |s| ppo_shift(s, "progress", "B", "ep_rew_mean", -1000.0),
    },
    Counterexample {
        section: "13.8.2-ppo",
        claim: "chapter_end_b",
        perturb: |s| ppo_shift(s, "progress", "B", "ep_rew_mean", 300.0),
    },
];

/// Sets every seed's score of one reference with `set` (it gets the seed's place in order and
/// the score to give it).
type SetScores = fn(&mut Section, &dyn Fn(usize) -> f64);

/// Flips a "most seeds" claim: every seed at `fail` where the page says most succeed, every
/// seed at `pass` where it says they do not.
fn most_seeds_flip(s: &mut Section, claim: &str, set: SetScores, (fail, pass): (f64, f64)) {
    let most = shown(&derive(s), &s.id.clone(), claim) == Some(true);
    set(s, &|_| if most { fail } else { pass });
}

/// Flips an "every seed" claim: one seed at `fail` and the rest at `pass` where the page says
/// every seed succeeds, every seed at `pass` where it says one does not.
fn every_seed_flip(s: &mut Section, claim: &str, set: SetScores, (fail, pass): (f64, f64)) {
    let every = shown(&derive(s), &s.id.clone(), claim) == Some(true);
    set(s, &|i| if every && i == 0 { fail } else { pass });
}

/// Moves every trivial baseline of `section` (column `col` of `baselines.csv`) far past the
/// learner named by the either-claim `claim`, in the direction that reverses the verdict the
/// committed data gives: far above it where the learner beats them, far below where it does not.
fn flip_baselines(s: &mut Section, claim: &str, col: &str) {
    let beats = shown(&derive(s), &s.id.clone(), claim).expect("a claim with two sentences");
    let to = if beats { 1e6 } else { -1e6 };
    let t = s.tables.get_mut("baselines").expect("the baselines");
    let j = t.columns.iter().position(|c| c == col).expect("the column");
    for row in &mut t.rows {
        row[j] = format!("{to:?}");
    }
}

/// Moves every trivial baseline far above the learners where the page says a learner is below
/// the best of them, far below where it says it is not: the mirror of [`flip_baselines`].
fn flip_below(s: &mut Section, claim: &str, col: &str) {
    let below = shown(&derive(s), &s.id.clone(), claim).expect("a claim with two sentences");
    let to = if below { -1e6 } else { 1e6 };
    let t = s.tables.get_mut("baselines").expect("the baselines");
    let j = t.columns.iter().position(|c| c == col).expect("the column");
    for row in &mut t.rows {
        row[j] = format!("{to:?}");
    }
}

/// Sets the deterministic return of every seed of 13.8.2-reinforce's reference `zoo-a2c` to
/// `f(i)`, the seed's place in order.
fn zoo_a2c_evals(s: &mut Section, f: impl Fn(usize) -> f64) {
    pg_eval(s, "zoo-a2c", |i, _| f(i));
}

/// stable-baselines3's committed runs that 13.8.2-reinforce's reference is set beside.
fn zoo_a2c_sb3() -> Vec<f64> {
    let what = "stable-baselines3's committed A2C runs on Pendulum-v1";
    rlbook::section::sb3_peer::Peer::read("a2c_pendulum_sb3_eval.csv", "zoo", what)
        .expect("the committed SB3 runs")
        .evals
}

/// 13.8.2-reinforce's `zoo-a2c` reference claims, against stable-baselines3's committed runs
/// (which the changes leave as they are, but for `sb3_at_zoo_most_seeds`: only our side moves).
const S13_8_2_ZOO_A2C: &[Counterexample] = &[
    // "Most seeds reach zoo level" (or "only k of n do"): every seed at −400, or at −150.
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "zoo_a2c_at_zoo_most_seeds",
        perturb: |s| {
            let set: SetScores = |s, f| zoo_a2c_evals(s, f);
            most_seeds_flip(s, "zoo_a2c_at_zoo_most_seeds", set, (-400.0, -150.0))
        },
    },
    // "That is every seed" (or "Not every seed is"): one seed at −400 among seeds at −150, or
    // all at −150.
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "zoo_a2c_at_zoo_every_seed",
        perturb: |s| {
            let set: SetScores = |s, f| zoo_a2c_evals(s, f);
            every_seed_flip(s, "zoo_a2c_at_zoo_every_seed", set, (-400.0, -150.0))
        },
    },
    // "stable-baselines3's own runs are at zoo level in k of n seeds, most of them too" (or
    // "only"): the peer's file cannot be changed here, so the zoo level moves instead, through
    // the evaluation episodes it is computed for; one episode makes the level −369.4, a
    // thousand −169.5, which the committed SB3 runs fall on either side of.
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "sb3_at_zoo_most_seeds",
        perturb: |s| {
            let most = shown(&derive(s), "13.8.2-reinforce", "sb3_at_zoo_most_seeds");
            let episodes = if most == Some(true) { 1000 } else { 1 };
            s.scalars.get_mut("config").expect("the config")["eval_episodes"] =
                serde_json::json!(episodes)
        },
    },
    // "has it inside its interval" (or "does not"): our seeds near −300, or spread evenly
    // around the published −162.965.
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "zoo_a2c_published_inside",
        perturb: |s| {
            let inside = shown(&derive(s), "13.8.2-reinforce", "zoo_a2c_published_inside");
            if inside == Some(true) {
                zoo_a2c_evals(s, |i| -300.0 + i as f64 * 0.5);
            } else {
                zoo_a2c_evals(s, |i| -162.965 + (i as f64 - 4.5));
            }
        },
    },
    // "ten seeds a side cannot tell from chance" (or "finds below the 5% level"): ours at
    // −1,500 and below, under every SB3 seed, or ours equal to SB3's.
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "zoo_a2c_sb3_not_told_apart",
        perturb: |s| {
            let apart = shown(&derive(s), "13.8.2-reinforce", "zoo_a2c_sb3_not_told_apart");
            if apart == Some(true) {
                zoo_a2c_evals(s, |i| -1500.0 - i as f64);
            } else {
                let sb3 = zoo_a2c_sb3();
                zoo_a2c_evals(s, |i| sb3[i % sb3.len()]);
            }
        },
    },
    // "Both sides play the same 10 deterministic episodes per seed": ours recorded with 5.
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "zoo_a2c_sb3_same_evaluation",
        perturb: |s| {
            s.scalars.get_mut("config").expect("the config")["eval_episodes"] = serde_json::json!(5)
        },
    },
    // "above the best trivial baseline's" (or "not shown"): every baseline episode far above
    // the reference, or far below.
    Counterexample {
        section: "13.8.2-reinforce",
        claim: "zoo_a2c_vs_baseline",
        perturb: |s| flip_baselines(s, "zoo_a2c_vs_baseline", "eval_return"),
    },
];

/// Every counterexample, of every migrated section.
const ALL: &[&[Counterexample]] = &[
    S13_9_2,
    S13_9_3,
    S13_6_3,
    S13_6_2,
    S13_9_1,
    S13_8_3,
    S13_8_3_ZOO,
    S13_7_2,
    S13_7_2_REFERENCE,
    S13_7_2_ZOO,
    S13_5,
    S13_6_4,
    S13_6_1,
    S13_8_2_REINFORCE,
    S13_8_2_ZOO_A2C,
    S13_8_2_PPO,
    BASELINES,
];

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

fn claim<'a>(claims: &'a [Claim], section: &str, name: &str) -> &'a Claim {
    claims
        .iter()
        .find(|c| c.id == name)
        .unwrap_or_else(|| panic!("{section}: no claim {name}"))
}

fn holds(claims: &[Claim], section: &str, name: &str) -> bool {
    claim(claims, section, name).holds
}

/// The sentence the page shows for a claim: the one sentence (`None`), or, for a claim with a
/// sentence for either verdict, which of the two (`Some(verdict)`).
fn shown(claims: &[Claim], section: &str, name: &str) -> Option<bool> {
    claim(claims, section, name).verdict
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
        let shown_before = shown(&derive(&s), x.section, x.claim);
        let before = s.clone();
        (x.perturb)(&mut s);
        assert!(
            s != before,
            "{} {}: the change changed nothing",
            x.section,
            x.claim
        );
        let after = derive(&s);
        // A claim with a sentence for either verdict always holds; the change must make the
        // sentence shown on the committed data false, so the check must give the other verdict.
        let still = match shown_before {
            Some(v) => shown(&after, x.section, x.claim) == Some(v),
            None => holds(&after, x.section, x.claim),
        };
        if still {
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

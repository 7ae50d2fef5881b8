//! 13.4/13.5: policy iteration and value iteration on the chapter's 3x3 gridworld.
//!
//! The chapter's semantics exactly: in-place (Gauss–Seidel) evaluation sweeps, θ = 1e-4 on the
//! largest change in a sweep, the value array carried over from one policy-iteration step to the
//! next, initial policy all "up", argmax ties to the lowest action. Because all of this is
//! deterministic, our trace must equal the chapter's to every printed digit. Beyond the chapter:
//! each evaluated policy's V^π solved exactly as (I − γP_π)V = R_π, compared with iterative
//! evaluation run to θ = 1e-12, and the sweep counts of every step.

use super::Ctx;
use crate::Result;
use crate::env::gridworld::{ACTION_NAMES, Gridworld};
use crate::mdp::{TabularMdp, dp, exact};
use crate::pages::{methods, threshold};
use crate::report::npfmt::{float_array, int_array};
use crate::report::plot::{self, GridCell, Series};
use crate::report::{Cell, Report, Table};
use plotters::style::RGBColor;
use serde_json::json;

/// The chapter's settings for 13.5.
///
/// Serialized as the summary's `config`; settings marked `serde(skip)` are not part of it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Config {
    /// Discount factor γ.
    pub gamma: f64,
    /// Stopping threshold θ on the largest change in one sweep.
    pub theta: f64,
    /// θ for the tight iterative evaluation compared with the exact solve.
    pub tight_theta: f64,
    /// Agreement asserted between the exact solve and the tight iterative evaluation.
    pub exact_tolerance: f64,
}

/// This section's rows of the 13.10.1 method table.
pub const METHODS: &[methods::MethodRow] = {
    /// A planner's row: exact, from the given model, read against the exact V*(0).
    #[rustfmt::skip]
    const fn row(
        method: &'static str, metric: &'static str, value: &'static str, label: &'static str,
    ) -> methods::MethodRow {
        let given = threshold::Spec::Text("0 (the model is given)");
        methods::MethodRow::new(method, ["model-based", "none", "—"], metric, value, given)
            .over(methods::Over::Exact).against(methods::Reference::value("exact.v0", label))
    }
    &[
        row(
            "policy iteration",
            "policy-iteration steps to the optimal policy",
            "pi.steps",
            "exact V*(0) of that policy",
        ),
        row(
            "value iteration",
            "value-iteration sweeps until a sweep changes nothing",
            "vi.sweeps",
            "exact V*(0)",
        ),
    ]
};

/// γ = 0.9, θ = 1e-4 (the chapter); θ = 1e-12 and 1e-9 agreement for the exact comparison.
pub const CONFIG: Config = Config {
    gamma: 0.9,
    theta: 1e-4,
    tight_theta: 1e-12,
    exact_tolerance: 1e-9,
};

/// What the chapter's notebook printed, verbatim (NumPy's array formatting included).
pub const CHAPTER_TRACE: &str = "\
iteration 0: policy = [0 0 0 0 0 1 0 3 0], V = [-0.0991272  -0.0991272  -0.0991272  -0.09921448  0.         -0.09921448
 -0.09929303 -1.          0.        ]
iteration 1: policy = [0 0 1 0 0 1 3 3 0], V = [-0.09929303 -0.09929303 -0.09929303 -0.09936373  0.          1.
 -0.09942736  1.          0.        ]
iteration 2: policy = [0 3 1 1 0 1 3 3 0], V = [-0.09942736 -0.09942736  0.89       -0.09948462  0.          1.
  0.89        1.          0.        ]
iteration 3: policy = [1 3 1 1 0 1 3 3 0], V = [-0.09953616  0.791       0.89        0.791       0.          1.
  0.89        1.          0.        ]
iteration 4: policy = [1 3 1 1 0 1 3 3 0], V = [0.7019 0.791  0.89   0.791  0.     1.     0.89   1.     0.    ]
Optimal Policy (0=up,1=down,2=left,3=right): [1 3 1 1 0 1 3 3 0]
Optimal Values: [0.7019 0.791  0.89   0.791  0.     1.     0.89   1.     0.    ]
";

/// One printed iteration of a trace: the policy and the values as printed (text, so that the
/// number of printed digits is kept).
#[derive(Debug, Clone, PartialEq)]
pub struct PrintedStep {
    /// The printed policy.
    pub policy: Vec<usize>,
    /// The printed values, as the digits NumPy printed.
    pub values: Vec<String>,
}

/// Parses the `iteration k: policy = [...], V = [...]` lines of a trace in the chapter's format.
pub fn parse_trace(trace: &str) -> Vec<PrintedStep> {
    let flat = trace.replace('\n', " ");
    let mut steps = Vec::new();
    for chunk in flat.split("iteration ").skip(1) {
        let inside = |from: &str| -> Vec<String> {
            chunk
                .split_once(from)
                .and_then(|(_, rest)| rest.split_once(']'))
                .map(|(body, _)| body.split_whitespace().map(str::to_string).collect())
                .unwrap_or_default()
        };
        let policy = inside("policy = [")
            .iter()
            .filter_map(|a| a.parse().ok())
            .collect();
        steps.push(PrintedStep {
            policy,
            values: inside("V = ["),
        });
    }
    steps
}

/// Whether `ours` rounds to `printed` at the number of decimals printed (NumPy trims trailing
/// zeros, so `0.89` means 0.89000000 to 8 decimals, and `0.` means 0 to 8 decimals).
pub fn agrees_to_printed_digits(ours: f64, printed: &str) -> bool {
    let Ok(p) = printed.parse::<f64>() else {
        return false;
    };
    (ours - p).abs() <= 0.5e-8 + 1e-15
}

/// How many lines of `ours` are identical to the line of `chapter` at the same place (each with
/// its line break), and how many lines the longer of the two has.
pub fn trace_lines(ours: &str, chapter: &str) -> (usize, usize) {
    let (a, b): (Vec<&str>, Vec<&str>) = (
        ours.split_inclusive('\n').collect(),
        chapter.split_inclusive('\n').collect(),
    );
    let same = a.iter().zip(&b).filter(|(x, y)| x == y).count();
    (same, a.len().max(b.len()))
}

/// The `Optimal Policy` and `Optimal Values` lines that end a trace, as one printed step.
fn printed_final(trace: &str) -> Option<PrintedStep> {
    let body = |from: &str| -> Option<Vec<String>> {
        let rest = trace.split_once(from)?.1.split_once('[')?.1;
        let (inside, _) = rest.split_once(']')?;
        Some(inside.split_whitespace().map(str::to_string).collect())
    };
    let policy = body("Optimal Policy")?
        .iter()
        .map(|a| a.parse().ok())
        .collect::<Option<Vec<usize>>>()?;
    Some(PrintedStep {
        policy,
        values: body("Optimal Values")?,
    })
}

/// How many of the numbers `chapter` prints (every step's policy and values, then the final
/// policy and values) `ours` agree with, an action exactly and a value to its printed digits,
/// and how many numbers it prints.
pub fn printed_numbers(ours: &[dp::PolicyIterationStep], chapter: &str) -> (usize, usize) {
    let mut printed = parse_trace(chapter);
    let mut mine: Vec<&dp::PolicyIterationStep> = ours.iter().collect();
    if let (Some(last), Some(fin)) = (ours.last(), printed_final(chapter)) {
        printed.push(fin);
        mine.push(last);
    }
    let (mut agree, mut total) = (0, 0);
    for (i, p) in printed.iter().enumerate() {
        total += p.policy.len() + p.values.len();
        let Some(st) = mine.get(i) else { continue };
        agree += p
            .policy
            .iter()
            .zip(&st.policy)
            .filter(|(a, b)| a == b)
            .count();
        agree += p
            .values
            .iter()
            .zip(&st.values)
            .filter(|(pv, v)| agrees_to_printed_digits(**v, pv))
            .count();
    }
    (agree, total)
}

fn comparison_table(ours: &[dp::PolicyIterationStep]) -> (String, bool) {
    let chapter = parse_trace(CHAPTER_TRACE);
    let mut all = chapter.len() == ours.len();
    let mut md = String::from(
        "| step | state | action (chapter) | action (ours) | V printed by the chapter | V ours (full precision) | agree |\n|---|---|---|---|---|---|---|\n",
    );
    for (i, st) in ours.iter().enumerate() {
        let Some(ch) = chapter.get(i) else { break };
        all &= ch.policy.len() == st.policy.len() && ch.values.len() == st.values.len();
        for s in 0..st.values.len() {
            let (pa, pv) = (ch.policy.get(s), ch.values.get(s));
            let ok = pa == Some(&st.policy[s])
                && pv.is_some_and(|p| agrees_to_printed_digits(st.values[s], p));
            all &= ok;
            md += &format!(
                "| {i} | {s} | {} | {} | {} | {:?} | {} |\n",
                pa.map_or("–".to_string(), |a| a.to_string()),
                st.policy[s],
                pv.map_or("–", |v| v.as_str()),
                st.values[s],
                if ok { "yes" } else { "**no**" }
            );
        }
    }
    (md, all)
}

fn np_values(v: &[f64]) -> String {
    // The values here never need NumPy's scientific notation; fall back to Debug if they did.
    float_array(v).unwrap_or_else(|| format!("{v:?}"))
}

fn np_policy(p: &[usize]) -> String {
    int_array(&p.iter().map(|&a| a as i64).collect::<Vec<_>>())
}

/// The trace in the chapter's print format.
pub fn trace_text(steps: &[dp::PolicyIterationStep]) -> String {
    let mut out = String::new();
    for (i, st) in steps.iter().enumerate() {
        out += &format!(
            "iteration {i}: policy = {}, V = {}\n",
            np_policy(&st.policy),
            np_values(&st.values)
        );
    }
    if let Some(last) = steps.last() {
        out += &format!(
            "Optimal Policy (0=up,1=down,2=left,3=right): {}\n",
            np_policy(&last.policy)
        );
        out += &format!("Optimal Values: {}\n", np_values(&last.values));
    }
    out
}

const ARROWS: [(f64, f64); 4] = [(0.0, 1.0), (0.0, -1.0), (-1.0, 0.0), (1.0, 0.0)];

fn grid_figure(world: &Gridworld, policy: &[usize], values: &[f64], title: &str) -> Result<String> {
    let cells: Vec<GridCell> = (0..world.n_states())
        .map(|s| {
            let fill = if s == world.goal {
                RGBColor(190, 235, 190)
            } else if world.holes.contains(&s) {
                RGBColor(245, 190, 185)
            } else {
                RGBColor(255, 255, 255)
            };
            GridCell {
                fill,
                arrow: (!world.is_terminal(s)).then(|| ARROWS[policy[s]]),
                label: format!("V={:.2}", values[s]),
            }
        })
        .collect();
    plot::grid(world.rows, world.cols, title, &cells)
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// The exact comparison for one evaluated policy.
struct ExactCheck {
    exact: Vec<f64>,
    tight: Vec<f64>,
    tight_sweeps: usize,
    /// Sweeps of the chapter's evaluation (θ) had it started from V = 0 instead of the
    /// previous step's values: what carrying the values over saves.
    cold_sweeps: usize,
}

fn exact_check(mdp: &TabularMdp, policy: &[usize], cfg: &Config) -> Result<ExactCheck> {
    let exact = exact::evaluate_deterministic(mdp, policy, cfg.gamma)?;
    let mut tight = vec![0.0; mdp.n_states()];
    let conv = dp::evaluate_policy(
        mdp,
        policy,
        &mut tight,
        cfg.gamma,
        cfg.tight_theta,
        1_000_000,
    )?;
    let mut cold = vec![0.0; mdp.n_states()];
    let cold_conv = dp::evaluate_policy(mdp, policy, &mut cold, cfg.gamma, cfg.theta, 1_000_000)?;
    Ok(ExactCheck {
        exact,
        tight,
        tight_sweeps: conv.sweeps,
        cold_sweeps: cold_conv.sweeps,
    })
}

fn exact_markdown(rows: &[(usize, usize, usize, f64, f64)]) -> String {
    let mut md = String::from(
        "| step | sweeps (θ = 1e-4) | max \\|V − V<sup>π</sup>\\| at θ = 1e-4 | sweeps (θ = 1e-12) | max \\|V − V<sup>π</sup>\\| at θ = 1e-12 |\n|---|---|---|---|---|\n",
    );
    for (i, s4, s12, e4, e12) in rows {
        md += &format!("| {i} | {s4} | {e4:.3e} | {s12} | {e12:.3e} |\n");
    }
    md
}

/// Runs 13.5 (deterministic: the seed is not used).
pub fn run(_ctx: &Ctx) -> Result<Report> {
    let cfg = CONFIG;
    let world = Gridworld::chapter();
    let mdp = world.to_mdp()?;
    let n = mdp.n_states();
    let mut report = Report::new("13.5", "Dynamic programming on the 3x3 gridworld");

    // Policy iteration, the chapter's loop.
    let initial = vec![0usize; n];
    let steps = dp::policy_iteration(&mdp, &initial, cfg.gamma, cfg.theta, 100)?;
    let trace = trace_text(&steps);
    let mut pi_table = Table::new(
        "policy_iteration",
        &["iteration", "state", "action", "value"],
    );
    for (i, st) in steps.iter().enumerate() {
        for s in 0..n {
            pi_table.push(vec![
                Cell::from(i),
                s.into(),
                st.policy[s].into(),
                st.values[s].into(),
            ]);
        }
    }

    // Exact V^π of every policy the loop evaluated (the policy before each improvement).
    let mut exact_table = Table::new(
        "exact_evaluation",
        &[
            "iteration",
            "state",
            "action",
            "value_theta_1e-4",
            "value_theta_1e-12",
            "value_exact",
        ],
    );
    let mut exact_rows = Vec::new();
    let mut worst_tight: f64 = 0.0;
    let mut exact_rows_md = Vec::new();
    for (i, st) in steps.iter().enumerate() {
        let evaluated = if i == 0 {
            &initial
        } else {
            &steps[i - 1].policy
        };
        let chk = exact_check(&mdp, evaluated, &cfg)?;
        for s in 0..n {
            exact_table.push(vec![
                Cell::from(i),
                s.into(),
                evaluated[s].into(),
                st.values[s].into(),
                chk.tight[s].into(),
                chk.exact[s].into(),
            ]);
        }
        let tight_err = max_abs_diff(&chk.exact, &chk.tight);
        exact_rows_md.push((
            i,
            st.sweeps,
            chk.tight_sweeps,
            max_abs_diff(&chk.exact, &st.values),
            tight_err,
        ));
        worst_tight = worst_tight.max(tight_err);
        exact_rows.push(json!({
            "iteration": i,
            "policy_evaluated": evaluated,
            "sweeps_theta_1e-4": st.sweeps,
            "sweeps_theta_1e-12": chk.tight_sweeps,
            "sweeps_theta_1e-4_from_zero": chk.cold_sweeps,
            "max_abs_error_theta_1e-4": max_abs_diff(&chk.exact, &st.values),
            "max_abs_error_theta_1e-12": tight_err,
        }));
    }
    if worst_tight > cfg.exact_tolerance {
        return Err(crate::Error::InvalidConfig {
            field: "exact_tolerance",
            reason: format!("iterative and exact evaluation differ by {worst_tight:e}"),
        });
    }

    // Value iteration (13.5.3) from V = 0 with the same θ.
    let mut v = vec![0.0; n];
    let mut vi_table = Table::new("value_iteration", &["sweep", "state", "value"]);
    let mut vi_deltas = Vec::new();
    let mut prev = v.clone();
    let vi = dp::value_iteration(&mdp, &mut v, cfg.gamma, cfg.theta, 10_000, |sweep, vals| {
        for (s, &x) in vals.iter().enumerate() {
            vi_table.push(vec![Cell::from(sweep), s.into(), x.into()]);
        }
        vi_deltas.push((sweep as f64, max_abs_diff(&prev, vals)));
        prev.copy_from_slice(vals);
    })?;
    let vi_policy = dp::greedy_policy(&mdp, &v, cfg.gamma);
    let mut vi_policy_table = Table::new("value_iteration_policy", &["state", "action", "value"]);
    for s in 0..n {
        vi_policy_table.push(vec![Cell::from(s), vi_policy[s].into(), v[s].into()]);
    }

    let last = steps
        .last()
        .expect("policy iteration ran at least one step");
    let v_star = exact::evaluate_deterministic(&mdp, &last.policy, cfg.gamma)?;
    let non_terminal: Vec<usize> = (0..n).filter(|&s| !mdp.is_terminal(s)).collect();
    let same_policy = non_terminal.iter().all(|&s| vi_policy[s] == last.policy[s]);

    report.scalar("config", cfg);
    report.scalar("gamma", cfg.gamma);
    report.scalar("theta", cfg.theta);
    let (comparison, digits_agree) = comparison_table(&steps);
    report.scalar("trace_identical_to_chapter", trace == CHAPTER_TRACE);
    report.scalar("every_printed_number_agrees", digits_agree);
    report.scalar(
        "policy_iteration",
        json!({
            "steps": steps.len(),
            "sweeps_per_step": steps.iter().map(|s| s.sweeps).collect::<Vec<_>>(),
            "policy": last.policy,
            "policy_names": last.policy.iter().map(|&a| ACTION_NAMES[a]).collect::<Vec<_>>(),
            "values": last.values,
        }),
    );
    report.scalar(
        "value_iteration",
        json!({
            "sweeps": vi.sweeps,
            "last_delta": vi.last_delta,
            "policy": vi_policy,
            "values": v,
            "same_policy_as_policy_iteration": same_policy,
            "max_abs_diff_from_policy_iteration": max_abs_diff(&v, &last.values),
        }),
    );
    report.scalar(
        "exact",
        json!({
            "optimal_values": v_star,
            "per_step": exact_rows,
            "max_abs_error_theta_1e-12": worst_tight,
            "tolerance": cfg.exact_tolerance,
        }),
    );

    report.table(pi_table);
    report.table(exact_table);
    report.table(vi_table);
    report.table(vi_policy_table);
    report.text("trace.txt", trace);
    report.text("chapter_trace.txt", CHAPTER_TRACE.to_string());
    report.text("comparison.md", comparison);
    report.text("exact.md", exact_markdown(&exact_rows_md));

    report.figure(
        "pi_initial",
        "The initial policy (all up) with V = 0, before the first evaluation.",
        grid_figure(
            &world,
            &initial,
            &vec![0.0; n],
            "Initial policy (all up), V = 0",
        )?,
    );
    for (i, st) in steps.iter().enumerate() {
        report.figure(
            &format!("pi_iteration_{i}"),
            &format!("Policy iteration step {i}: V after evaluation, policy after improvement."),
            grid_figure(
                &world,
                &st.policy,
                &st.values,
                &format!("Policy iteration, step {i}"),
            )?,
        );
    }
    report.figure(
        "value_iteration",
        "Value iteration: converged values and the greedy policy extracted from them.",
        grid_figure(
            &world,
            &vi_policy,
            &v,
            &format!("Value iteration ({} sweeps)", vi.sweeps),
        )?,
    );
    report.figure(
        "value_iteration_convergence",
        "Largest change of V in each value-iteration sweep; the loop stops at the first sweep below θ.",
        // Sweeps are counted: whole-number ticks and a marker per sweep.
        plot::line_chart_counted(
            "Value iteration: largest change per sweep",
            "sweep",
            "max |ΔV|",
            &[Series {
                name: "max |ΔV|".into(),
                points: vi_deltas,
                band: None,
            }],
        )?,
    );
    Ok(report)
}

/// The cells visited from `start` by following `policy` until a terminal cell (at most one
/// visit per cell, so a looping policy ends the walk).
fn route(world: &Gridworld, policy: &[usize], start: usize) -> Vec<usize> {
    let mut path = vec![start];
    let mut s = start;
    while !world.is_terminal(s) && path.len() <= world.n_states() {
        s = world.next_state(s, policy[s]);
        path.push(s);
    }
    path
}

/// The greedy action of every non-terminal cell under `v`, ties to the lowest action as
/// `np.argmax` breaks them; terminal cells get action 0, as the chapter's loop leaves them.
/// Action values within `TIE` of the best count as ties: the exact values of the first policies
/// tie in the top row (all −0.1), and rounding in the linear solve must not break those ties.
fn greedy_of(world: &Gridworld, v: &[f64], gamma: f64) -> Vec<usize> {
    (0..world.n_states())
        .map(|s| {
            if world.is_terminal(s) {
                return 0;
            }
            let q: Vec<f64> = (0..ACTION_NAMES.len())
                .map(|a| {
                    let next = world.next_state(s, a);
                    world.reward_into(next) + gamma * v[next]
                })
                .collect();
            let best = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            q.iter().position(|&x| x >= best - TIE).unwrap_or(0)
        })
        .collect()
}

/// Action values closer than this are equal for [`greedy_of`].
const TIE: f64 = 1e-12;

/// The values and claims of the 13.5 page, from the committed summary and tables; the grid's
/// constants are read off [`Gridworld::chapter`].
pub fn derive(s: &crate::results::Section) -> Result<crate::results::Derived> {
    use super::common::exact as exact_value;
    use crate::report::claims::{Check, Claims, Rel};
    use crate::report::values::Value;
    let world = Gridworld::chapter();
    let env = |name: &str, x: f64| Value::number(name, x, "", "the chapter's 3x3 gridworld", 0);
    let gamma = s.number("gamma")?;
    let theta = s.number("theta")?;
    let tolerance = s.number("exact.tolerance")?;
    let log10 = |x: f64| x.log10().round();
    let mut values = vec![
        Value::number("config.gamma", gamma, "", "setting", 1),
        Value::number(
            "config.theta_log10",
            log10(theta),
            "",
            "the stopping threshold θ, as a power of ten",
            0,
        ),
        Value::number(
            "config.tight_theta_log10",
            log10(CONFIG.tight_theta),
            "",
            "θ of the tight iterative evaluation, as a power of ten",
            0,
        ),
        Value::number(
            "config.tolerance_log10",
            log10(tolerance),
            "",
            "the largest disagreement the run accepts between iterative and exact evaluation, as a power of ten",
            0,
        ),
        env("env.last_cell", (world.n_states() - 1) as f64),
        env("env.goal", world.goal as f64),
        env("env.hole", world.holes[0] as f64),
        env("env.goal_reward", world.goal_reward),
        env("env.hole_reward", world.hole_reward),
        Value::number(
            "env.step_cost",
            -world.step_reward,
            "",
            "the chapter's 3x3 gridworld",
            2,
        ),
    ];

    // Policy iteration's steps: the policy after each improvement and the sweeps it took.
    let pi = s.table("policy_iteration")?;
    let n = world.n_states();
    let pi_actions = pi.f64s("action")?;
    let steps = pi_actions.len() / n;
    let step_policy = |i: usize| -> Vec<usize> {
        pi_actions[i * n..(i + 1) * n]
            .iter()
            .map(|&a| a as usize)
            .collect()
    };
    let final_policy = step_policy(steps - 1);
    let per_step_json = s.json("exact.per_step")?;
    let per_step = |key: &str| -> Result<Vec<f64>> {
        (0..steps)
            .map(|i| {
                per_step_json
                    .get(i)
                    .and_then(|row| row.get(key))
                    .and_then(serde_json::Value::as_f64)
                    .ok_or_else(|| {
                        crate::Error::format(
                            "summary of 13.5",
                            format!("exact.per_step[{i}] has no number {key}"),
                        )
                    })
            })
            .collect()
    };
    let sweeps = per_step("sweeps_theta_1e-4")?;
    let cold = per_step("sweeps_theta_1e-4_from_zero")?;
    let later_two = sweeps[1..].iter().filter(|&&k| k == 2.0).count();

    // Exact values of each evaluated policy, and whether the improvement would have chosen the
    // same actions from them.
    let ex = s.table("exact_evaluation")?;
    let exact_v = ex.f64s("value_exact")?;
    // The largest distance of each iterative evaluation from the exact one.
    let (ex4, ex12) = (ex.f64s("value_theta_1e-4")?, ex.f64s("value_theta_1e-12")?);
    let step_error = |iterative: &[f64], i: usize| {
        max_abs_diff(&iterative[i * n..(i + 1) * n], &exact_v[i * n..(i + 1) * n])
    };
    let err4: Vec<f64> = (0..steps).map(|i| step_error(&ex4, i)).collect();
    let tight_error = (0..steps).map(|i| step_error(&ex12, i)).fold(0.0, f64::max);
    let same_decisions = (0..steps)
        .filter(|&i| greedy_of(&world, &exact_v[i * n..(i + 1) * n], gamma) == step_policy(i))
        .count();
    let all_up_top = exact_v[..world.cols].to_vec();
    let geometric = world.step_reward / (1.0 - gamma);
    let bound = theta * gamma / (1.0 - gamma);
    let v_star = s.json("exact.optimal_values")?;
    let v0 = v_star
        .get(0)
        .and_then(serde_json::Value::as_f64)
        .unwrap_or(f64::NAN);
    let route0 = route(&world, &final_policy, 0);
    let route1 = route(&world, &final_policy, 1);
    let route0_return: f64 = route0
        .windows(2)
        .enumerate()
        .map(|(t, w)| gamma.powi(t as i32) * world.reward_into(w[1]))
        .sum();
    let avoids_hole = |r: &[usize]| !r.iter().any(|c| world.holes.contains(c));
    let vi_deltas: Vec<f64> = {
        let vi = s.table("value_iteration")?;
        let v = vi.f64s("value")?;
        let mut prev = vec![0.0; n];
        v.chunks(n)
            .map(|cur| {
                let d = cur
                    .iter()
                    .zip(&prev)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                prev = cur.to_vec();
                d
            })
            .collect()
    };
    let last_change = vi_deltas
        .iter()
        .rposition(|&d| d > 0.0)
        .map_or(0, |i| i + 1);
    let longest_route = (0..n)
        .filter(|&c| !world.is_terminal(c))
        .map(|c| route(&world, &final_policy, c).len() - 1)
        .max()
        .unwrap_or(0);

    values.extend([
        Value::count(
            "pi.steps",
            steps as u64,
            "steps",
            "policy-iteration steps (policy_iteration.csv)",
        ),
        Value::number(
            "pi.first_sweeps",
            sweeps[0],
            "sweeps",
            "sweeps of the first evaluation",
            0,
        ),
        Value::count(
            "pi.later_two_sweeps",
            later_two as u64,
            "steps",
            "later evaluations that take two sweeps",
        )
        .with_n(steps - 1),
        Value::number(
            "pi.later_cold_sweeps_max",
            cold[1..].iter().copied().fold(0.0, f64::max),
            "sweeps",
            "the most sweeps a later evaluation takes from V = 0",
            0,
        ),
        Value::number(
            "pi.later_cold_sweeps_min",
            cold[1..].iter().copied().fold(f64::INFINITY, f64::min),
            "sweeps",
            "the fewest sweeps a later evaluation takes from V = 0",
            0,
        ),
        exact_value("exact.v0", v0, "return", 4),
        Value::count(
            "exact.route0_moves",
            (route0.len() - 1) as u64,
            "moves",
            "moves of the optimal route from cell 0",
        ),
        exact_value("exact.all_up_top", geometric, "return", 1),
        Value::number(
            "pi.first_value_top",
            pi.f64s("value")?[0],
            "return",
            "the chapter's first evaluation of cell 0 (θ = 1e-4)",
            4,
        ),
        Value::number(
            "pi.first_error_e4",
            err4[0] * 1e4,
            "1e-4",
            "largest |V − V^π| of the first evaluation, in units of 1e-4",
            1,
        ),
        Value::number(
            "bound.error_e4",
            bound * 1e4,
            "1e-4",
            "θγ/(1 − γ), in units of 1e-4",
            0,
        ),
        Value::count(
            "pi.same_decisions",
            same_decisions as u64,
            "steps",
            "steps whose improvement picks the same actions from the exact values",
        )
        .with_n(steps),
        Value::number(
            "exact.tight_error_e12",
            tight_error * 1e12,
            "1e-12",
            "largest |V − V^π| of the tight evaluation, in units of 1e-12",
            1,
        ),
        Value::count(
            "vi.sweeps",
            s.number("value_iteration.sweeps")? as u64,
            "sweeps",
            "value-iteration sweeps until a sweep changes nothing by θ",
        ),
        Value::count(
            "vi.last_change",
            last_change as u64,
            "sweeps",
            "the last value-iteration sweep that changes a value",
        ),
        Value::count(
            "exact.longest_route",
            longest_route as u64,
            "moves",
            "moves of the longest optimal route, over the start cells",
        ),
    ]);

    // The trace the page shows, rebuilt from the table it was printed from, against the
    // chapter's: line by line, and number by number at the digits the chapter printed.
    let pi_values = pi.f64s("value")?;
    let printed_steps: Vec<dp::PolicyIterationStep> = (0..steps)
        .map(|i| dp::PolicyIterationStep {
            values: pi_values[i * n..(i + 1) * n].to_vec(),
            policy: step_policy(i),
            sweeps: sweeps[i] as usize,
            stable: i + 1 == steps,
        })
        .collect();
    let lines = trace_lines(&trace_text(&printed_steps), CHAPTER_TRACE);
    let digits = printed_numbers(&printed_steps, CHAPTER_TRACE);

    // Later evaluations: each as short as the others and shorter than from V = 0.
    let later_sweeps = sweeps[1..].iter().copied().fold(0.0, f64::max);
    let later_short = (1..steps)
        .filter(|&i| sweeps[i] == later_sweeps && sweeps[i] < cold[i])
        .count();

    // The first policy (the one the first step evaluated) and its walks from the top row.
    let ex_actions = ex.f64s("action")?;
    let first_policy: Vec<usize> = ex_actions[..n].iter().map(|&a| a as usize).collect();
    let non_terminal: Vec<usize> = (0..n).filter(|&c| !world.is_terminal(c)).collect();
    let up_cells = non_terminal
        .iter()
        .filter(|&&c| first_policy[c] == 0)
        .count();
    let top_row: Vec<usize> = (0..world.cols).collect();
    let leaves_top = top_row
        .iter()
        .filter(|&&c| {
            route(&world, &first_policy, c)
                .iter()
                .any(|x| x / world.cols != 0)
        })
        .count();
    let geometric_cells = all_up_top
        .iter()
        .filter(|&&x| (x - geometric).abs() < 1e-12)
        .count();

    let within_bound = err4.iter().filter(|&&e| e <= bound).count();

    // The optimal routes, against the grid's geometry: down the left column then along the
    // bottom row from the top-left corner, along the top row then down the right-hand column
    // from its neighbour.
    let (rows, cols) = (world.rows, world.cols);
    let left_then_bottom: Vec<usize> = (0..rows)
        .map(|r| r * cols)
        .chain((1..cols).map(|c| (rows - 1) * cols + c))
        .collect();
    let top_then_right: Vec<usize> = (1..cols)
        .chain((1..rows).map(|r| r * cols + cols - 1))
        .collect();
    let routes_clear = [&route0, &route1].iter().filter(|r| avoids_hole(r)).count();
    let others: Vec<usize> = non_terminal
        .iter()
        .copied()
        .filter(|&c| c != route0[0])
        .collect();
    let others_shorter = others
        .iter()
        .filter(|&&c| route(&world, &final_policy, c).len() < route0.len())
        .count();

    // Value iteration's last sweep against policy iteration's last step, cell by cell.
    let vi_final = s.table("value_iteration_policy")?;
    let (vi_actions, vi_values) = (vi_final.f64s("action")?, vi_final.f64s("value")?);
    let pi_last = &pi_values[(steps - 1) * n..steps * n];
    let vi_same_cells = (0..n)
        .filter(|&c| {
            vi_values[c] == pi_last[c]
                && (world.is_terminal(c) || vi_actions[c] as usize == final_policy[c])
        })
        .count();

    let route_values = |name: &str, r: &[usize]| -> Vec<Value> {
        r.iter()
            .enumerate()
            .map(|(k, &cell)| {
                Value::number(
                    &format!("{name}.cell{k}"),
                    cell as f64,
                    "",
                    "a cell of the optimal route, in order (policy_iteration.csv, last step)",
                    0,
                )
            })
            .collect()
    };
    values.extend(route_values("exact.route0", &route0));
    values.extend(route_values("exact.route1", &route1));
    values.extend([
        Value::count(
            "trace.identical_lines",
            lines.0 as u64,
            "lines",
            "lines of our trace (rebuilt from policy_iteration.csv) identical to the chapter's",
        )
        .with_n(lines.1),
        Value::count(
            "trace.agreeing_numbers",
            digits.0 as u64,
            "numbers",
            "numbers of the chapter's trace that ours agree with to their printed digits",
        )
        .with_n(digits.1),
        Value::number(
            "pi.later_sweeps",
            later_sweeps,
            "sweeps",
            "sweeps of the longest later evaluation",
            0,
        ),
        Value::count(
            "pi.first_policy_up",
            up_cells as u64,
            "cells",
            "non-terminal cells whose action is up in the first evaluated policy (exact_evaluation.csv)",
        )
        .with_n(non_terminal.len()),
        Value::count(
            "exact.geometric_cells",
            geometric_cells as u64,
            "cells",
            "top-row cells whose exact value under the first policy is the geometric sum",
        )
        .with_n(world.cols),
        Value::count(
            "pi.within_bound",
            within_bound as u64,
            "steps",
            "evaluations whose largest |V − V^π| is within θγ/(1 − γ)",
        )
        .with_n(steps),
        Value::count(
            "vi.same_cells",
            vi_same_cells as u64,
            "cells",
            "cells where value iteration ends with policy iteration's value and action",
        )
        .with_n(n),
    ]);

    let mut c = Claims::new(&values);
    let indicator = |b: bool| if b { 1.0 } else { 0.0 };
    let all_of = |k: usize, n: usize| Check::Count {
        k: k as u64,
        n: n as u64,
        at_least: n as u64,
        at_most: n as u64,
    };
    let none_of = |k: usize, n: usize| Check::Count {
        k: k as u64,
        n: n as u64,
        at_least: 0,
        at_most: 0,
    };
    c.check("later_two_sweeps", all_of(later_short, steps - 1));
    c.check("trace_identical", all_of(lines.0, lines.1));
    c.check("printed_digits", all_of(digits.0, digits.1));
    c.check(
        "route_from_0",
        Check::Compare {
            left: indicator(route0 == left_then_bottom),
            rel: Rel::Equal,
            right: 1.0,
        },
    );
    c.check(
        "v0_is_route_return",
        Check::Exact {
            value: v0,
            reference: route0_return,
            tol: 1e-12,
        },
    );
    c.check(
        "route_from_1",
        Check::Compare {
            left: indicator(route1 == top_then_right),
            rel: Rel::Equal,
            right: 1.0,
        },
    );
    c.check(
        "routes_avoid_hole",
        Check::Count {
            k: routes_clear as u64,
            n: 2,
            at_least: 2,
            at_most: 2,
        },
    );
    c.check("first_policy_up", all_of(up_cells, non_terminal.len()));
    c.check("all_up_stays_top", none_of(leaves_top, top_row.len()));
    c.check("all_up_geometric", all_of(geometric_cells, world.cols));
    c.check("first_error_within_bound", all_of(within_bound, steps));
    c.check("same_decisions", all_of(same_decisions, steps));
    // 1e-9 is the run's own acceptance (`Config::exact_tolerance`), set before it ran.
    c.check(
        "tight_agrees",
        Check::Exact {
            value: tight_error,
            reference: 0.0,
            tol: tolerance,
        },
    );
    c.check("vi_same", all_of(vi_same_cells, n));
    c.check(
        "vi_stops",
        Check::Compare {
            left: last_change as f64,
            rel: Rel::Equal,
            right: longest_route as f64,
        },
    );
    c.check("longest_from_0", all_of(others_shorter, others.len()));
    let claims = c.finish()?;
    Ok(crate::results::Derived {
        values,
        claims,
        figures: Vec::new(),
    })
}

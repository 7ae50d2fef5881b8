//! 13.4/13.5: policy iteration and value iteration on the chapter's 3x3 gridworld.
//!
//! The chapter's semantics exactly: in-place (Gauss–Seidel) evaluation sweeps, θ = 1e-4 on the
//! largest change in a sweep, the value array carried over from one policy-iteration step to the
//! next, initial policy all "up", argmax ties to the lowest action. Because all of this is
//! deterministic, our trace must equal the chapter's to every printed digit. Beyond the chapter:
//! each evaluated policy's V^π solved exactly as (I − γP_π)V = R_π, compared with iterative
//! evaluation run to θ = 1e-12, and the sweep counts of every step.

use super::common::exact as exact_value;
use crate::Result;
use crate::env::gridworld::{ACTION_NAMES, Gridworld};
use crate::mdp::{dp, exact};
use crate::pages::{methods, threshold};
use crate::report::Report;
use crate::report::claims::{Check, Rel};
use crate::report::npfmt::{float_array, int_array};
use crate::report::plot::{self, GridCell, Series};
use crate::results::Derived;
use crate::section::page::Page;
use crate::section::solve::{Solve, Solved};
use crate::section::{header, tables};
use plotters::style::RGBColor;
use serde::{Deserialize, Serialize};

/// The chapter's settings for 13.5.
///
/// Serialized whole as the summary's `config` and read back by the derivation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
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
            "policy-iteration steps until the policy stops changing",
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

/// The section: the chapter's policy iteration and value iteration, solved once.
pub struct DynamicProgramming;

impl Solve for DynamicProgramming {
    header! { "13.5": "Dynamic programming on the 3x3 gridworld"; Config, Solution }

    fn config() -> Config {
        CONFIG
    }
    fn solve(config: &Config, report: &mut Report) -> Result<Solution> {
        solve(config, report)
    }
    fn derive(data: &Solved<'_, Self>) -> Result<Derived> {
        derive(data)
    }
}

/// The tables the run writes, by name.
const PI: &str = "policy_iteration";
const EXACT: &str = "exact_evaluation";
const VI: &str = "value_iteration";
const VI_POLICY: &str = "value_iteration_policy";
/// The trace the page shows, in the chapter's print format.
const TRACE: &str = "trace.txt";

/// A row of `policy_iteration.csv`: a cell's action after a step's improvement and its value
/// after the step's evaluation.
#[derive(Serialize, Deserialize)]
struct PiRow {
    iteration: usize,
    state: usize,
    action: usize,
    value: f64,
}

/// A row of `exact_evaluation.csv`: a cell's action in the policy a step evaluated and its
/// value three ways: the chapter's evaluation, the tight one and the linear solve.
#[derive(Serialize, Deserialize)]
struct ExactRow {
    iteration: usize,
    state: usize,
    action: usize,
    #[serde(rename = "value_theta_1e-4")]
    chapter: f64,
    #[serde(rename = "value_theta_1e-12")]
    tight: f64,
    #[serde(rename = "value_exact")]
    exact: f64,
}

/// A row of `value_iteration.csv`: a cell's value after a sweep (from 1).
#[derive(Serialize, Deserialize)]
struct SweepRow {
    sweep: usize,
    state: usize,
    value: f64,
}

/// A row of `value_iteration_policy.csv`: a cell's greedy action and value at the end.
#[derive(Serialize, Deserialize)]
struct GreedyRow {
    state: usize,
    action: usize,
    value: f64,
}

/// The sweeps one policy-iteration step's policy takes to evaluate, three ways.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StepSweeps {
    /// The chapter's evaluation (θ, from the previous step's values).
    pub sweeps: usize,
    /// The tight evaluation (θ = 1e-12, from V = 0).
    pub tight_sweeps: usize,
    /// The chapter's θ from V = 0: what carrying the values over saves.
    pub cold_sweeps: usize,
}

/// The numbers of the run that no table row holds (the summary's `solution`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Solution {
    /// Per policy-iteration step, its sweeps.
    pub steps: Vec<StepSweeps>,
    /// Value iteration's sweeps until one changed nothing by θ.
    pub vi_sweeps: usize,
    /// The exact V* of policy iteration's final policy.
    pub optimal_values: Vec<f64>,
}

/// One printed iteration of a trace: the policy and the values as printed (text, so that the
/// number of printed digits is kept).
#[derive(Debug, Clone, PartialEq)]
pub struct PrintedStep {
    /// The printed policy.
    pub policy: Vec<usize>,
    /// The printed values, as the digits NumPy printed.
    pub values: Vec<String>,
}

/// The printed steps of a trace in the chapter's format: its bracketed arrays in pairs, a
/// policy and its values, every iteration's and then the final ones.
pub fn printed_steps(trace: &str) -> Vec<PrintedStep> {
    let arrays: Vec<Vec<String>> = trace
        .split('[')
        .skip(1)
        .filter_map(|rest| rest.split_once(']'))
        .map(|(body, _)| body.split_whitespace().map(str::to_string).collect())
        .collect();
    arrays
        .chunks(2)
        .map(|pair| PrintedStep {
            policy: pair[0].iter().filter_map(|a| a.parse().ok()).collect(),
            values: pair.get(1).cloned().unwrap_or_default(),
        })
        .collect()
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

/// How many of the numbers `chapter` prints (every step's policy and values, then the final
/// policy and values) `ours` agree with, an action exactly and a value to its printed digits,
/// and how many numbers it prints.
pub fn printed_numbers(ours: &[dp::PolicyIterationStep], chapter: &str) -> (usize, usize) {
    let mine: Vec<&dp::PolicyIterationStep> = ours.iter().chain(ours.last()).collect();
    let (mut agree, mut total) = (0, 0);
    for (i, p) in printed_steps(chapter).iter().enumerate() {
        total += p.policy.len() + p.values.len();
        let Some(st) = mine.get(i) else { continue };
        let actions = p.policy.iter().zip(&st.policy).filter(|(a, b)| a == b);
        let values = p.values.iter().zip(&st.values);
        agree += actions.count()
            + values
                .filter(|(pv, v)| agrees_to_printed_digits(**v, pv))
                .count();
    }
    (agree, total)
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

/// Policy iteration as the chapter runs it, each evaluated policy solved exactly and evaluated
/// tightly and from zero, and value iteration from V = 0; writes the tables, the trace and the
/// figures.
fn solve(cfg: &Config, report: &mut Report) -> Result<Solution> {
    let world = Gridworld::chapter();
    let mdp = world.to_mdp()?;
    let n = mdp.n_states();
    let initial = vec![0usize; n];
    let steps = dp::policy_iteration(&mdp, &initial, cfg.gamma, cfg.theta, 100)?;
    let (mut pi_rows, mut exact_rows, mut sweeps) = (Vec::new(), Vec::new(), Vec::new());
    let mut worst_tight: f64 = 0.0;
    for (i, st) in steps.iter().enumerate() {
        // The policy this step evaluated: the one before its improvement.
        let evaluated = if i == 0 {
            &initial
        } else {
            &steps[i - 1].policy
        };
        let exact = exact::evaluate_deterministic(&mdp, evaluated, cfg.gamma)?;
        let evaluate = |theta: f64| -> Result<(Vec<f64>, usize)> {
            let mut v = vec![0.0; n];
            let c = dp::evaluate_policy(&mdp, evaluated, &mut v, cfg.gamma, theta, 1_000_000)?;
            Ok((v, c.sweeps))
        };
        let ((tight, tight_sweeps), (_, cold_sweeps)) =
            (evaluate(cfg.tight_theta)?, evaluate(cfg.theta)?);
        for s in 0..n {
            pi_rows.push(PiRow {
                iteration: i,
                state: s,
                action: st.policy[s],
                value: st.values[s],
            });
            exact_rows.push(ExactRow {
                iteration: i,
                state: s,
                action: evaluated[s],
                chapter: st.values[s],
                tight: tight[s],
                exact: exact[s],
            });
        }
        worst_tight = worst_tight.max(max_abs_diff(&exact, &tight));
        sweeps.push(StepSweeps {
            sweeps: st.sweeps,
            tight_sweeps,
            cold_sweeps,
        });
    }
    if worst_tight > cfg.exact_tolerance {
        return Err(crate::Error::InvalidConfig {
            field: "exact_tolerance",
            reason: format!("iterative and exact evaluation differ by {worst_tight:e}"),
        });
    }

    // Value iteration (13.5.3) from V = 0 with the same θ.
    let mut v = vec![0.0; n];
    let (mut vi_rows, mut deltas, mut prev) = (Vec::new(), Vec::new(), v.clone());
    let vi = dp::value_iteration(&mdp, &mut v, cfg.gamma, cfg.theta, 10_000, |sweep, vals| {
        vi_rows.extend(vals.iter().enumerate().map(|(state, &value)| SweepRow {
            sweep,
            state,
            value,
        }));
        deltas.push((sweep as f64, max_abs_diff(&prev, vals)));
        prev.copy_from_slice(vals);
    })?;
    let vi_policy = dp::greedy_policy(&mdp, &v, cfg.gamma);
    let greedy: Vec<GreedyRow> = (0..n)
        .map(|s| GreedyRow {
            state: s,
            action: vi_policy[s],
            value: v[s],
        })
        .collect();
    let last = steps
        .last()
        .expect("policy iteration ran at least one step");
    let optimal_values = exact::evaluate_deterministic(&mdp, &last.policy, cfg.gamma)?;

    report.table(tables::write(PI, &pi_rows)?);
    report.table(tables::write(EXACT, &exact_rows)?);
    report.table(tables::write(VI, &vi_rows)?);
    report.table(tables::write(VI_POLICY, &greedy)?);
    report.text(TRACE, trace_text(&steps));
    report.text("chapter_trace.txt", CHAPTER_TRACE.to_string());
    figures(report, &world, &steps, (&vi_policy, &v, vi.sweeps), deltas)?;
    Ok(Solution {
        steps: sweeps,
        vi_sweeps: vi.sweeps,
        optimal_values,
    })
}

/// The policy grids of every step and of value iteration, and value iteration's convergence.
fn figures(
    report: &mut Report,
    world: &Gridworld,
    steps: &[dp::PolicyIterationStep],
    (vi_policy, vi_values, vi_sweeps): (&[usize], &[f64], usize),
    deltas: Vec<(f64, f64)>,
) -> Result<()> {
    let n = world.n_states();
    report.figure(
        "pi_initial",
        "The initial policy (all up) with V = 0, before the first evaluation.",
        grid_figure(
            world,
            &vec![0; n],
            &vec![0.0; n],
            "Initial policy (all up), V = 0",
        )?,
    );
    for (i, st) in steps.iter().enumerate() {
        report.figure(
            &format!("pi_iteration_{i}"),
            &format!("Policy iteration step {i}: V after evaluation, policy after improvement."),
            grid_figure(
                world,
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
            world,
            vi_policy,
            vi_values,
            &format!("Value iteration ({vi_sweeps} sweeps)"),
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
                points: deltas,
                band: None,
            }],
        )?,
    );
    Ok(())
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

/// The values and claims of the 13.5 page, from the typed tables, the solution and the trace
/// file the page shows; the grid's constants are read off [`Gridworld::chapter`].
fn derive(d: &Solved<'_, DynamicProgramming>) -> Result<Derived> {
    let world = Gridworld::chapter();
    let n = world.n_states();
    let pi: Vec<PiRow> = d.table(PI)?;
    let ex: Vec<ExactRow> = d.table(EXACT)?;
    let sweeps = |i: usize| d.solution.steps.get(i).map_or(0, |s| s.sweeps);
    let steps: Vec<dp::PolicyIterationStep> = pi
        .chunks(n)
        .enumerate()
        .map(|(i, rows)| dp::PolicyIterationStep {
            values: rows.iter().map(|r| r.value).collect(),
            policy: rows.iter().map(|r| r.action).collect(),
            sweeps: sweeps(i),
            stable: (i + 1) * n == pi.len(),
        })
        .collect();
    let evaluated: Vec<&[ExactRow]> = ex.chunks(n).collect();
    let mut page = Page::default();
    settings(&mut page, &d.config, &world);
    step_sweeps(&mut page, &d.solution.steps);
    trace(&mut page, d.text(TRACE)?, &steps);
    routes(
        &mut page,
        &world,
        &steps,
        &d.solution.optimal_values,
        d.config.gamma,
    );
    evaluations(&mut page, &world, &evaluated, &steps, &d.config);
    value_iteration(&mut page, &world, &steps, d)?;
    page.finish()
}

/// The settings and the grid's constants.
fn settings(page: &mut Page, cfg: &Config, world: &Gridworld) {
    let log10 = |x: f64| x.log10().round();
    page.number("config.gamma", cfg.gamma, "", "setting", 1);
    for (name, x, what) in [
        ("theta_log10", cfg.theta, "the stopping threshold θ"),
        (
            "tight_theta_log10",
            cfg.tight_theta,
            "θ of the tight iterative evaluation",
        ),
        (
            "tolerance_log10",
            cfg.exact_tolerance,
            "the largest disagreement the run accepts between iterative and exact evaluation",
        ),
    ] {
        let method = format!("{what}, as a power of ten");
        page.number(&format!("config.{name}"), log10(x), "", &method, 0);
    }
    let grid = "the chapter's 3x3 gridworld";
    for (name, x) in [
        ("last_cell", (world.n_states() - 1) as f64),
        ("goal", world.goal as f64),
        ("hole", world.holes[0] as f64),
        ("goal_reward", world.goal_reward),
        ("hole_reward", world.hole_reward),
    ] {
        page.number(&format!("env.{name}"), x, "", grid, 0);
    }
    page.number("env.step_cost", -world.step_reward, "", grid, 2);
}

/// The sweeps of every evaluation: the chapter's, from zero and tight.
fn step_sweeps(page: &mut Page, sweeps: &[StepSweeps]) {
    let later = sweeps.get(1..).unwrap_or_default();
    let cold = later.iter().map(|s| s.cold_sweeps);
    let longest = later.iter().map(|s| s.sweeps).max().unwrap_or(0);
    let (steps, method) = ("steps", "policy-iteration steps (policy_iteration.csv)");
    page.count("pi.steps", sweeps.len(), None, steps, method);
    let first = sweeps.first().map_or(0, |s| s.sweeps);
    let two = later.iter().filter(|s| s.sweeps == 2).count();
    let method = "later evaluations that take two sweeps";
    let (most, fewest) = (cold.clone().max().unwrap_or(0), cold.min().unwrap_or(0));
    for (name, k, method) in [
        ("first_sweeps", first, "sweeps of the first evaluation"),
        ("later_two_sweeps", two, method),
        (
            "later_cold_sweeps_max",
            most,
            "the most sweeps a later evaluation takes from V = 0",
        ),
        (
            "later_cold_sweeps_min",
            fewest,
            "the fewest sweeps a later evaluation takes from V = 0",
        ),
        (
            "later_sweeps",
            longest,
            "sweeps of the longest later evaluation",
        ),
    ] {
        let (n, unit) = if name == "later_two_sweeps" {
            (Some(later.len()), steps)
        } else {
            (None, "sweeps")
        };
        page.count(&format!("pi.{name}"), k, n, unit, method);
    }
    // Each later evaluation as short as the longest of them and shorter than from V = 0.
    let short = later
        .iter()
        .filter(|s| s.sweeps == longest && s.sweeps < s.cold_sweeps)
        .count();
    page.all("later_two_sweeps", short, later.len());
    for (i, s) in sweeps.iter().enumerate() {
        let method = format!("step {i}'s number, from 0");
        page.count(&format!("step{i}.index"), i, None, "", &method);
        let method = |how: &str| format!("sweeps of step {i}'s evaluation{how}");
        let name = |what: &str| format!("step{i}.{what}");
        page.count(
            &name("sweeps"),
            s.sweeps,
            None,
            "sweeps",
            &method(", θ = 1e-4"),
        );
        let tight = method(" from V = 0, θ = 1e-12");
        page.count(
            &name("tight_sweeps"),
            s.tight_sweeps,
            None,
            "sweeps",
            &tight,
        );
    }
}

/// The decimals `printed` shows (`0.89`: 2; `0.`: 0).
fn printed_decimals(printed: &str) -> u8 {
    printed.split_once('.').map_or(0, |(_, f)| f.len() as u8)
}

/// The fewest decimals that show `x` exactly as the tables write it (shortest round trip).
fn shortest_decimals(x: f64) -> u8 {
    (0..17u8)
        .find(|&d| format!("{x:.*}", d as usize).parse::<f64>() == Ok(x))
        .unwrap_or(17)
}

/// The trace the page shows against the chapter's, line by line, and our steps' numbers
/// against the ones the chapter prints, with the step-by-step table of both.
fn trace(page: &mut Page, shown: &str, steps: &[dp::PolicyIterationStep]) {
    let lines = trace_lines(shown, CHAPTER_TRACE);
    let digits = printed_numbers(steps, CHAPTER_TRACE);
    let method = "lines of the trace the page shows (trace.txt) identical to the chapter's";
    let (name, n) = ("trace.identical_lines", Some(lines.1));
    page.count(name, lines.0, n, "lines", method);
    let method = "numbers of the chapter's trace that ours agree with to their printed digits";
    let (name, n) = ("trace.agreeing_numbers", Some(digits.1));
    page.count(name, digits.0, n, "numbers", method);
    page.all("trace_identical", lines.0, lines.1);
    page.all("printed_digits", digits.0, digits.1);
    let cells = steps.first().map_or(0, |st| st.policy.len());
    for c in 0..cells {
        let method = "the cell's number, row by row from 0";
        page.count(&format!("cell{c}.index"), c, None, "", method);
    }
    let printed = printed_steps(CHAPTER_TRACE);
    for ((i, printed), ours) in printed.iter().enumerate().zip(steps) {
        for (s, (&action, &value)) in ours.policy.iter().zip(&ours.values).enumerate() {
            let name = |what: &str| format!("step{i}.cell{s}.{what}");
            if let (Some(&a), Some(v)) = (printed.policy.get(s), printed.values.get(s)) {
                let method = "the chapter's printed action";
                page.count(&name("chapter_action"), a, None, "", method);
                let (x, digits) = (v.parse().unwrap_or(f64::NAN), printed_decimals(v));
                let method = "the chapter's printed value, to its printed digits";
                page.number(&name("chapter_value"), x, "return", method, digits);
            }
            let method = "our action after the step (policy_iteration.csv)";
            page.count(&name("action"), action, None, "", method);
            let method = "our value after the step, every digit (policy_iteration.csv)";
            let digits = shortest_decimals(value);
            page.number(&name("value"), value, "return", method, digits);
        }
    }
}

/// Moves of the longest route `policy` takes to a terminal cell, over the start cells.
fn longest_route(world: &Gridworld, policy: &[usize]) -> usize {
    (0..world.n_states())
        .filter(|&c| !world.is_terminal(c))
        .map(|c| route(world, policy, c).len() - 1)
        .max()
        .unwrap_or(0)
}

/// The optimal routes from cells 0 and 1, against the grid's geometry and against V*(0).
fn routes(
    page: &mut Page,
    world: &Gridworld,
    steps: &[dp::PolicyIterationStep],
    optimal_values: &[f64],
    gamma: f64,
) {
    let Some(last) = steps.last() else { return };
    let policy = &last.policy;
    let (route0, route1) = (route(world, policy, 0), route(world, policy, 1));
    let v0 = optimal_values.first().copied().unwrap_or(f64::NAN);
    page.values.push(exact_value("exact.v0", v0, "return", 4));
    let method = "moves of the optimal route from cell 0";
    page.count(
        "exact.route0_moves",
        route0.len() - 1,
        None,
        "moves",
        method,
    );
    let method = "moves of the longest optimal route, over the start cells";
    let longest = longest_route(world, policy);
    page.count("exact.longest_route", longest, None, "moves", method);
    let method = "a cell of the optimal route, in order (policy_iteration.csv, last step)";
    for (name, r) in [("exact.route0", &route0), ("exact.route1", &route1)] {
        for (k, &cell) in r.iter().enumerate() {
            page.number(&format!("{name}.cell{k}"), cell as f64, "", method, 0);
        }
    }
    // Down the left column then along the bottom row from the top-left corner; along the top
    // row then down the right-hand column from its neighbour.
    let (rows, cols) = (world.rows, world.cols);
    let left_then_bottom: Vec<usize> = (0..rows)
        .map(|r| r * cols)
        .chain((1..cols).map(|c| (rows - 1) * cols + c))
        .collect();
    let top_then_right: Vec<usize> = (1..cols)
        .chain((1..rows).map(|r| r * cols + cols - 1))
        .collect();
    page.holds("route_from_0", route0 == left_then_bottom);
    let route_return: f64 = route0
        .windows(2)
        .enumerate()
        .map(|(t, w)| gamma.powi(t as i32) * world.reward_into(w[1]))
        .sum();
    let check = Check::exact(v0, route_return, 1e-12);
    page.check("v0_is_route_return", check);
    page.holds("route_from_1", route1 == top_then_right);
    let clear = [&route0, &route1]
        .iter()
        .filter(|r| !r.iter().any(|c| world.holes.contains(c)))
        .count();
    page.all("routes_avoid_hole", clear, 2);
}

/// Every evaluated policy's values, the chapter's and the tight ones, against its exact ones.
fn evaluations(
    page: &mut Page,
    world: &Gridworld,
    evaluated: &[&[ExactRow]],
    steps: &[dp::PolicyIterationStep],
    cfg: &Config,
) {
    let Some(first) = evaluated.first() else {
        return;
    };
    let col = |rows: &[ExactRow], f: fn(&ExactRow) -> f64| rows.iter().map(f).collect::<Vec<_>>();
    let error = |rows: &&[ExactRow], f: fn(&ExactRow) -> f64| {
        max_abs_diff(&col(rows, f), &col(rows, |r| r.exact))
    };
    let err4: Vec<f64> = evaluated.iter().map(|r| error(r, |r| r.chapter)).collect();
    let err12: Vec<f64> = evaluated.iter().map(|r| error(r, |r| r.tight)).collect();
    let tight_error = err12.iter().copied().fold(0.0, f64::max);
    let same = evaluated
        .iter()
        .zip(steps)
        .filter(|(rows, st)| greedy_of(world, &col(rows, |r| r.exact), cfg.gamma) == st.policy)
        .count();
    let geometric = world.step_reward / (1.0 - cfg.gamma);
    let bound = cfg.theta * cfg.gamma / (1.0 - cfg.gamma);
    let within = err4.iter().filter(|&&e| e <= bound).count();
    // The first policy, the one the first step evaluated, and its walks from the top row.
    let first_policy: Vec<usize> = first.iter().map(|r| r.action).collect();
    let non_terminal = (0..world.n_states()).filter(|&c| !world.is_terminal(c));
    let up = non_terminal
        .clone()
        .filter(|&c| first_policy[c] == 0)
        .count();
    let leaves_top = (0..world.cols)
        .filter(|&c| {
            route(world, &first_policy, c)
                .iter()
                .any(|x| x / world.cols != 0)
        })
        .count();
    let geometric_cells = first[..world.cols]
        .iter()
        .filter(|r| (r.exact - geometric).abs() < 1e-12)
        .count();
    let n_steps = steps.len();
    page.values
        .push(exact_value("exact.all_up_top", geometric, "return", 1));
    let first_value = steps.first().map_or(f64::NAN, |st| st.values[0]);
    let e4 = |x: f64| x * 1e4;
    for (name, x, unit, method, digits) in [
        (
            "pi.first_value_top",
            first_value,
            "return",
            "the chapter's first evaluation of cell 0 (θ = 1e-4)",
            4,
        ),
        (
            "pi.first_error_e4",
            e4(err4[0]),
            "1e-4",
            "largest |V − V^π| of the first evaluation, in units of 1e-4",
            1,
        ),
        (
            "bound.error_e4",
            e4(bound),
            "1e-4",
            "θγ/(1 − γ), in units of 1e-4",
            0,
        ),
        (
            "exact.tight_error_e12",
            tight_error * 1e12,
            "1e-12",
            "largest |V − V^π| of the tight evaluation, in units of 1e-12",
            1,
        ),
    ] {
        page.number(name, x, unit, method, digits);
    }
    let n_cells = non_terminal.clone().count();
    for (name, k, n, unit, method) in [
        (
            "pi.same_decisions",
            same,
            n_steps,
            "steps",
            "steps whose improvement picks the same actions from the exact values",
        ),
        (
            "pi.first_policy_up",
            up,
            n_cells,
            "cells",
            "non-terminal cells whose action is up in the first evaluated policy (exact_evaluation.csv)",
        ),
        (
            "exact.geometric_cells",
            geometric_cells,
            world.cols,
            "cells",
            "top-row cells whose exact value under the first policy is the geometric sum",
        ),
        (
            "pi.within_bound",
            within,
            n_steps,
            "steps",
            "evaluations whose largest |V − V^π| is within θγ/(1 − γ)",
        ),
    ] {
        page.count(name, k, Some(n), unit, method);
    }
    for (i, (e4, e12)) in err4.iter().zip(&err12).enumerate() {
        let method = |how: &str| format!("largest |V − V^π| of step {i}'s evaluation, {how}");
        let (name, how) = (format!("step{i}.error_e4"), "θ = 1e-4, in units of 1e-4");
        page.number(&name, e4 * 1e4, "1e-4", &method(how), 3);
        let (name, how) = (
            format!("step{i}.tight_error_e12"),
            "θ = 1e-12, in units of 1e-12",
        );
        page.number(&name, e12 * 1e12, "1e-12", &method(how), 3);
    }
    page.all("first_policy_up", up, non_terminal.count());
    page.check("all_up_stays_top", Check::none(leaves_top, world.cols));
    page.all("all_up_geometric", geometric_cells, world.cols);
    page.all("first_error_within_bound", within, n_steps);
    page.all("same_decisions", same, n_steps);
    // The tolerance is the run's own acceptance (`Config::exact_tolerance`), set before it ran.
    let check = Check::exact(tight_error, 0.0, cfg.exact_tolerance);
    page.check("tight_agrees", check);
}

/// Value iteration's sweeps and final values and actions, against policy iteration's.
fn value_iteration(
    page: &mut Page,
    world: &Gridworld,
    steps: &[dp::PolicyIterationStep],
    d: &Solved<'_, DynamicProgramming>,
) -> Result<()> {
    let n = world.n_states();
    let (sweeps, greedy): (Vec<SweepRow>, Vec<GreedyRow>) = (d.table(VI)?, d.table(VI_POLICY)?);
    let mut prev = vec![0.0; n];
    let deltas: Vec<f64> = sweeps
        .chunks(n)
        .map(|rows| {
            let cur: Vec<f64> = rows.iter().map(|r| r.value).collect();
            let delta = max_abs_diff(&cur, &prev);
            prev = cur;
            delta
        })
        .collect();
    let last_change = deltas.iter().rposition(|&x| x > 0.0).map_or(0, |i| i + 1);
    let Some(last) = steps.last() else {
        return Ok(());
    };
    let same = greedy
        .iter()
        .enumerate()
        .filter(|&(c, g)| {
            last.values.get(c) == Some(&g.value)
                && (world.is_terminal(c) || last.policy.get(c) == Some(&g.action))
        })
        .count();
    let method = "value-iteration sweeps until a sweep changes nothing by θ";
    page.count("vi.sweeps", d.solution.vi_sweeps, None, "sweeps", method);
    let method = "the last value-iteration sweep that changes a value";
    page.count("vi.last_change", last_change, None, "sweeps", method);
    let method = "cells where value iteration ends with policy iteration's value and action";
    page.count("vi.same_cells", same, Some(n), "cells", method);
    page.all("vi_same", same, n);
    let check = Check::compare(
        last_change as f64,
        Rel::Equal,
        longest_route(world, &last.policy) as f64,
    );
    page.check("vi_stops", check);
    // The longest route is the one from cell 0: every other start is closer to the goal.
    let from0 = route(world, &last.policy, 0).len();
    let others: Vec<usize> = (1..n).filter(|&c| !world.is_terminal(c)).collect();
    let shorter = others
        .iter()
        .filter(|&&c| route(world, &last.policy, c).len() < from0)
        .count();
    page.all("longest_from_0", shorter, others.len());
    Ok(())
}

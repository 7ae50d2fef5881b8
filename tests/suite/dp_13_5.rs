//! 13.5: the chapter's printed policy-iteration trace, number by number, and the exact checks.

use rlbook::env::gridworld::Gridworld;
use rlbook::mdp::{dp, exact};
use rlbook::report::Cell;
use rlbook::reproductions::{Ctx, find, s13_05_dynamic_programming as s13_5};
use rlbook::results::Section;

/// 13.5's run at the chapter's settings, with its values and claims.
fn run() -> rlbook::report::Report {
    find("13.5")
        .unwrap()
        .run_and_derive(&Ctx::default())
        .unwrap()
}

/// The chapter's printed policies and values (TARGETS.md, 13.4/13.5), typed in independently of
/// the reproduction's own copy of the trace.
const PRINTED: [([usize; 9], [&str; 9]); 5] = [
    (
        [0, 0, 0, 0, 0, 1, 0, 3, 0],
        [
            "-0.0991272",
            "-0.0991272",
            "-0.0991272",
            "-0.09921448",
            "0.",
            "-0.09921448",
            "-0.09929303",
            "-1.",
            "0.",
        ],
    ),
    (
        [0, 0, 1, 0, 0, 1, 3, 3, 0],
        [
            "-0.09929303",
            "-0.09929303",
            "-0.09929303",
            "-0.09936373",
            "0.",
            "1.",
            "-0.09942736",
            "1.",
            "0.",
        ],
    ),
    (
        [0, 3, 1, 1, 0, 1, 3, 3, 0],
        [
            "-0.09942736",
            "-0.09942736",
            "0.89",
            "-0.09948462",
            "0.",
            "1.",
            "0.89",
            "1.",
            "0.",
        ],
    ),
    (
        [1, 3, 1, 1, 0, 1, 3, 3, 0],
        [
            "-0.09953616",
            "0.791",
            "0.89",
            "0.791",
            "0.",
            "1.",
            "0.89",
            "1.",
            "0.",
        ],
    ),
    (
        [1, 3, 1, 1, 0, 1, 3, 3, 0],
        [
            "0.7019", "0.791", "0.89", "0.791", "0.", "1.", "0.89", "1.", "0.",
        ],
    ),
];

/// NumPy prints at most 8 decimals and trims trailing zeros, so a printed `0.89` states all 8.
fn rounds_to(ours: f64, printed: &str) -> bool {
    let p: f64 = printed.parse().unwrap();
    (ours - p).abs() <= 0.5e-8
}

#[test]
fn every_printed_number_of_the_chapters_trace_matches() {
    let report = run();
    let table = report
        .tables
        .iter()
        .find(|t| t.name == "policy_iteration")
        .unwrap();
    assert_eq!(table.columns, ["iteration", "state", "action", "value"]);
    assert_eq!(
        table.rows.len(),
        PRINTED.len() * 9,
        "the loop ran as many steps as the chapter printed"
    );
    for row in &table.rows {
        let [Cell::Int(i), Cell::Int(s), Cell::Int(a), Cell::Float(v)] = row.as_slice() else {
            panic!("unexpected row {row:?}");
        };
        let (policy, values) = &PRINTED[*i as usize];
        assert_eq!(
            *a as usize, policy[*s as usize],
            "iteration {i} state {s}: action"
        );
        assert!(
            rounds_to(*v, values[*s as usize]),
            "iteration {i} state {s}: {v} vs printed {}",
            values[*s as usize]
        );
    }
    let trace = &report
        .texts
        .iter()
        .find(|(f, _)| f == "trace.txt")
        .unwrap()
        .1;
    assert_eq!(
        trace,
        s13_5::CHAPTER_TRACE,
        "the trace reads exactly as the chapter printed it"
    );
    for claim in ["trace_identical", "printed_digits"] {
        let c = report.claims.iter().find(|c| c.id == claim).unwrap();
        assert!(c.holds, "{claim}: {c:?}");
    }
}

#[test]
fn iterative_evaluation_agrees_with_the_exact_linear_solve() {
    let world = Gridworld::chapter();
    let mdp = world.to_mdp().unwrap();
    let mut policies: Vec<Vec<usize>> = vec![vec![0; 9]];
    policies.extend(PRINTED.iter().map(|(p, _)| p.to_vec()));
    for p in &policies {
        let exact = exact::evaluate_deterministic(&mdp, p, 0.9).unwrap();
        let mut v = vec![0.0; 9];
        dp::evaluate_policy(&mdp, p, &mut v, 0.9, 1e-12, 1_000_000).unwrap();
        for s in 0..9 {
            assert!(
                (exact[s] - v[s]).abs() <= 1e-9,
                "policy {p:?} state {s}: {} vs {}",
                exact[s],
                v[s]
            );
        }
    }
    // The all-up policy loops in the top row forever: V = −0.01 / (1 − 0.9) = −0.1 exactly,
    // which the chapter's θ = 1e-4 evaluation stops well short of (−0.0991272).
    let exact = exact::evaluate_deterministic(&mdp, &[0; 9], 0.9).unwrap();
    assert!((exact[0] + 0.1).abs() < 1e-12);
}

#[test]
fn value_iteration_reaches_the_policy_iteration_optimum() {
    let report = run();
    let s = Section::of(&report);
    let vi = s.table("value_iteration_policy").unwrap();
    let (vi_policy, vi_values) = (vi.f64s("action").unwrap(), vi.f64s("value").unwrap());
    let pi = s.table("policy_iteration").unwrap();
    let pi_values = pi.f64s("value").unwrap();
    let last = &pi_values[pi_values.len() - 9..];
    let optimal = &PRINTED[4].0;
    for s in [0, 1, 2, 3, 5, 6, 7] {
        assert_eq!(vi_policy[s] as usize, optimal[s], "state {s}");
        assert!((vi_values[s] - last[s]).abs() < 1e-4, "state {s}");
    }
}

/// The trace the page shows (results/13.5/trace.txt) is the one the claims compare: the trace
/// rebuilt from the committed policy_iteration.csv, character for character.
#[test]
fn the_trace_the_page_shows_is_the_one_the_claims_compare() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("results");
    let shown = std::fs::read_to_string(dir.join("13.5/trace.txt")).unwrap();
    let s = Section::load(&dir, "13.5").unwrap();
    // The derivation reads the same file as the page includes.
    assert_eq!(s.text("trace.txt").unwrap(), shown);
    let t = s.table("policy_iteration").unwrap();
    let (actions, values) = (t.f64s("action").unwrap(), t.f64s("value").unwrap());
    let steps: Vec<dp::PolicyIterationStep> = actions
        .chunks(9)
        .zip(values.chunks(9))
        .map(|(a, v)| dp::PolicyIterationStep {
            values: v.to_vec(),
            policy: a.iter().map(|&x| x as usize).collect(),
            sweeps: 0,
            stable: false,
        })
        .collect();
    assert_eq!(s13_5::trace_text(&steps), shown);
    assert_eq!(s13_5::trace_lines(&shown, s13_5::CHAPTER_TRACE), (11, 11));
    assert_eq!(
        s13_5::printed_numbers(&steps, s13_5::CHAPTER_TRACE),
        (108, 108)
    );
    // One line changed, one missing, one action off: each is counted.
    let changed = shown.replacen("0.7019", "0.7018", 1);
    assert_eq!(s13_5::trace_lines(&changed, s13_5::CHAPTER_TRACE).0, 10);
    let short = shown.split_inclusive('\n').take(10).collect::<String>();
    assert_eq!(s13_5::trace_lines(&short, s13_5::CHAPTER_TRACE), (10, 11));
    let mut off = steps.clone();
    off[0].policy[5] = 0;
    assert_eq!(s13_5::printed_numbers(&off, s13_5::CHAPTER_TRACE).0, 107);
}

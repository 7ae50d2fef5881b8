//! Claims of section 13.6 that could fail: the exact references (DP optima, Bellman residuals,
//! the exact values against Monte-Carlo estimates on the environments themselves) and the
//! learned policies' agreement with them, over seeds.

use rlbook::env::Env;
use rlbook::reproductions::s13_06_4_taxi_q_learning as taxi_q;
use rlbook::stats;

#[test]
fn taxi_q_star_satisfies_bellman_optimality_and_matches_simulation() {
    let cfg = taxi_q::CONFIG;
    let r = taxi_q::reference(&cfg).unwrap();
    assert!(taxi_q::bellman_residual(&r, cfg.td.gamma) < 1e-9);
    // 25 taxi cells × (4 depots + in taxi) × 4 destinations, minus the 100 delivered states.
    assert_eq!(r.reachable.iter().filter(|&&x| x).count(), 400);
    assert!(!r.reachable[0] && !r.reachable[5] && (1..5).all(|s| r.reachable[s]));
    // States 1..=3: taxi on R with the passenger there: pickup is the only optimal action.
    for s in 1..=3 {
        assert_eq!(
            (0..6).filter(|&a| r.optimal[s * 6 + a]).collect::<Vec<_>>(),
            vec![4]
        );
    }
    // Monte-Carlo return of the optimal greedy policy on the environment itself, against the
    // exact expected discounted return from the start distribution.
    let policy: Vec<usize> = (0..500)
        .map(|s| rlbook::mdp::dp::argmax(&r.q[s * 6..s * 6 + 6]))
        .collect();
    let exact = rlbook::env::Taxi::start_states()
        .iter()
        .map(|&s| r.v[s])
        .sum::<f64>()
        / 300.0;
    let mut env = rlbook::env::Taxi::new();
    let mut rng = rlbook::rng::stream(3, "test");
    let returns: Vec<f64> = (0..20_000)
        .map(|_| {
            let mut s = env.reset(&mut rng).unwrap();
            let (mut g, mut disc) = (0.0, 1.0);
            loop {
                let st = env.step(policy[s]).unwrap();
                g += disc * st.reward;
                disc *= cfg.td.gamma;
                s = st.obs;
                if st.done() {
                    assert!(
                        st.terminated,
                        "the optimal policy delivers within 200 steps"
                    );
                    return g;
                }
            }
        })
        .collect();
    let ci = stats::normal_mean_ci(&returns);
    let half = ci.high - ci.mean;
    assert!((ci.mean - exact).abs() < 2.0 * half, "{ci:?} vs {exact}");
}

#[test]
fn taxi_faithful_learning_lands_where_the_chapter_rerun_did() {
    let cfg = taxi_q::CONFIG;
    let r = taxi_q::reference(&cfg).unwrap();
    let mut last = Vec::new();
    for seed in 0..8 {
        let run = taxi_q::train(&cfg, taxi_q::Variant::Faithful, seed).unwrap();
        last.push(stats::mean(&run.returns[900..]));
        let ag = taxi_q::agreement(&run.q, &r);
        assert!((0.5..0.95).contains(&ag), "seed {seed}: agreement {ag}");
        assert_eq!(&run.q.greedy_policy()[1..4], &[4, 4, 4]);
        assert!(run.q.untouched(0) && run.q.untouched(5));
        // Ignoring truncation, some early episodes run far past the 200-step limit.
        assert!(run.steps.iter().any(|&k| k > 200));
    }
    // Far below the chapter's "~8-10": ε = 0.1 exploration alone caps the mean near +2.4.
    let m = stats::mean(&last);
    assert!((-8.0..0.0).contains(&m), "{m}");
    let corrected = taxi_q::train(&cfg, taxi_q::Variant::Corrected, 0).unwrap();
    assert!(corrected.steps.iter().all(|&k| k <= 200));
}

mod cliff {
    use rlbook::env::cliff_walking::START;
    use rlbook::reproductions::s13_06_3_cliff_sarsa as cliff;

    #[test]
    fn exact_references_of_the_cliff() {
        let cfg = cliff::CONFIG;
        let r = cliff::reference(&cfg).unwrap();
        assert_eq!(r.v_opt[START], -13.0);
        let (path, ret, ok) = cliff::policy_path(&r.opt_policy);
        assert!(ok && ret == -13.0 && cliff::top_row(&path) == 2);
        // The best ε-soft policy is worth more under exploration than the optimal one, and is
        // at most the optimum's value.
        assert!(r.v_soft[START] > r.v_opt_soft[START] && r.v_soft[START] < -13.0);
        let (soft, soft_ret, ok) = cliff::policy_path(&r.soft_policy);
        assert!(ok && soft_ret <= -13.0);
        assert!(
            cliff::top_row(&soft) < 2,
            "the ε-soft optimum keeps away from the edge"
        );
    }

    #[test]
    fn sarsa_keeps_away_from_the_cliff_and_q_learning_walks_its_edge() {
        let cfg = cliff::CONFIG;
        let (mut sarsa_safe, mut q_edge) = (0, 0);
        let (mut sarsa_online, mut q_online) = (0.0, 0.0);
        for seed in 0..10 {
            let s = cliff::train(&cfg, cliff::Algo::Sarsa, seed).unwrap();
            let q = cliff::train(&cfg, cliff::Algo::QLearning, seed).unwrap();
            let ps = rlbook::tabular::control::greedy_path(
                &s.q,
                START,
                rlbook::env::cliff_walking::transition,
                100,
            );
            let pq = rlbook::tabular::control::greedy_path(
                &q.q,
                START,
                rlbook::env::cliff_walking::transition,
                100,
            );
            sarsa_safe += usize::from(ps.2 && cliff::top_row(&ps.0) < 2);
            q_edge += usize::from(pq.2 && cliff::top_row(&pq.0) == 2);
            sarsa_online += rlbook::stats::mean(&s.returns[400..]);
            q_online += rlbook::stats::mean(&q.returns[400..]);
        }
        assert!(sarsa_safe >= 6, "{sarsa_safe}");
        assert!(q_edge >= 9, "{q_edge}");
        // The classic result: online, SARSA earns more than Q-learning.
        assert!(
            sarsa_online > q_online + 100.0,
            "{sarsa_online} vs {q_online}"
        );
    }
}

mod blackjack {
    use rlbook::env::Env;
    use rlbook::env::blackjack::{Blackjack, BlackjackModel, BlackjackObs};
    use rlbook::reproductions::s13_06_1_blackjack_mc as bj;
    use rlbook::tabular::mc::Indexing;

    fn act(r: &bj::Reference, sum: u8, dealer: u8, ace: bool) -> usize {
        let o = BlackjackObs {
            player_sum: sum,
            dealer_showing: dealer,
            usable_ace: ace,
        };
        r.policy[BlackjackModel::index(o, false).unwrap()]
    }

    #[test]
    fn dp_optimum_is_the_known_basic_strategy_and_matches_simulation() {
        let r = bj::reference().unwrap();
        for d in 1..=10 {
            for s in 17..=21 {
                assert_eq!(act(&r, s, d, false), 0, "stick on hard {s} vs {d}");
            }
            for s in 4..=11 {
                assert_eq!(act(&r, s, d, false), 1, "hit on {s} vs {d}");
            }
            assert_eq!(act(&r, 12, d, false), usize::from(!(4..=6).contains(&d)));
            for s in 13..=16 {
                assert_eq!(act(&r, s, d, false), usize::from(!(2..=6).contains(&d)));
            }
            assert_eq!(act(&r, 18, d, true), usize::from(d == 1 || d >= 9));
            assert_eq!(act(&r, 17, d, true), 1);
            assert_eq!(act(&r, 19, d, true), 0);
        }
        // Simulate the optimal policy on the environment itself.
        let mut env = Blackjack::new();
        let mut rng = rlbook::rng::stream(11, "test");
        let n = 200_000;
        let returns: Vec<f64> = (0..n)
            .map(|_| {
                let mut o = env.reset(&mut rng).unwrap();
                loop {
                    let st = env
                        .step(act(&r, o.player_sum, o.dealer_showing, o.usable_ace))
                        .unwrap();
                    if st.done() {
                        return st.reward;
                    }
                    o = st.obs;
                }
            })
            .collect();
        let ci = rlbook::stats::normal_mean_ci(&returns);
        let half = ci.high - ci.mean;
        assert!(
            (ci.mean - r.optimal_return).abs() < 1.5 * half,
            "{ci:?} vs {}",
            r.optimal_return
        );
        assert!((-0.05..-0.035).contains(&r.optimal_return));
    }

    #[test]
    fn aliasing_costs_return_and_corrected_learning_gets_close() {
        let cfg = bj::Config {
            episodes: 100_000,
            ..bj::CONFIG
        };
        let r = bj::reference().unwrap();
        for seed in 0..3 {
            let f = bj::train(&cfg, Indexing::Faithful, seed).unwrap();
            let c = bj::train(&cfg, Indexing::Corrected, seed).unwrap();
            let value = |run: &bj::McRun| {
                let pol = bj::model_policy(&run.mc);
                bj::start_value(
                    &rlbook::mdp::exact::evaluate_deterministic(&r.model.mdp, &pol, 1.0).unwrap(),
                )
            };
            let (vf, vc) = (value(&f), value(&c));
            assert!(vc > vf + 0.03, "seed {seed}: {vc} vs {vf}");
            assert!(vc < r.optimal_return + 1e-12 && vc > r.optimal_return - 0.04);
            assert!(f.mc.low_sum_updates > 10_000 && c.mc.low_sum_updates > 10_000);
            let ag = bj::agreement(&bj::model_policy(&c.mc), &r);
            assert!((150..=200).contains(&ag), "{ag}");
        }
    }
}

mod td {
    use rlbook::reproductions::s13_06_2_td as td;

    #[test]
    fn td_beats_mc_on_the_random_walk_and_traces_help() {
        let cfg = td::Config {
            runs: 30,
            ..td::config()
        };
        let runs: Vec<_> = (0..30).map(|s| td::compare_run(&cfg, s).unwrap()).collect();
        let last = |m: usize| {
            rlbook::stats::mean(
                &runs
                    .iter()
                    .map(|r| *r[m].last().unwrap())
                    .collect::<Vec<_>>(),
            )
        };
        // Best TD(0) (α = 0.05) below the best constant-α MC after 100 episodes.
        let best_mc = (3..7).map(last).fold(f64::INFINITY, f64::min);
        assert!(last(0) < 0.6 * best_mc, "{} vs {best_mc}", last(0));
        let lam: Vec<_> = (0..30).map(|s| td::lambda_run(&cfg, s).unwrap()).collect();
        let best = |li: usize| {
            (0..cfg.lambda_alphas.len())
                .filter_map(|ai| {
                    let v: Option<Vec<f64>> = lam.iter().map(|r| r[li][ai]).collect();
                    v.map(|v| rlbook::stats::mean(&v))
                })
                .fold(f64::INFINITY, f64::min)
        };
        // An intermediate λ (0.8) beats both λ = 0 and λ = 1 at their best α.
        assert!(best(2) < best(0) && best(2) < best(7));
    }
}

//! The reproductions: one module per section of the chapter, each with the chapter's settings as
//! a config at its top and a `run` that returns a [`Report`]. [`REGISTRY`] lists them by id.

use crate::report::Report;
use crate::results::{Derived, Section};
use crate::{Error, Result};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

/// The most seeds a multi-seed experiment may be asked for with `--seeds`. It equals 13.6.2's
/// default of 1,000 runs and is below 13.9.1's 10,000 (a test in `cli` checks both).
///
/// Runs reach their section through [`crate::seeds::Grid`], which hands each over in seed order
/// as soon as its predecessors are done, and sections reduce them on arrival: a table with a row
/// per episode, update or rollout of every seed (13.7.2's and 13.8.3's curves, 13.8.2's
/// progress) is spooled to an anonymous file in the system temporary directory
/// ([`crate::report::Table::spooled`]), and per-seed curves are folded into their bands as they
/// arrive ([`crate::stats::CurveBands`], which spools them for its second pass). What stays in
/// memory per seed is the per-seed summary (`tests/memory.rs` checks it with a counting
/// allocator). What grows is disk: 13.8.3, the largest, writes [`CURVES_KB_PER_SEED_13_8_3`]
/// per seed into its spool and again into its results directory.
pub const MAX_SEEDS: usize = 1_000;

/// The size of 13.8.3's curves.csv per seed at the chapter's scale, in KB: the committed file
/// (12,160,500 bytes) over its 10 seeds.
pub const CURVES_KB_PER_SEED_13_8_3: f64 = 1_216.05;
/// The largest base seed. Reproductions derive their run seeds by adding the run's index (and,
/// for some, a fixed offset below 2^32) to the base; keeping the base this far from `u64::MAX`
/// means no derived seed wraps around onto the default seeds 0, 1, 2, ...
pub const MAX_BASE_SEED: u64 = u64::MAX - (1 << 32);

pub mod cli;
pub mod common;
pub mod run_config;
pub mod s13_05_dynamic_programming;
pub mod s13_06_1_blackjack_mc;
pub mod s13_06_2_td;
pub mod s13_06_3_cliff_sarsa;
pub mod s13_06_4_taxi_q_learning;
pub mod s13_07_2_dqn;
pub mod s13_08_2_ppo;
pub mod s13_08_2_reinforce;
pub mod s13_08_3_a2c;
pub mod s13_09_1_bandit;
pub mod s13_09_2_safety;
pub mod s13_09_3_shaping;

/// How much work a run does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    /// The chapter's settings: what `regenerate` writes into `results/`.
    Full,
    /// A reduced run for tests (fewer episodes or seeds), where a reproduction has one; the
    /// same code path, so it exercises everything the full run does.
    Smoke,
}

/// What a reproduction is asked to do.
#[derive(Debug, Clone, PartialEq)]
pub struct Ctx {
    /// Base seed; run `i` of a multi-seed experiment uses [`crate::rng::run_seed`]`(seed, i)`.
    pub seed: u64,
    /// Number of seeds for multi-seed experiments (`None`: the reproduction's default).
    pub seeds: Option<usize>,
    /// Full or smoke scale.
    pub scale: Scale,
    /// The results directory the report will be written under (reproductions never write).
    pub out: PathBuf,
    /// Set when the reproduction asks for its seed count, so that a caller can tell a user
    /// whose `--seeds` or `--seed` a deterministic reproduction did not use.
    pub seeds_asked: SeedsAsked,
}

/// Whether a reproduction has called [`Ctx::seed_count`] (shared by the threads of a run).
#[derive(Debug, Default)]
pub struct SeedsAsked(AtomicBool);

impl SeedsAsked {
    /// Whether [`Ctx::seed_count`] was called.
    pub fn get(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

impl Clone for SeedsAsked {
    fn clone(&self) -> Self {
        SeedsAsked(AtomicBool::new(self.get()))
    }
}

impl PartialEq for SeedsAsked {
    fn eq(&self, other: &Self) -> bool {
        self.get() == other.get()
    }
}

impl Default for Ctx {
    fn default() -> Self {
        Ctx {
            seed: 0,
            seeds: None,
            scale: Scale::Full,
            out: PathBuf::from("results"),
            seeds_asked: SeedsAsked::default(),
        }
    }
}

impl Ctx {
    /// The number of seeds to run: the caller's choice, else `default`. Zero, more than
    /// [`MAX_SEEDS`], or a base seed above [`MAX_BASE_SEED`] is an error.
    pub fn seed_count(&self, default: usize) -> Result<usize> {
        self.seeds_asked.0.store(true, Ordering::Relaxed);
        self.check_seeds()?;
        Ok(self.seeds.unwrap_or(default))
    }

    /// Fails if `seeds` or `seed` is outside its allowed range (see [`Ctx::seed_count`]).
    pub fn check_seeds(&self) -> Result<()> {
        match self.seeds {
            Some(0) => {
                return Err(Error::InvalidConfig {
                    field: "seeds",
                    reason: "at least one seed is needed".to_string(),
                });
            }
            Some(n) if n > MAX_SEEDS => {
                return Err(Error::InvalidConfig {
                    field: "seeds",
                    reason: format!("{n} is more than the {MAX_SEEDS} allowed"),
                });
            }
            _ => {}
        }
        if self.seed > MAX_BASE_SEED {
            return Err(Error::InvalidConfig {
                field: "seed",
                reason: format!(
                    "{} is above the largest base seed {MAX_BASE_SEED} (2^64 - 1 - 2^32), past which derived seeds would wrap around to 0",
                    self.seed
                ),
            });
        }
        Ok(())
    }
}

/// One entry of the registry.
#[derive(Debug, Clone, Copy)]
pub struct Reproduction {
    /// The chapter's section number, e.g. `13.5`, with a suffix where a section holds two
    /// experiments (`13.8.2-ppo`).
    pub id: &'static str,
    /// Short title.
    pub title: &'static str,
    /// Runs the reproduction.
    pub run: fn(&Ctx) -> Result<Report>,
    /// Derives the values and claims the section's page uses from its results (the run's own
    /// report, or the committed files: the same view either way).
    pub derive: fn(&Section) -> Result<Derived>,
    /// The section's rows of the 13.10.1 method table.
    pub methods: &'static [crate::pages::methods::MethodRow],
    /// Whether a full-scale run takes under a few seconds, so tests can run it and compare it
    /// with the committed `results/` byte for byte.
    pub cheap: bool,
}

/// Every reproduction, in chapter order.
pub static REGISTRY: &[Reproduction] = &[
    Reproduction {
        id: "13.5",
        title: "Dynamic programming: policy and value iteration on the 3x3 gridworld",
        run: s13_05_dynamic_programming::run,
        derive: s13_05_dynamic_programming::derive,
        methods: s13_05_dynamic_programming::METHODS,
        cheap: true,
    },
    Reproduction {
        id: "13.6.1",
        title: "Every-visit Monte-Carlo control on Blackjack-v1, against the DP optimum",
        run: s13_06_1_blackjack_mc::run,
        derive: s13_06_1_blackjack_mc::derive,
        methods: s13_06_1_blackjack_mc::METHODS,
        cheap: false,
    },
    Reproduction {
        id: "13.6.2",
        title: "TD(0) against constant-α MC, and TD(λ) with accumulating traces, on random walks",
        run: s13_06_2_td::run,
        derive: s13_06_2_td::derive,
        methods: s13_06_2_td::METHODS,
        cheap: true,
    },
    Reproduction {
        id: "13.6.3",
        title: "SARSA and Q-learning on CliffWalking-v1, against the exact and the best ε-soft optimum",
        run: s13_06_3_cliff_sarsa::run,
        derive: s13_06_3_cliff_sarsa::derive,
        methods: s13_06_3_cliff_sarsa::METHODS,
        cheap: true,
    },
    Reproduction {
        id: "13.6.4",
        title: "Q-learning on Taxi-v3, against Q* from value iteration",
        run: s13_06_4_taxi_q_learning::run,
        derive: s13_06_4_taxi_q_learning::derive,
        methods: s13_06_4_taxi_q_learning::METHODS,
        cheap: false,
    },
    Reproduction {
        id: "13.7.2",
        title: "DQN, Double DQN and Dueling DQN on CartPole-v1 (13.7.2, 13.7.3)",
        run: s13_07_2_dqn::run,
        derive: s13_07_2_dqn::derive,
        methods: s13_07_2_dqn::METHODS,
        cheap: false,
    },
    Reproduction {
        id: "13.8.2-reinforce",
        title: "REINFORCE with a learned baseline on Pendulum-v1 (13.8.2)",
        run: s13_08_2_reinforce::run,
        derive: s13_08_2_reinforce::derive,
        methods: s13_08_2_reinforce::METHODS,
        cheap: false,
    },
    Reproduction {
        id: "13.8.2-ppo",
        title: "PPO with stable-baselines3's semantics on Pendulum-v1, configs A and B",
        run: s13_08_2_ppo::run,
        derive: s13_08_2_ppo::derive,
        methods: s13_08_2_ppo::METHODS,
        cheap: false,
    },
    Reproduction {
        id: "13.8.3",
        title: "A2C on MountainCar-v0 (13.8.3)",
        run: s13_08_3_a2c::run,
        derive: s13_08_3_a2c::derive,
        methods: s13_08_3_a2c::METHODS,
        cheap: false,
    },
    Reproduction {
        id: "13.9.1",
        title: "Exploration: ε-greedy, softmax, UCB1 and Thompson sampling on a 5-armed bandit",
        run: s13_09_1_bandit::run,
        derive: s13_09_1_bandit::derive,
        methods: s13_09_1_bandit::METHODS,
        cheap: false,
    },
    Reproduction {
        id: "13.9.2",
        title: "Safety: a model-based shield for Q-learning on CliffWalking-v1",
        run: s13_09_2_safety::run,
        derive: s13_09_2_safety::derive,
        methods: s13_09_2_safety::METHODS,
        cheap: true,
    },
    Reproduction {
        id: "13.9.3",
        title: "Reward shaping: Q-learning with and without a potential on a 5x5 gridworld",
        run: s13_09_3_shaping::run,
        derive: s13_09_3_shaping::derive,
        methods: s13_09_3_shaping::METHODS,
        cheap: true,
    },
];

/// The derivation of a section whose page quotes only its settings.
pub fn settings_only(s: &Section) -> Result<Derived> {
    Ok(Derived {
        values: s.config_values(),
        claims: Vec::new(),
        figures: Vec::new(),
    })
}

impl Reproduction {
    /// Runs the reproduction and attaches the values and claims derived from its report.
    pub fn run_and_derive(&self, ctx: &Ctx) -> Result<Report> {
        let mut report = (self.run)(ctx)?;
        let derived = (self.derive)(&Section::of(&report))?;
        report.values = derived.values;
        report.claims = derived.claims;
        report.derived_figures = derived.figures;
        Ok(report)
    }
}

/// The registry entry for `id`, or an error listing the valid ids.
pub fn find(id: &str) -> Result<&'static Reproduction> {
    REGISTRY
        .iter()
        .find(|r| r.id == id)
        .ok_or_else(|| Error::UnknownId {
            id: id.to_string(),
            valid: REGISTRY.iter().map(|r| r.id.to_string()).collect(),
        })
}

#[cfg(test)]
mod tests {
    use super::REGISTRY;

    /// The file stem a reproduction's module starts with: `s` and the id's numbers, two digits
    /// each after the chapter's (so files sort in chapter order), then any suffix:
    /// `13.8.2-ppo` is `s13_08_2_ppo`.
    fn file_prefix(id: &str) -> String {
        let (numbers, suffix) = id.split_once('-').unwrap_or((id, ""));
        let mut parts = numbers.split('.');
        let mut out = format!("s{}", parts.next().unwrap_or_default());
        for (i, p) in parts.enumerate() {
            out += &if i == 0 {
                format!("_{p:0>2}")
            } else {
                format!("_{p}")
            };
        }
        if !suffix.is_empty() {
            out += &format!("_{suffix}");
        }
        out
    }

    #[test]
    fn every_reproduction_file_is_named_after_its_id() {
        assert_eq!(file_prefix("13.8.2-ppo"), "s13_08_2_ppo");
        assert_eq!(file_prefix("13.5"), "s13_05");
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("reproductions");
        let files: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|f| f.starts_with('s') && f.ends_with(".rs"))
            .collect();
        for r in REGISTRY {
            let prefix = file_prefix(r.id);
            let named: Vec<&String> = files
                .iter()
                .filter(|f| f.starts_with(&format!("{prefix}_")) || **f == format!("{prefix}.rs"))
                .collect();
            assert_eq!(
                named.len(),
                1,
                "{}: files {named:?} for prefix {prefix}",
                r.id
            );
        }
        assert_eq!(
            files.len(),
            REGISTRY.len(),
            "a section file without a registry entry"
        );
    }
}

//! The reproductions: one module per section of the chapter, each with the chapter's settings as
//! a config at its top and a `run` that returns a [`Report`]. [`REGISTRY`] lists them by id.

use crate::Result;
use crate::results::{Derived, Section};

/// The size of 13.8.3's curves.csv per seed at the chapter's scale, in KB: the committed file
/// (12,160,500 bytes) over its 10 seeds.
pub const CURVES_KB_PER_SEED_13_8_3: f64 = 1_216.05;
pub use crate::section::baselines;
pub mod cli;
pub mod common;
pub mod ppo_sb3_page;
pub use crate::section::run_config;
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
pub use crate::section::sb3_peer;

pub use crate::section::{
    Ctx, GeneratedPage, MAX_BASE_SEED, MAX_SEEDS, Registry, Reproduction, Scale, SeedsAsked,
};

/// Every reproduction, in chapter order.
pub static REGISTRY: &[Reproduction] = &[
    Reproduction::solve::<s13_05_dynamic_programming::DynamicProgramming>(
        s13_05_dynamic_programming::METHODS,
        true,
    ),
    Reproduction::experiment::<s13_06_1_blackjack_mc::BlackjackMc>(
        s13_06_1_blackjack_mc::METHODS,
        false,
    ),
    Reproduction::experiment::<s13_06_2_td::TdMc>(s13_06_2_td::METHODS, true),
    Reproduction::experiment::<s13_06_3_cliff_sarsa::Cliff>(s13_06_3_cliff_sarsa::METHODS, true),
    Reproduction::experiment::<s13_06_4_taxi_q_learning::TaxiQ>(
        s13_06_4_taxi_q_learning::METHODS,
        false,
    ),
    Reproduction::experiment::<s13_07_2_dqn::Dqn>(s13_07_2_dqn::METHODS, false),
    Reproduction::experiment::<s13_08_2_reinforce::ReinforcePendulum>(
        s13_08_2_reinforce::METHODS,
        false,
    ),
    Reproduction::experiment::<s13_08_2_ppo::PpoPendulum>(s13_08_2_ppo::METHODS, false),
    Reproduction::experiment::<s13_08_3_a2c::A2cMountainCar>(s13_08_3_a2c::METHODS, false),
    Reproduction::experiment::<s13_09_1_bandit::Bandit>(s13_09_1_bandit::METHODS, false),
    Reproduction::experiment::<s13_09_2_safety::Safety>(s13_09_2_safety::METHODS, true),
    Reproduction::experiment::<s13_09_3_shaping::Shaping>(s13_09_3_shaping::METHODS, true),
];

/// The derivation of a section whose page quotes only its settings.
pub fn settings_only(s: &Section) -> Result<Derived> {
    Ok(Derived {
        values: s.config_values(),
        claims: Vec::new(),
        figures: Vec::new(),
    })
}

/// The registry entry for `id`, or an error listing the valid ids.
pub fn find(id: &str) -> Result<&'static Reproduction> {
    BOOK.find(id)
}

/// What the binary and the book are handed: every section, the values that are not a
/// section's (the command line's limits) and the generated pages a section adds.
pub static BOOK: Registry = Registry {
    sections: REGISTRY,
    sources: &[(cli::SOURCE, cli::values)],
    pages: &[ppo_sb3_page::PAGE],
};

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
            // A section's file is `s` and its id's digits; helpers such as `sb3_peer.rs` are not.
            .filter(|f| {
                f.ends_with(".rs")
                    && f.strip_prefix('s')
                        .is_some_and(|r| r.starts_with(|c: char| c.is_ascii_digit()))
            })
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

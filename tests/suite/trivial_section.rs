//! The smallest section of the contract, as CONTRIBUTING.md shows it: the test runs it,
//! derives its page values and claims from typed data, re-derives them from its own written
//! files, and checks that CONTRIBUTING quotes this code exactly.

/// Compact on purpose: CONTRIBUTING.md quotes it whole.
#[rustfmt::skip]
mod coin {
    // ANCHOR: coin
    use rand::RngExt;
    use rlbook::report::claims::{Check, Claims};
    use rlbook::results::Derived;
    use rlbook::section::{Data, Experiment, Scale, header, values::seed_mean};

    /// How often a coin shows heads in `flips` flips, fair against loaded.
    pub struct Coin;

    #[derive(Clone, serde::Serialize, serde::Deserialize)]
    pub struct Config { flips: usize, seeds: usize }

    #[derive(Clone, Copy, PartialEq, Debug, serde::Serialize, serde::Deserialize)]
    #[serde(rename_all = "snake_case")]
    pub enum Coins { Fair, Loaded }

    #[derive(serde::Serialize, serde::Deserialize)]
    pub struct Record { heads: f64 }

    impl Experiment for Coin {
        header! { "0.1": "Coin flips"; Config, Variant = Coins, Record }
        const VARIANTS: &'static [Coins] = &[Coins::Fair, Coins::Loaded];
        fn config(_: Scale) -> Config { Config { flips: 100, seeds: 10 } }
        fn run_seed(c: &Config, coin: Coins, seed: u64) -> rlbook::Result<(Record, ())> {
            let p = if coin == Coins::Fair { 0.5 } else { 0.7 };
            let mut rng = rlbook::rng::stream(seed, "flips");
            let heads = (0..c.flips).filter(|_| rng.random::<f64>() < p).count();
            Ok((Record { heads: heads as f64 / c.flips as f64 }, ()))
        }
        fn derive(d: &Data<'_, Self>) -> rlbook::Result<Derived> {
            let fair = d.column(Coins::Fair, |r| r.heads);
            let loaded = d.column(Coins::Loaded, |r| r.heads);
            let values = vec![seed_mean("fair.heads", &fair, "", 2),
                              seed_mean("loaded.heads", &loaded, "", 2)];
            let mut c = Claims::new(&values);
            // The page writes the sentence: {{#claim 0.1 loaded_more_heads}}…{{/claim}}.
            c.check("loaded_more_heads",
                    Check::Greater { a: loaded, b: fair, shift: 0.0, paired: false });
            let claims = c.finish()?;
            Ok(Derived { values, claims, figures: Vec::new() })
        }
    }
    // ANCHOR_END: coin
}
use coin::Coin;

#[test]
fn the_trivial_section_runs_derives_and_rereads_its_own_files() {
    let ctx = rlbook::section::Ctx::default();
    let entry = rlbook::section::Reproduction::experiment::<Coin>(&[], true);
    let report = entry.run_and_derive(&ctx).unwrap();
    assert_eq!(report.tables.len(), 1, "only per_seed.csv");
    let claim = &report.claims[0];
    assert!(claim.holds, "{claim:?}");
    // The derivation from the written files is the one from the run.
    let dir = tempfile::tempdir().unwrap();
    rlbook::report::write(&report, dir.path()).unwrap();
    let again =
        (entry.derive)(&rlbook::results::Section::load(dir.path(), "0.1").unwrap()).unwrap();
    assert_eq!(again.values, report.values);
    assert_eq!(again.claims, report.claims);
}

#[test]
fn the_base_seed_is_recorded_and_every_run_seed_follows_from_it() {
    let ctx = rlbook::section::Ctx {
        seed: 7,
        seeds: Some(3),
        ..Default::default()
    };
    let report = rlbook::section::run::<Coin>(&ctx).unwrap();
    let section = rlbook::results::Section::of(&report);
    let d = rlbook::section::Data::<Coin>::load(&section).unwrap();
    assert_eq!(d.base_seed, 7);
    assert_eq!(section.scalars["config"]["seeds"], 3);
    let seeds: Vec<u64> = d.runs.iter().map(|r| r.seed).collect();
    let expected: Vec<u64> = (0..3).map(|i| rlbook::rng::run_seed(7, i)).collect();
    assert_eq!(seeds, [expected.clone(), expected].concat());
}

#[test]
fn contributing_shows_the_trivial_section_as_it_is_tested() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let this = std::fs::read_to_string(root.join("tests/suite/trivial_section.rs")).unwrap();
    let (_, rest) = this.split_once("// ANCHOR: coin\n").unwrap();
    let (code, _) = rest.split_once("    // ANCHOR_END: coin").unwrap();
    let code: String = code
        .lines()
        .map(|l| format!("{}\n", l.strip_prefix("    ").unwrap_or(l)))
        .collect();
    let guide = std::fs::read_to_string(root.join("CONTRIBUTING.md")).unwrap();
    assert!(
        guide.contains(&code),
        "CONTRIBUTING.md's trivial section differs from this test's"
    );
    assert!(code.lines().count() <= 60, "{} lines", code.lines().count());
}

#[test]
fn a_run_listed_twice_in_the_per_seed_table_is_refused_with_its_row() {
    let report = rlbook::section::run::<Coin>(&rlbook::section::Ctx::default()).unwrap();
    let mut section = rlbook::results::Section::of(&report);
    let t = section.tables.get_mut("per_seed").unwrap();
    let first = t.rows[0].clone();
    t.rows.push(first);
    let e = (rlbook::section::derive::<Coin>)(&section)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("row 22") && e.contains("fair seed 0 is listed twice"),
        "{e}"
    );
}

/// The coin again, with its per-seed table's variant column named `algo`, as a section whose
/// committed table names it so keeps its file byte-identical.
struct AlgoCoin;

impl rlbook::section::Experiment for AlgoCoin {
    rlbook::section::header! { "0.2": "Coin flips, variant column `algo`";
    Config = coin::Config, Variant = coin::Coins, Record = coin::Record }
    const VARIANT_COLUMN: &'static str = "algo";
    fn config(scale: rlbook::section::Scale) -> coin::Config {
        <Coin as rlbook::section::Experiment>::config(scale)
    }
    fn variants(c: &coin::Config) -> Vec<coin::Coins> {
        <Coin as rlbook::section::Experiment>::variants(c)
    }
    fn run_seed(c: &coin::Config, v: coin::Coins, seed: u64) -> rlbook::Result<(coin::Record, ())> {
        <Coin as rlbook::section::Experiment>::run_seed(c, v, seed)
    }
    fn derive(_: &rlbook::section::Data<'_, Self>) -> rlbook::Result<rlbook::results::Derived> {
        Ok(rlbook::results::Derived {
            values: Vec::new(),
            claims: Vec::new(),
            figures: Vec::new(),
        })
    }
}

#[test]
fn the_variant_column_is_named_by_the_experiment_and_read_back_under_that_name() {
    let report = rlbook::section::run::<AlgoCoin>(&rlbook::section::Ctx::default()).unwrap();
    let mut section = rlbook::results::Section::of(&report);
    assert_eq!(section.tables["per_seed"].columns[..2], ["algo", "seed"]);
    let d = rlbook::section::Data::<AlgoCoin>::load(&section).unwrap();
    assert_eq!(d.runs.len(), 20);
    assert_eq!(d.runs[10].variant, coin::Coins::Loaded);
    // A table that names the column otherwise is not this experiment's.
    section.tables.get_mut("per_seed").unwrap().columns[0] = "variant".into();
    let err = rlbook::section::Data::<AlgoCoin>::load(&section)
        .err()
        .unwrap();
    assert!(err.to_string().contains("must be algo, seed"), "{err}");
}

/// The coin with its config's seed count named `runs`, as 13.6.2's and 13.9.1's configs name
/// theirs: `Experiment::SEEDS` says so, and `--seeds` replaces that field.
struct RunsCoin;

#[derive(Clone, serde::Serialize, serde::Deserialize)]
struct RunsConfig {
    flips: usize,
    runs: usize,
}

impl rlbook::section::Experiment for RunsCoin {
    rlbook::section::header! { "0.3": "Coin flips, seed count `runs`";
    Config = RunsConfig, Variant = coin::Coins, Record = coin::Record }
    const SEEDS: &'static str = "runs";
    const VARIANTS: &'static [coin::Coins] = &[coin::Coins::Fair, coin::Coins::Loaded];
    fn config(_: rlbook::section::Scale) -> RunsConfig {
        RunsConfig { flips: 10, runs: 4 }
    }
    fn run_seed(_: &RunsConfig, v: coin::Coins, seed: u64) -> rlbook::Result<(coin::Record, ())> {
        let c = <Coin as rlbook::section::Experiment>::config(rlbook::section::Scale::Full);
        <Coin as rlbook::section::Experiment>::run_seed(&c, v, seed)
    }
    fn derive(_: &rlbook::section::Data<'_, Self>) -> rlbook::Result<rlbook::results::Derived> {
        Ok(rlbook::results::Derived::default())
    }
}

#[test]
fn the_seed_count_is_the_field_the_experiment_names_and_seeds_replaces_it() {
    use rlbook::section::{Ctx, recorded_seed_count, run, seed_count};
    assert_eq!(
        seed_count::<RunsCoin>(&RunsConfig { flips: 1, runs: 7 }).unwrap(),
        7
    );
    let report = run::<RunsCoin>(&Ctx::default()).unwrap();
    let section = rlbook::results::Section::of(&report);
    assert_eq!(section.tables["per_seed"].rows.len(), 2 * 4);
    let asked = Ctx {
        seeds: Some(3),
        ..Default::default()
    };
    let report = run::<RunsCoin>(&asked).unwrap();
    let section = rlbook::results::Section::of(&report);
    assert_eq!(section.scalars["config"]["runs"], 3);
    assert_eq!(section.tables["per_seed"].rows.len(), 2 * 3);
    assert_eq!(
        recorded_seed_count::<RunsCoin>(&section.scalars["config"]).unwrap(),
        3
    );
}

/// The coin again, its `SEEDS` naming a field its config does not have.
struct MisnamedCoin;

impl rlbook::section::Experiment for MisnamedCoin {
    rlbook::section::header! { "0.4": "Coin flips, seed count misnamed";
    Config = RunsConfig, Variant = coin::Coins, Record = coin::Record }
    const SEEDS: &'static str = "seed";
    fn config(scale: rlbook::section::Scale) -> RunsConfig {
        <RunsCoin as rlbook::section::Experiment>::config(scale)
    }
    fn run_seed(c: &RunsConfig, v: coin::Coins, seed: u64) -> rlbook::Result<(coin::Record, ())> {
        <RunsCoin as rlbook::section::Experiment>::run_seed(c, v, seed)
    }
    fn derive(_: &rlbook::section::Data<'_, Self>) -> rlbook::Result<rlbook::results::Derived> {
        Ok(rlbook::results::Derived::default())
    }
}

#[test]
fn a_seed_count_field_the_config_lacks_is_refused_by_name() {
    let e = rlbook::section::run::<MisnamedCoin>(&rlbook::section::Ctx::default())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("config of 0.4") && e.contains("`seed`"), "{e}");
}

//! Seeds are u64 end to end: a base seed at or above 2^63 reaches every file that records
//! seeds unchanged (not as a negative i64), and the largest allowed base seed runs.

use rlbook::reproductions::{Ctx, MAX_BASE_SEED, REGISTRY, Scale};

#[test]
fn every_seed_column_holds_the_unsigned_seed() {
    let base = 1u64 << 63;
    let ctx = Ctx {
        seed: base,
        scale: Scale::Smoke,
        ..Ctx::default()
    };
    let mut checked = 0;
    for r in REGISTRY {
        let report = (r.run)(&ctx).unwrap_or_else(|e| panic!("{}: {e}", r.id));
        // The typed reader's view, which reads spooled tables back from their files too.
        let section = rlbook::results::Section::of(&report);
        for t in section.tables.values() {
            // A per-run row names its run by the seed it ran with, not by its position.
            assert!(
                !t.columns.iter().any(|c| c == "run"),
                "{}/{}: a `run` column; record the run's seed",
                r.id,
                t.name
            );
            if !t.columns.iter().any(|c| c == "seed") {
                continue;
            }
            for text in t.strs("seed").unwrap() {
                let seed: u64 = text
                    .parse()
                    .unwrap_or_else(|_| panic!("{}/{}: seed {text}", r.id, t.name));
                assert!(seed >= base, "{}/{}: seed {seed}", r.id, t.name);
                checked += 1;
            }
        }
    }
    assert!(checked > 0);
}

#[test]
fn the_largest_base_seed_runs_and_one_above_is_refused() {
    let top = Ctx {
        seed: MAX_BASE_SEED,
        scale: Scale::Smoke,
        ..Ctx::default()
    };
    // 13.9.1 adds a fixed offset to the base seed for its long-horizon runs.
    let bandit = rlbook::reproductions::find("13.9.1").unwrap();
    assert!((bandit.run)(&top).is_ok());
    let over = Ctx {
        seed: MAX_BASE_SEED + 1,
        ..top
    };
    let e = (bandit.run)(&over).unwrap_err().to_string();
    assert!(e.contains("`seed`"), "{e}");
}

#[test]
fn more_seeds_than_the_bound_are_refused_by_the_library_too() {
    let ctx = Ctx {
        seeds: Some(rlbook::reproductions::MAX_SEEDS + 1),
        ..Ctx::default()
    };
    let e = ctx.seed_count(1).unwrap_err().to_string();
    assert!(e.contains("`seeds`"), "{e}");
}

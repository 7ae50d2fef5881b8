//! Snapshot tests: every reproduction's summary at smoke scale, with floats rounded to 10
//! significant digits, against `tests/snapshots/` (reviewed by hand; see README).

use rlbook::reproductions::{Ctx, REGISTRY, Scale};

#[test]
fn every_reproduction_summary_matches_its_snapshot() {
    for r in REGISTRY {
        let ctx = Ctx {
            scale: Scale::Smoke,
            ..Ctx::default()
        };
        // With values and claims, as `rlbook run` makes them: a derivation must not fail on a
        // shorter run than the committed one.
        let report = r
            .run_and_derive(&ctx)
            .unwrap_or_else(|e| panic!("{}: {e}", r.id));
        // Pages quote settings as `config.*` values, so every summary records the settings it
        // ran with.
        let summary = serde_json::to_value(report.summary()).unwrap();
        let config = summary["scalars"]["config"].as_object();
        assert!(
            config.is_some_and(|c| !c.is_empty()),
            "{}: summary.json has no non-empty `config` object",
            r.id
        );
        insta::with_settings!({snapshot_path => "../snapshots", prepend_module_to_snapshot => false, omit_expression => true}, {
            insta::assert_json_snapshot!(format!("summary-{}", r.id), report.snapshot_view(rlbook::report::SNAPSHOT_DIGITS));
        });
    }
}

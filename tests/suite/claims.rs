//! Values and claims: the committed values.json and claims.json of every reproduction are what
//! its derivation gives from the committed results, every committed claim holds, no page types a
//! result into its prose, and plain mdbook (running `rlbook preprocess` as a command) builds the
//! same HTML as `rlbook book`.

use rlbook::book::prose::typed_numbers;
use rlbook::reproductions::REGISTRY;
use rlbook::results::{self, Section};
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn committed_values_and_claims_are_derived_from_the_committed_results() {
    let res = root().join("results");
    for r in REGISTRY {
        let section = Section::load(&res, r.id).unwrap();
        let derived = (r.derive)(&section).unwrap_or_else(|e| panic!("{}: {e}", r.id));
        let values = results::load_values(&res, r.id).unwrap();
        let claims = results::load_claims(&res, r.id).unwrap();
        // Compared as JSON: a value a run could not compute is NaN, which equals nothing.
        let json = |v: &Vec<rlbook::report::values::Value>| serde_json::to_value(v).unwrap();
        assert_eq!(
            json(&derived.values),
            json(&values),
            "{}: values.json is stale; run `cargo run --release -- claims {}`",
            r.id,
            r.id
        );
        assert_eq!(
            derived.claims, claims,
            "{}: claims.json is stale; run `cargo run --release -- claims {}`",
            r.id, r.id
        );
        for f in &derived.figures {
            let path = res.join(r.id).join(format!("{}.svg", f.name));
            let committed = std::fs::read_to_string(&path).unwrap_or_default();
            assert!(
                committed == f.svg,
                "{}: {} is stale; run `cargo run --release -- claims {}`",
                r.id,
                path.display(),
                r.id
            );
        }
    }
}

#[test]
fn every_committed_claim_holds() {
    let res = root().join("results");
    let mut failing = Vec::new();
    for r in REGISTRY {
        for c in results::load_claims(&res, r.id).unwrap() {
            if !c.holds {
                failing.push(format!("{} {}: {} ({})", r.id, c.id, c.text, c.test));
            }
        }
    }
    assert!(
        failing.is_empty(),
        "claims that do not hold:\n{}",
        failing.join("\n")
    );
}

/// Pages whose prose still types numbers; each is converted to tags in turn. A page leaves
/// this list as soon as it is clean (the test below fails if a listed page is clean).
const NOT_YET_TAGGED: &[&str] = &[];

fn pages() -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = std::fs::read_dir(root().join("book/src"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .filter(|p| p.file_name().is_some_and(|f| f != "SUMMARY.md"))
        .collect();
    out.sort();
    out
}

#[test]
fn no_page_types_a_result_into_its_prose() {
    let mut problems = Vec::new();
    for page in pages() {
        let name = page.file_name().unwrap().to_string_lossy().to_string();
        let text = std::fs::read_to_string(&page).unwrap();
        let typed = typed_numbers(&text);
        let pending = NOT_YET_TAGGED.contains(&name.as_str());
        if pending && typed.is_empty() {
            problems.push(format!("{name} is clean: remove it from NOT_YET_TAGGED"));
        }
        if !pending {
            for t in typed {
                problems.push(format!(
                    "{name}:{}: {} typed in prose (use a {{{{#value}}}} or {{{{#claim}}}} tag): {}",
                    t.line, t.number, t.context
                ));
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// Pages whose math still types settings: the test fails once a listed page is clean.
const SETTINGS_NOT_YET_TAGGED: &[&str] = &[];

/// Numbers in the reproduction pages' math that the settings check reads as settings but that
/// are none of a run's: (page, the formula's number as the check reports it, why).
const NOT_SETTINGS: &[(&str, &str, &str)] = &[
    (
        "13.5.md",
        "10^{-4}",
        "a unit: the table quotes errors in units of 10^-4",
    ),
    (
        "13.5.md",
        "10^{-12}",
        "a unit: the table quotes errors in units of 10^-12",
    ),
    (
        "13.6.2.md",
        r"\gamma = 1",
        "the random walks' TD and MC updates are undiscounted by construction (src/tabular/td.rs \
         has no discount)",
    ),
    (
        "13.7.2.md",
        r"3 \times 10^{-7}",
        "a tolerance of tests/suite/nn_gradcheck.rs, not of the section",
    ),
    (
        "13.7.2.md",
        r"5 \times 10^{-7}",
        "a tolerance of the PyTorch comparison in tests/suite/nn_torch.rs, not of the section",
    ),
    (
        "13.8.2-reinforce.md",
        "10^{-5}",
        "the order of a measured rounding residual, not a setting",
    ),
];

#[test]
fn no_page_types_a_setting_into_its_math() {
    let mut problems = Vec::new();
    let mut allowed_seen = vec![false; NOT_SETTINGS.len()];
    for page in pages() {
        let name = page.file_name().unwrap().to_string_lossy().to_string();
        // The chapter's theory pages write symbols, not a run's settings.
        let is_section = REGISTRY
            .iter()
            .any(|r| page_of(r.id).as_deref() == Some(&name));
        if !is_section {
            continue;
        }
        let text = std::fs::read_to_string(&page).unwrap();
        let mut typed = rlbook::book::prose::typed_settings(&text);
        typed.retain(|t| {
            let known = NOT_SETTINGS
                .iter()
                .position(|(p, n, _)| *p == name && *n == t.number);
            if let Some(k) = known {
                allowed_seen[k] = true;
            }
            known.is_none()
        });
        let pending = SETTINGS_NOT_YET_TAGGED.contains(&name.as_str());
        if pending && typed.is_empty() {
            problems.push(format!(
                "{name} is clean: remove it from SETTINGS_NOT_YET_TAGGED"
            ));
        }
        if !pending {
            for t in typed {
                problems.push(format!(
                    "{name}:{}: the setting {} is typed into the math (use a {{{{#value}}}} \
                     tag; `:sci` writes a power of ten): {}",
                    t.line, t.number, t.context
                ));
            }
        }
    }
    for ((page, number, _), seen) in NOT_SETTINGS.iter().zip(allowed_seen) {
        if !seen {
            problems.push(format!(
                "{page}: {number} is no longer on the page: remove it from NOT_SETTINGS"
            ));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

fn files(dir: &Path, base: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            files(&p, base, out);
        } else if !p
            .file_name()
            .is_some_and(|f| f.to_string_lossy().starts_with(".rlbook-"))
        {
            // `rlbook book` marks its builds (`.rlbook-build`) so that a later --out may replace
            // them; the pages themselves must agree.
            out.push(p.strip_prefix(base).unwrap().to_path_buf());
        }
    }
}

#[test]
fn plain_mdbook_with_the_command_preprocessor_builds_the_same_book() {
    let tmp = tempfile::tempdir().unwrap();
    let in_process = tmp.path().join("in-process");
    let status = Command::new(env!("CARGO_BIN_EXE_rlbook"))
        .args(["book", "--dir"])
        .arg(root().join("book"))
        .arg("--out")
        .arg(&in_process)
        .current_dir(root())
        .output()
        .expect("running rlbook book");
    assert!(
        status.status.success(),
        "rlbook book failed: {}",
        String::from_utf8_lossy(&status.stderr)
    );
    // What plain `mdbook build` does: read book.toml (and the MDBOOK_ overrides of the
    // environment) and run [preprocessor.rlbook] as a command. Only the command is changed, to
    // the binary this test was built with, and it must be changed before the book is loaded:
    // mdbook-driver 0.5.4 makes its preprocessors at load time, so a command set afterwards
    // is ignored and book.toml's `cargo` command would compile and test another binary. The
    // command touches a marker first, so the test knows that its command is the one that ran.
    let marker = tmp.path().join("preprocessor-ran");
    let mut config =
        mdbook_driver::config::Config::from_disk(root().join("book/book.toml")).unwrap();
    config.update_from_env().unwrap();
    config
        .set(
            "preprocessor.rlbook.command",
            format!(
                "sh -c 'touch \"$0\" && bin=\"$1\" && shift && exec \"$bin\" preprocess \"$@\"' '{}' '{}'",
                marker.display(),
                env!("CARGO_BIN_EXE_rlbook")
            ),
        )
        .unwrap();
    let command = tmp.path().join("command");
    config.build.build_dir = command.clone();
    mdbook_driver::MDBook::load_with_config(root().join("book"), config)
        .unwrap()
        .build()
        .unwrap();
    assert!(
        marker.is_file(),
        "the book was built without running the preprocessor command this test set"
    );
    let (mut a, mut b) = (Vec::new(), Vec::new());
    files(&in_process, &in_process, &mut a);
    files(&command, &command, &mut b);
    a.sort();
    b.sort();
    assert_eq!(a, b, "the two builds hold different files");
    let mut differing = Vec::new();
    for f in &a {
        if std::fs::read(in_process.join(f)).unwrap() != std::fs::read(command.join(f)).unwrap() {
            differing.push(f.display().to_string());
        }
    }
    assert!(differing.is_empty(), "pages differ: {differing:?}");
}

/// The page of `id`: `<id>.md`, else the page of the enclosing section (`13.8.2-ppo` → `13.8.2.md` if it had no page of its own).
fn page_of(id: &str) -> Option<String> {
    let src = root().join("book/src");
    let mut candidate = id;
    loop {
        if src.join(format!("{candidate}.md")).exists() {
            return Some(format!("{candidate}.md"));
        }
        candidate = &candidate[..candidate.rfind(['.', '-'])?];
    }
}

#[test]
fn every_reproduction_has_its_page_summary_entry_snapshot_rows_and_claims() {
    let summary = std::fs::read_to_string(root().join("book/src/SUMMARY.md")).unwrap();
    let methods =
        rlbook::pages::methods::table(&root().join("results"), rlbook::reproductions::REGISTRY)
            .unwrap();
    let mut missing = Vec::new();
    for r in REGISTRY {
        match page_of(r.id) {
            None => missing.push(format!("{}: no page book/src/{}.md", r.id, r.id)),
            Some(page) => {
                if !summary.contains(&format!("]({page})")) {
                    missing.push(format!("{}: {page} is not in SUMMARY.md", r.id));
                }
            }
        }
        let snap = root().join(format!("tests/snapshots/summary-{}.snap", r.id));
        if !snap.is_file() {
            missing.push(format!("{}: no snapshot {}", r.id, snap.display()));
        }
        if !methods.contains(&format!("<a href=\"{}.html\">{}</a>", r.id, r.id)) {
            missing.push(format!("{}: no row in the 13.10.1 method table", r.id));
        }
        for f in [results::VALUES_FILE, results::CLAIMS_FILE] {
            if !root().join("results").join(r.id).join(f).is_file() {
                missing.push(format!("{}: no results/{}/{f}", r.id, r.id));
            }
        }
        // A page with no checked sentence would pass every claim test vacuously.
        match results::load_claims(&root().join("results"), r.id) {
            Ok(claims) if claims.is_empty() => missing.push(format!(
                "{}: results/{}/claims.json has no claim",
                r.id, r.id
            )),
            Ok(_) => {}
            Err(e) => missing.push(format!("{}: claims.json unreadable: {e}", r.id)),
        }
    }
    assert!(missing.is_empty(), "{}", missing.join("\n"));
}

/// Every claim's sentence with its stored claim: `(section, sentence, claim)`, the sentence
/// from the code (`text`) or from every page block that writes it (each of a pair's two).
fn claim_sentences() -> Vec<(String, String, rlbook::report::claims::Claim)> {
    let res = root().join("results");
    let mut out = Vec::new();
    let text: String = pages()
        .iter()
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect();
    for r in REGISTRY {
        for c in results::load_claims(&res, r.id).unwrap() {
            if !c.in_page() {
                out.push((r.id.to_string(), c.text.clone(), c));
                continue;
            }
            let open = format!("{{{{#claim {} {}}}}}", r.id, c.id);
            for (at, _) in text.match_indices(&open) {
                let body = &text[at + open.len()..];
                let end = body.find("{{/claim}}").expect("a closed claim block");
                for sentence in body[..end].split("{{#else}}") {
                    out.push((r.id.to_string(), sentence.to_string(), c.clone()));
                }
            }
        }
    }
    out
}

#[test]
fn every_claim_sentence_passes_the_quantifier_lint() {
    use rlbook::book::wording;
    let refused: Vec<String> = claim_sentences()
        .iter()
        .filter(|(section, _, c)| !wording::excepted(section, &c.id))
        .filter_map(|(section, sentence, c)| {
            wording::lint(sentence, c)
                .err()
                .map(|r| format!("{section} {}: {r}", c.id))
        })
        .collect();
    assert!(refused.is_empty(), "{}", refused.join("\n"));
}

#[test]
fn known_lint_exceptions_are_still_refused() {
    use rlbook::book::wording::{self, KNOWN_EXCEPTIONS};
    let sentences = claim_sentences();
    let mut stale = Vec::new();
    println!(
        "known exceptions to the quantifier lint ({}):",
        KNOWN_EXCEPTIONS.len()
    );
    for &(section, claim) in KNOWN_EXCEPTIONS {
        let refusals: Vec<String> = sentences
            .iter()
            .filter(|(s, _, c)| s == section && c.id == claim)
            .filter_map(|(_, sentence, c)| wording::lint(sentence, c).err())
            .map(|r| r.to_string())
            .collect();
        match refusals.first() {
            Some(r) => println!("  {section} {claim}: {r}"),
            None => stale.push(format!(
                "{section} {claim}: no longer refused (or gone): remove it from KNOWN_EXCEPTIONS"
            )),
        }
    }
    assert!(stale.is_empty(), "{}", stale.join("\n"));
}

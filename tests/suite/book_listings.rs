//! The code beside the math: every listing a page takes from the sources by an anchored
//! `{{#include code/<path>:<anchor>}}` resolves to a non-empty region between `// ANCHOR:` and
//! `// ANCHOR_END:` comments of that file, and is followed by a link to the file (served in the
//! built book through `book/src/code/`). Each algorithm core the pages explain has its listing.

use std::path::Path;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The lines of `text` between the anchor comments named `anchor`, without other anchors'
/// comments (as mdBook includes them); `None` if the anchor is missing or unclosed.
fn anchored(text: &str, anchor: &str) -> Option<Vec<String>> {
    let start = format!("ANCHOR: {anchor}");
    let end = format!("ANCHOR_END: {anchor}");
    let is = |l: &str, pat: &str| {
        l.trim_start().starts_with("//") && l.trim().ends_with(pat) && l.contains(pat)
    };
    let mut lines = text.lines();
    lines.by_ref().find(|l| is(l, &start))?;
    let mut out = Vec::new();
    for l in lines {
        if is(l, &end) {
            return Some(out);
        }
        if !l.contains("ANCHOR") {
            out.push(l.to_string());
        }
    }
    None
}

/// `(page, path, anchor, line after the closing fence)` of every anchored code include.
fn listings() -> Vec<(String, String, String, String)> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(root().join("book/src")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_none_or(|x| x != "md") {
            continue;
        }
        let page = p.file_name().unwrap().to_string_lossy().into_owned();
        let text = std::fs::read_to_string(&p).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        for (i, l) in lines.iter().enumerate() {
            let Some(rest) = l.trim().strip_prefix("{{#include code/") else {
                continue;
            };
            let target = rest.trim_end_matches("}}");
            let (path, anchor) = target.split_once(':').unwrap_or((target, ""));
            let after = lines
                .iter()
                .skip(i + 1)
                .find(|l| l.trim() != "```" && !l.trim().is_empty())
                .copied()
                .unwrap_or_default();
            out.push((page.clone(), path.into(), anchor.into(), after.to_string()));
        }
    }
    out.sort();
    out
}

#[test]
fn every_listing_resolves_to_a_non_empty_anchored_region_with_a_link_to_its_file() {
    let all = listings();
    assert!(all.len() >= 20, "only {} listings", all.len());
    let mut problems = Vec::new();
    for (page, path, anchor, after) in &all {
        let file = root().join("book/src/code").join(path);
        let Ok(text) = std::fs::read_to_string(&file) else {
            problems.push(format!("{page}: no file code/{path}"));
            continue;
        };
        if anchor.is_empty() {
            problems.push(format!(
                "{page}: code/{path} is included whole, not by an anchor"
            ));
            continue;
        }
        match anchored(&text, anchor) {
            None => problems.push(format!("{page}: {path} has no closed anchor {anchor:?}")),
            Some(lines) if lines.iter().all(|l| l.trim().is_empty()) => {
                problems.push(format!("{page}: {path}:{anchor} is empty"))
            }
            Some(_) => {}
        }
        if !after.contains(&format!("](code/{path})")) {
            problems.push(format!(
                "{page}: the listing {path}:{anchor} is not followed by a link to code/{path}"
            ));
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn each_algorithm_core_has_its_listing() {
    let shown: Vec<String> = listings().into_iter().map(|l| l.2).collect();
    let cores = [
        "policy_evaluation",
        "policy_improvement",
        "mc_control_episode",
        "td0",
        "td_lambda",
        "sarsa_update",
        "q_learning_update",
        "dqn_target",
        "dqn_loss",
        "reinforce_estimator",
        "gae_recursion",
        "ppo_clipped_surrogate",
        "ucb1",
        "bandit_select",
        "shield",
        "shaping_term",
    ];
    let missing: Vec<&str> = cores
        .into_iter()
        .filter(|c| !shown.iter().any(|s| s == c))
        .collect();
    assert!(missing.is_empty(), "no listing of {missing:?}");
}

#[test]
fn the_anchor_reader_takes_only_the_named_region() {
    let src = "a\n// ANCHOR: x\nb\n    // ANCHOR: y\nc\n    // ANCHOR_END: y\n// ANCHOR_END: x\n";
    assert_eq!(anchored(src, "x").unwrap(), ["b", "c"]);
    assert_eq!(anchored(src, "y").unwrap(), ["c"]);
    assert!(anchored(src, "z").is_none());
    assert!(anchored("// ANCHOR: q\nx\n", "q").is_none());
}

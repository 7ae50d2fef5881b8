//! `rlbook run <id> --set NAME=V1,V2,...`: a sweep, one run of the section per setting, each
//! into its own directory `<out>/NAME=V` under the `--out` directory.
//!
//! A `--set` whose value lists several values (split at the commas that are not inside a JSON
//! list, object or string, so `--set sizes=[1,2]` is one value) sweeps that field; several
//! sweeping `--set`s make every combination, in the order they are given, and the directory of
//! a combination names each swept field: `<out>/a=1,b=x`. A `--set` with one value applies to
//! every setting and is not part of the name.

use anyhow::{Context, Result, bail};
use rlbook::section::{Ctx, Reproduction};

/// One setting of a sweep: the directory under `--out` it is written into (none when nothing
/// is swept, so the results go into `--out` itself) and the `--set` pairs it runs with.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Setting {
    /// `NAME=V[,NAME=V...]` of the swept fields, the directory's name under `--out`.
    pub dir: Option<String>,
    /// Every field set, swept or not, in the order the flags give them.
    pub sets: Vec<(String, String)>,
}

/// The values of one `--set`'s text: split at top-level commas ([`split_values`] keeps a JSON
/// list, object or string whole).
pub fn split_values(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let (mut depth, mut in_string, mut escaped) = (0usize, false, false);
    let mut current = String::new();
    for c in text.chars() {
        if in_string {
            current.push(c);
            match c {
                _ if escaped => escaped = false,
                '\\' => escaped = true,
                '"' => in_string = false,
                _ => {}
            }
            continue;
        }
        match c {
            '"' => in_string = true,
            '[' | '{' => depth += 1,
            ']' | '}' => depth = depth.saturating_sub(1),
            ',' if depth == 0 => {
                out.push(std::mem::take(&mut current));
                continue;
            }
            _ => {}
        }
        current.push(c);
    }
    out.push(current);
    out
}

/// The settings that `sets` (the `--set` pairs, each value possibly a list) make: one without a
/// directory when no `--set` lists more than one value, else every combination of the listed
/// values. A listed value that is empty, repeated, or holds a character a directory name cannot
/// (`/`, NUL) is refused.
pub fn settings(sets: &[(String, String)]) -> Result<Vec<Setting>> {
    let split: Vec<(String, Vec<String>)> = sets
        .iter()
        .map(|(n, v)| (n.clone(), split_values(v)))
        .collect();
    if split.iter().all(|(_, vs)| vs.len() == 1) {
        return Ok(vec![Setting {
            dir: None,
            sets: sets.to_vec(),
        }]);
    }
    for (name, values) in split.iter().filter(|(_, vs)| vs.len() > 1) {
        for (i, v) in values.iter().enumerate() {
            if v.trim().is_empty() {
                bail!("--set {name}: an empty value in the list of a sweep");
            }
            if v.contains(['/', '\0']) {
                bail!(
                    "--set {name}={v}: a swept value names its results directory, and `/` cannot be in a directory's name"
                );
            }
            if values[..i].contains(v) {
                bail!("--set {name}: {v} is listed twice");
            }
        }
    }
    let mut out = vec![Setting {
        dir: None,
        sets: Vec::new(),
    }];
    for (name, values) in &split {
        let swept = values.len() > 1;
        let mut next = Vec::new();
        for s in &out {
            for v in values {
                let mut s = s.clone();
                s.sets.push((name.clone(), v.clone()));
                if swept {
                    let part = format!("{name}={v}");
                    s.dir = Some(match s.dir {
                        Some(d) => format!("{d},{part}"),
                        None => part,
                    });
                }
                next.push(s);
            }
        }
        out = next;
    }
    Ok(out)
}

/// Refuses, before anything runs or is written, settings of which one makes a config that a
/// section of `list` refuses (an unknown field, a value of the wrong type, a config its
/// section's checks reject), naming the setting: a bad value late in a sweep must not stop it
/// after the settings before it have run. `ctx` is the run's context without its `--set`s.
pub fn check_all(list: &[&Reproduction], settings: &[Setting], ctx: &Ctx) -> Result<()> {
    for setting in settings {
        let ctx = Ctx {
            sets: setting.sets.clone(),
            ..ctx.clone()
        };
        for r in list {
            // Sections off the contract take no --set (refused before this by name).
            let Some(counts) = r.seed_count else {
                continue;
            };
            let checked = (counts.check)(&ctx).with_context(|| format!("reproduction {}", r.id));
            match &setting.dir {
                Some(d) => checked.with_context(|| format!("setting {d}; nothing was run"))?,
                None => checked?,
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pairs(p: &[(&str, &str)]) -> Vec<(String, String)> {
        p.iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect()
    }

    #[test]
    fn commas_split_values_except_inside_json() {
        assert_eq!(split_values("1,2,3"), ["1", "2", "3"]);
        assert_eq!(split_values("[1,2]"), ["[1,2]"]);
        assert_eq!(split_values("[1,2],[3]"), ["[1,2]", "[3]"]);
        assert_eq!(
            split_values(r#""a,b",{"x":[1,2]}"#),
            [r#""a,b""#, r#"{"x":[1,2]}"#]
        );
        assert_eq!(split_values("0.5"), ["0.5"]);
    }

    #[test]
    fn a_sweep_is_every_combination_named_by_its_swept_fields() {
        let one = settings(&pairs(&[("episodes", "60"), ("alpha", "[1,2]")])).unwrap();
        assert_eq!(one.len(), 1);
        assert_eq!(one[0].dir, None);
        let s = settings(&pairs(&[("a", "1,2"), ("e", "60"), ("b", "x,y")])).unwrap();
        let dirs: Vec<_> = s.iter().map(|s| s.dir.clone().unwrap()).collect();
        assert_eq!(dirs, ["a=1,b=x", "a=1,b=y", "a=2,b=x", "a=2,b=y"]);
        assert_eq!(s[1].sets, pairs(&[("a", "1"), ("e", "60"), ("b", "y")]));
        for bad in ["1,1", "1,", "a/b,c"] {
            assert!(settings(&pairs(&[("a", bad)])).is_err(), "{bad}");
        }
    }
}

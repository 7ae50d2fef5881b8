//! The settings a recorded config changed, as the command line gives them: what a page's
//! "Regenerate" line adds to its command (`--set NAME=VALUE`) so that the command it shows makes
//! the results beside it, whatever settings they were run with.

use super::{Experiment, Scale};
use crate::{Error, Result};
use serde_json::Value;

/// `--set NAME=VALUE` pairs, in the order they are given.
pub type Sets = Vec<(String, String)>;

/// The top-level fields in which `recorded` (a summary's `config`) differs from `E`'s chapter
/// settings, the seed count aside (`--seeds` gives that), each as the `(NAME, VALUE)` of a
/// `--set` that [`super::with_sets`] reads back into the recorded value ([`set_text`]), in the
/// order of the config's serialized fields. A smoke-scale run's config differs in the fields
/// its scale changes, and is given back by them.
pub fn changed<E: Experiment>(recorded: &Value) -> Result<Sets> {
    let bad = |e: serde_json::Error| Error::format(format!("config of {}", E::ID), e.to_string());
    let ran: E::Config = serde_json::from_value(recorded.clone()).map_err(bad)?;
    let chapter =
        super::with_seed_count::<E>(&E::config(Scale::Full), super::seed_count::<E>(&ran)?)?;
    // Both through the typed config, so that a field the record writes in another form (a
    // float written as an integer) is compared as the value it reads back as.
    let ran = serde_json::to_value(&ran).map_err(bad)?;
    let chapter = serde_json::to_value(&chapter).map_err(bad)?;
    let (Some(ran), Some(chapter)) = (ran.as_object(), chapter.as_object()) else {
        return Err(Error::format(
            format!("config of {}", E::ID),
            "is not a struct of fields",
        ));
    };
    Ok(ran
        .iter()
        .filter(|(name, value)| chapter.get(*name) != Some(*value))
        .map(|(name, value)| (name.clone(), set_text(value)))
        .collect())
}

/// The text of `--set NAME=<text>` that gives the field the value `value`: its JSON, except a
/// string that no reading could take for anything else, which is written bare (`--set
/// name=fast`). A string that reads as JSON (`1`, `true`, `[2]`) or holds a comma (which a
/// sweep would split at) keeps its JSON quotes.
pub fn set_text(value: &Value) -> String {
    match value {
        Value::String(s)
            if !s.is_empty()
                && serde_json::from_str::<Value>(s).is_err()
                && !s.contains([',', '"', '[', ']', '{', '}'])
                && s.trim() == s =>
        {
            s.clone()
        }
        other => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::section::{Experiment, with_sets};
    use serde::{Deserialize, Serialize};

    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    struct Config {
        seeds: usize,
        alpha: f64,
        sizes: Vec<u32>,
        name: String,
        mode: String,
    }

    struct Toy;

    impl Experiment for Toy {
        const ID: &'static str = "toy";
        const TITLE: &'static str = "toy";
        type Config = Config;
        type Variant = u8;
        type Record = ();
        type Curves = ();
        type Exact = ();
        type Reduction = ();
        fn config(scale: Scale) -> Config {
            Config {
                seeds: scale.pick(10, 2),
                alpha: 0.5,
                sizes: vec![1, 2],
                name: "plain".into(),
                mode: "a".into(),
            }
        }
        fn run_seed(_: &Config, _: u8, _: u64) -> Result<((), ())> {
            Ok(((), ()))
        }
        fn derive(_: &crate::section::Data<'_, Self>) -> Result<crate::results::Derived> {
            unreachable!()
        }
    }

    #[test]
    fn the_chapter_settings_change_nothing_and_the_seed_count_is_not_a_setting() {
        let mut c = Toy::config(Scale::Full);
        assert!(
            changed::<Toy>(&serde_json::to_value(&c).unwrap())
                .unwrap()
                .is_empty()
        );
        c.seeds = 3;
        assert!(
            changed::<Toy>(&serde_json::to_value(&c).unwrap())
                .unwrap()
                .is_empty()
        );
    }

    #[test]
    fn each_changed_field_reads_back_through_set_into_the_recorded_config() {
        let chapter = Toy::config(Scale::Full);
        let cases = [
            Config {
                alpha: 0.125,
                ..chapter.clone()
            },
            Config {
                sizes: vec![3, 4, 5],
                name: "a,b".into(),
                ..chapter.clone()
            },
            Config {
                name: "true".into(),
                mode: "fast".into(),
                ..chapter.clone()
            },
            Config {
                name: "17".into(),
                mode: " spaced ".into(),
                ..chapter.clone()
            },
        ];
        for ran in cases {
            let sets = changed::<Toy>(&serde_json::to_value(&ran).unwrap()).unwrap();
            assert!(!sets.is_empty());
            assert_eq!(with_sets(&chapter, &sets).unwrap(), ran, "{sets:?}");
            for (_, text) in &sets {
                // A sweep splits a value at the commas outside JSON quotes and brackets.
                let bare = !text.starts_with(['"', '[', '{']);
                assert!(!(bare && text.contains(',')), "{text}");
            }
        }
        let smoke = Toy::config(Scale::Smoke);
        assert!(
            changed::<Toy>(&serde_json::to_value(&smoke).unwrap())
                .unwrap()
                .is_empty()
        );
        assert_eq!(set_text(&Value::String("fast".into())), "fast");
        assert_eq!(set_text(&Value::String("1".into())), "\"1\"");
    }
}

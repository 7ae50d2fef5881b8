//! The settings a run recorded (`summary.json`'s `config`) read back as the `config.*` values a
//! page quotes. A section derives its settings from this record and never from a second copy of
//! its config, so a page cannot quote a setting other than the one that was run (a smoke-scale
//! or `--seeds` run included).

use crate::report::values::Value;
use crate::results::Section;
use crate::{Error, Result};
use serde_json::Value as Json;

/// The run's recorded config, or a part of it (one entry of a list of configs).
#[derive(Debug, Clone, Copy)]
pub struct RunConfig<'a> {
    json: &'a Json,
    /// Where this part sits, for errors: `<id> config.configs.0`.
    id: &'a str,
}

impl<'a> RunConfig<'a> {
    /// The whole config the run of `s` recorded; an error if its summary has none.
    pub fn of(s: &'a Section) -> Result<Self> {
        Ok(RunConfig {
            json: s.json("config")?,
            id: &s.id,
        })
    }

    /// The JSON at `path`: dot-separated keys, where a key that is a number indexes an array
    /// (`hidden.0` is the width of the first hidden layer).
    pub fn json(&self, path: &str) -> Result<&'a Json> {
        let mut v = Some(self.json);
        for key in path.split('.') {
            v = v.and_then(|x| match (x, key.parse::<usize>()) {
                (Json::Array(a), Ok(i)) => a.get(i),
                _ => x.get(key),
            });
        }
        v.ok_or_else(|| self.missing(path, "no such setting"))
    }

    /// The part of the config at `path`, to read several settings of one sub-config.
    pub fn at(&self, path: &str) -> Result<RunConfig<'a>> {
        Ok(RunConfig {
            json: self.json(path)?,
            id: self.id,
        })
    }

    /// The entries of the list at `path`, in order (a list of strategies or of configs).
    pub fn items(&self, path: &str) -> Result<Vec<RunConfig<'a>>> {
        let list = self.json(path)?;
        let items = list
            .as_array()
            .ok_or_else(|| self.missing(path, "not a list"))?;
        Ok(items
            .iter()
            .map(|json| RunConfig { json, id: self.id })
            .collect())
    }

    /// The number at `path` (see [`RunConfig::json`]).
    pub fn number(&self, path: &str) -> Result<f64> {
        self.json(path)?
            .as_f64()
            .ok_or_else(|| self.missing(path, "not a number"))
    }

    /// The numbers of the list at `path`, in order (a grid of step sizes).
    pub fn numbers(&self, path: &str) -> Result<Vec<f64>> {
        let list = self.json(path)?;
        list.as_array()
            .ok_or_else(|| self.missing(path, "not a list"))?
            .iter()
            .map(|x| {
                x.as_f64()
                    .ok_or_else(|| self.missing(path, "not a list of numbers"))
            })
            .collect()
    }

    /// The text at `path` (see [`RunConfig::json`]), e.g. a variant's or protocol's name.
    pub fn text(&self, path: &str) -> Result<&'a str> {
        self.json(path)?
            .as_str()
            .ok_or_else(|| self.missing(path, "not a text"))
    }

    /// The setting at `path` as the value `name`, shown with as many decimals as its shortest
    /// text has (0.995 with three, 475 and 1.0 with none), like the flattened
    /// [`Section::config_values`].
    pub fn setting(&self, name: &str, path: &str) -> Result<Value> {
        let x = self.number(path)?;
        Ok(Value::number(name, x, "", "setting", decimals(x)))
    }

    fn missing(&self, path: &str, why: &str) -> Error {
        Error::format(format!("config of {}", self.id), format!("{path}: {why}"))
    }
}

/// Decimals of the shortest round-trip text of `x` (0.05 shows two, 0.8 one, 1e-5 five).
pub fn decimals(x: f64) -> u8 {
    format!("{x}").split_once('.').map_or(0, |(_, f)| f.len()) as u8
}

#[cfg(test)]
mod tests {
    use super::RunConfig;
    use crate::results::Section;
    use serde_json::json;

    fn section(config: serde_json::Value) -> Section {
        Section {
            id: "t".into(),
            scalars: [("config".to_string(), config)].into_iter().collect(),
            tables: Default::default(),
            texts: Default::default(),
        }
    }

    #[test]
    fn reads_nested_keys_and_array_indices_with_their_decimals() {
        let s = section(
            json!({"hidden": [64, 32], "learner": {"lr": 0.0003, "gamma": 1.0},
                               "configs": [{"name": "A"}]}),
        );
        let c = RunConfig::of(&s).unwrap();
        let v = c.setting("config.hidden", "hidden.1").unwrap();
        assert_eq!((v.estimate, v.digits), (32.0, 0));
        let v = c.setting("config.lr", "learner.lr").unwrap();
        assert_eq!((v.estimate, v.digits), (0.0003, 4));
        assert_eq!(c.setting("g", "learner.gamma").unwrap().digits, 0);
        assert_eq!(c.at("configs.0").unwrap().text("name").unwrap(), "A");
        let names: Vec<&str> = c
            .items("configs")
            .unwrap()
            .iter()
            .map(|x| x.text("name").unwrap())
            .collect();
        assert_eq!(names, ["A"]);
        assert_eq!(c.items("hidden").unwrap().len(), 2);
        assert!(c.items("learner").is_err());
        assert_eq!(c.numbers("hidden").unwrap(), [64.0, 32.0]);
        assert!(c.numbers("configs").is_err());
        assert!(c.numbers("learner.lr").is_err());
    }

    #[test]
    fn a_missing_or_non_numeric_setting_is_an_error_naming_it() {
        let s = section(json!({"hidden": [64], "name": "A"}));
        let c = RunConfig::of(&s).unwrap();
        for path in ["hidden.1", "width", "name", "hidden.x"] {
            let e = c.number(path).unwrap_err().to_string();
            assert!(e.contains(path), "{e}");
        }
        assert!(RunConfig::of(&section(json!(null))).is_ok());
        let none = Section {
            id: "t".into(),
            scalars: Default::default(),
            tables: Default::default(),
            texts: Default::default(),
        };
        assert!(RunConfig::of(&none).is_err());
    }
}

//! "How much experience until it works": for the method table of 13.10.1, the environment
//! steps (or, where only a mean curve over seeds is stored, the episode) at which a method's
//! learning curve first reaches a stated level, read from a section's results tables.

use crate::results::{CsvTable, Section};
use crate::{Error, Result};

/// How the x axis (environment steps so far) of a per-seed curve is read.
#[derive(Debug, Clone, Copy)]
pub enum Steps {
    /// Running sum of a column of episode lengths.
    CumSum(&'static str),
    /// Running sum of minus a column (an episode return of −1 per step is minus its length).
    NegCumSum(&'static str),
    /// A column that already counts steps (e.g. `timesteps`).
    Column(&'static str),
    /// (index column + 1) × steps per row (e.g. updates of 1,200 steps each).
    PerRow(&'static str, f64),
}

/// Where a method's learning curve is and what level counts as reached.
#[derive(Debug, Clone, Copy)]
pub enum Spec {
    /// Nothing to measure; the text says why (e.g. model-based methods take no steps).
    Text(&'static str),
    /// A curve averaged over seeds, one row per episode (column `episode`).
    MeanCurve {
        /// The table (a CSV file's stem).
        file: &'static str,
        /// Only the rows whose column (first) holds the value (second).
        filter: Option<(&'static str, &'static str)>,
        /// The column that must reach the level.
        y: &'static str,
        /// What `y` is, for the reader.
        what: &'static str,
        /// Leading rows to ignore (placeholders written before any data).
        skip: usize,
        /// The level.
        level: f64,
        /// Whether reaching means at or above the level (else at or below).
        above: bool,
    },
    /// One curve per seed (column `seed`), smoothed by a trailing mean over `window` rows.
    PerSeed {
        /// The table (a CSV file's stem).
        file: &'static str,
        /// Only the rows whose column (first) holds the value (second).
        filter: Option<(&'static str, &'static str)>,
        /// The seed column.
        seed: &'static str,
        /// How the steps so far are read.
        steps: Steps,
        /// The column whose smoothed value must reach the level.
        y: &'static str,
        /// What a smoothed `y` is, for the reader.
        what: &'static str,
        /// The trailing mean's width (rows).
        window: usize,
        /// The level.
        level: f64,
        /// Whether reaching means at or above the level (else at or below).
        above: bool,
    },
}

/// The level a learning curve must reach, and from which side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reach {
    /// At or above the level.
    AtLeast(f64),
    /// At or below the level.
    AtMost(f64),
}

impl Reach {
    /// The level and whether reaching it means at or above it.
    const fn level_above(self) -> (f64, bool) {
        match self {
            Reach::AtLeast(level) => (level, true),
            Reach::AtMost(level) => (level, false),
        }
    }
}

impl Spec {
    /// The mean curve over seeds in table `file`, column `y` (`what` it is), from its first
    /// row and over all its rows, until it reaches `reach` ([`Spec::only`] and
    /// [`Spec::skip`] narrow it).
    pub const fn mean_curve(
        file: &'static str,
        y: &'static str,
        what: &'static str,
        reach: Reach,
    ) -> Spec {
        let (level, above) = reach.level_above();
        Spec::MeanCurve {
            file,
            filter: None,
            y,
            what,
            skip: 0,
            level,
            above,
        }
    }

    /// The curves of each seed (column `seed`) in table `file`, over all its rows, with the
    /// steps so far read as `steps`, until the trailing mean of `window` rows of column `y`
    /// (`what` that mean is) reaches `reach` ([`Spec::only`] narrows it).
    pub const fn per_seed(
        file: &'static str,
        steps: Steps,
        (y, what): (&'static str, &'static str),
        window: usize,
        reach: Reach,
    ) -> Spec {
        let (level, above) = reach.level_above();
        Spec::PerSeed {
            file,
            filter: None,
            seed: "seed",
            steps,
            y,
            what,
            window,
            level,
            above,
        }
    }

    /// The same curve, read only from the rows whose `column` holds `value` (a text spec is
    /// left as it is).
    pub const fn only(mut self, column: &'static str, value: &'static str) -> Spec {
        match &mut self {
            Spec::Text(_) => {}
            Spec::MeanCurve { filter, .. } | Spec::PerSeed { filter, .. } => {
                *filter = Some((column, value))
            }
        }
        self
    }

    /// The same mean curve with its first `rows` rows ignored (a per-seed or text spec is left
    /// as it is).
    pub const fn skip(mut self, rows: usize) -> Spec {
        if let Spec::MeanCurve { skip, .. } = &mut self {
            *skip = rows;
        }
        self
    }
    /// The level in words, e.g. "return, 20-episode mean ≥ 195 (each seed)".
    pub fn describe(&self) -> String {
        let cmp = |above: bool| if above { "≥" } else { "≤" };
        match *self {
            Spec::Text(_) => "–".into(),
            Spec::MeanCurve {
                what, level, above, ..
            } => format!("{what} {} {level} (mean curve over seeds)", cmp(above)),
            Spec::PerSeed {
                what, level, above, ..
            } => format!("{what} {} {level} (each seed)", cmp(above)),
        }
    }

    /// The measured cell: median steps over the seeds that reach the level (and how many do),
    /// or the first episode of the mean curve that does.
    pub fn measure(&self, section: &Section) -> Result<String> {
        match *self {
            Spec::Text(t) => Ok(t.to_string()),
            Spec::MeanCurve {
                file,
                filter,
                y,
                skip,
                level,
                above,
                ..
            } => {
                let rows = read(section, file, filter)?;
                let (ix, iy) = (col(&rows, "episode")?, col(&rows, y)?);
                let n = rows
                    .body
                    .last()
                    .map_or(0, |r| r[ix].parse::<u64>().unwrap_or(0) + 1);
                for r in rows.body.iter().skip(skip) {
                    if reached(num(&r[iy])?, level, above) {
                        return Ok(format!("episode {}", r[ix]));
                    }
                }
                Ok(format!("not within {n} episodes"))
            }
            Spec::PerSeed {
                file,
                filter,
                seed,
                steps,
                y,
                window,
                level,
                above,
                ..
            } => {
                let rows = read(section, file, filter)?;
                let (is, iy) = (col(&rows, seed)?, col(&rows, y)?);
                let mut seeds: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
                let mut total = 0.0;
                let mut last_seed = String::new();
                for r in &rows.body {
                    if seeds.is_empty() || r[is] != last_seed {
                        last_seed = r[is].clone();
                        seeds.push((last_seed.clone(), Vec::new()));
                        total = 0.0;
                    }
                    let x = match steps {
                        Steps::CumSum(c) => {
                            total += num(&r[col(&rows, c)?])?;
                            total
                        }
                        Steps::NegCumSum(c) => {
                            total -= num(&r[col(&rows, c)?])?;
                            total
                        }
                        Steps::Column(c) => num(&r[col(&rows, c)?])?,
                        Steps::PerRow(c, per) => (num(&r[col(&rows, c)?])? + 1.0) * per,
                    };
                    seeds.last_mut().unwrap().1.push((x, num(&r[iy])?));
                }
                let n = seeds.len();
                let mut hits: Vec<f64> = seeds
                    .iter()
                    .filter_map(|(_, curve)| first_reach(curve, window, level, above))
                    .collect();
                if hits.is_empty() {
                    return Ok(format!("not reached (0/{n} seeds)"));
                }
                hits.sort_by(f64::total_cmp);
                let k = hits.len();
                Ok(format!(
                    "{} steps ({k}/{n} seeds)",
                    thousands(median(&hits))
                ))
            }
        }
    }
}

/// x at the first row where the trailing mean of the last `window` values reaches `level`.
fn first_reach(curve: &[(f64, f64)], window: usize, level: f64, above: bool) -> Option<f64> {
    let w = window.max(1);
    let mut sum = 0.0;
    for (i, &(x, y)) in curve.iter().enumerate() {
        sum += y;
        if i >= w {
            sum -= curve[i - w].1;
        }
        if i + 1 >= w && reached(sum / w as f64, level, above) {
            return Some(x);
        }
    }
    None
}

fn reached(v: f64, level: f64, above: bool) -> bool {
    if above { v >= level } else { v <= level }
}

fn median(sorted: &[f64]) -> f64 {
    let n = sorted.len();
    if n % 2 == 1 {
        sorted[n / 2]
    } else {
        0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
    }
}

/// `v` rounded to a whole number, with commas between thousands ("16,384").
pub(crate) fn thousands(v: f64) -> String {
    let s = format!("{:.0}", v);
    let mut out = String::new();
    for (i, ch) in s.chars().enumerate() {
        if i > 0 && (s.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(ch);
    }
    out
}

struct Rows {
    header: Vec<String>,
    body: Vec<Vec<String>>,
}

fn read(section: &Section, table: &str, filter: Option<(&str, &str)>) -> Result<Rows> {
    let t: &CsvTable = section.table(table)?;
    let body = match filter {
        Some((c, v)) => t.filter(c, v)?.all_rows()?,
        None => t.all_rows()?,
    };
    Ok(Rows {
        header: t.columns.clone(),
        body,
    })
}

fn col(rows: &Rows, name: &str) -> Result<usize> {
    rows.header
        .iter()
        .position(|h| h == name)
        .ok_or_else(|| Error::format("a threshold's table", format!("no column `{name}`")))
}

fn num(s: &str) -> Result<f64> {
    match s {
        "true" => Ok(1.0),
        "false" => Ok(0.0),
        _ => s
            .parse()
            .map_err(|_| Error::format("a threshold's table", format!("`{s}` is not a number"))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn per_seed_steps_and_means_are_counted_as_stated() {
        let text = "a,0,0,10,10\na,0,1,30,30\na,0,2,50,50\n\
             a,1,0,10,10\na,1,1,10,10\na,1,2,10,10\n\
             b,0,0,99,99";
        let table = CsvTable::new(
            "c",
            ["variant", "seed", "episode", "return", "length"]
                .map(String::from)
                .to_vec(),
            text.lines()
                .map(|l| l.split(',').map(String::from).collect())
                .collect(),
        );
        let section = Section {
            id: "test".into(),
            scalars: Default::default(),
            tables: [("c".to_string(), table)].into_iter().collect(),
            texts: Default::default(),
        };
        let spec = |level| Spec::PerSeed {
            file: "c",
            filter: Some(("variant", "a")),
            seed: "seed",
            steps: Steps::CumSum("length"),
            y: "return",
            what: "return",
            window: 2,
            level,
            above: true,
        };
        // Seed 0: 2-row means 20 (after 40 steps), 40 (after 90); seed 1 stays at 10.
        assert_eq!(
            spec(40.0).measure(&section).unwrap(),
            "90 steps (1/2 seeds)"
        );
        assert_eq!(
            spec(10.0).measure(&section).unwrap(),
            "30 steps (2/2 seeds)"
        );
        assert_eq!(
            spec(41.0).measure(&section).unwrap(),
            "not reached (0/2 seeds)"
        );
        let mean = Spec::MeanCurve {
            file: "c",
            filter: Some(("seed", "0")),
            y: "return",
            what: "return",
            skip: 0,
            level: 25.0,
            above: true,
        };
        assert_eq!(mean.measure(&section).unwrap(), "episode 1");
    }
}

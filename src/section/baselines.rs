//! The deep pages' trivial baselines as their `derive`s read them (`baselines.csv`, written by
//! each section's `run` through [`crate::deep::baselines`]): one number per policy and seed,
//! the page values of every policy and of the best one, and the check of "this learner beats
//! the best trivial baseline".

use super::values::{seed_mean, seed_share};
use crate::report::claims::{ALPHA, Check, Rel};
use crate::report::values::Value;
use crate::stats;
use crate::{Error, Result};

/// One column of a page's baselines table: the per-seed numbers of every trivial policy, in
/// the table's order, each in the seed order of the page's variants.
#[derive(Debug, Clone, PartialEq)]
pub struct Baselines {
    /// (policy, one number per seed).
    pub policies: Vec<(String, Vec<f64>)>,
}

/// A page value from one number per seed ([`seed_mean`], [`seed_share`]).
type MeanOf = fn(&str, &[f64], &str, u8) -> Value;

impl Baselines {
    /// The baselines of typed rows `(policy, seed, number)` in table order (a section's
    /// `baselines.csv` read back through serde); every policy must have been evaluated on
    /// `seeds`, in order, since the page's tests pair by seed.
    pub fn of_rows<'a>(
        rows: impl IntoIterator<Item = (&'a str, u64, f64)>,
        seeds: &[u64],
    ) -> Result<Self> {
        let mut policies: Vec<(String, Vec<u64>, Vec<f64>)> = Vec::new();
        for (policy, seed, x) in rows {
            match policies.iter_mut().find(|p| p.0 == policy) {
                Some(p) => {
                    p.1.push(seed);
                    p.2.push(x);
                }
                None => policies.push((policy.to_string(), vec![seed], vec![x])),
            }
        }
        if policies.is_empty() {
            return Err(Error::format("baselines.csv", "no trivial policy"));
        }
        if let Some(p) = policies.iter().find(|p| p.1 != seeds) {
            let why = format!("{}: its seeds are not the variants' seeds", p.0);
            return Err(Error::format("baselines.csv", why));
        }
        Ok(Baselines {
            policies: policies.into_iter().map(|(p, _, xs)| (p, xs)).collect(),
        })
    }

    /// The policy with the largest mean over seeds (the first of equals).
    pub fn best(&self) -> (&str, &[f64]) {
        let mut best = &self.policies[0];
        for p in &self.policies[1..] {
            if stats::mean(&p.1) > stats::mean(&best.1) {
                best = p;
            }
        }
        (best.0.as_str(), best.1.as_slice())
    }

    /// `baseline.<policy>.<key>` for every policy: means over seeds with the interval the
    /// validity table allows (for a column where more is not better, such as steps to the flag).
    pub fn each(&self, key: &str, unit: &str, digits: u8) -> Vec<Value> {
        self.policies
            .iter()
            .map(|(name, xs)| seed_mean(&format!("baseline.{name}.{key}"), xs, unit, digits))
            .collect()
    }

    /// [`Baselines::each`] and `baseline.best.<key>` for the best one:
    /// means over seeds with the interval the validity table allows.
    pub fn values(&self, key: &str, unit: &str, digits: u8) -> Vec<Value> {
        self.values_by(seed_mean, key, unit, digits)
    }

    /// [`Baselines::values`] for a share in [0, 1] (a success rate per seed): the intervals
    /// clipped to [0, 1] as [`seed_share`] does.
    pub fn share_values(&self, key: &str, unit: &str, digits: u8) -> Vec<Value> {
        self.values_by(seed_share, key, unit, digits)
    }

    /// `baseline.<policy>.<key>` for every policy and `baseline.best.<key>`, each by `mean`.
    fn values_by(&self, mean: MeanOf, key: &str, unit: &str, digits: u8) -> Vec<Value> {
        let mut out: Vec<Value> = (self.policies.iter())
            .map(|(name, xs)| mean(&format!("baseline.{name}.{key}"), xs, unit, digits))
            .collect();
        let (name, xs) = self.best();
        let mut best = mean(&format!("baseline.best.{key}"), xs, unit, digits);
        best.method = format!(
            "the trivial policy with the largest mean ({}): {}",
            name.replace('_', " "),
            best.method
        );
        out.push(best);
        out
    }
}

/// "Each of `learners` beats the best trivial baseline", tested as a family of its own: per
/// learner the paired one-sided p of its per-seed numbers over the best policy's (exact
/// sign-flip test by seed), Holm-adjusted over these comparisons only, as the value
/// `<name>_vs_baseline.p`, and the check "that p is below [`ALPHA`]" for the claim
/// `<name>_vs_baseline`.
///
/// For a page whose own family of tests is already decided: adding these tests to the page's
/// Holm family would change the verdicts of the comparisons the page made before the
/// baselines existed. The page says that these comparisons form their own family.
pub fn beats_each(
    learners: &[(&str, &[f64])],
    b: &Baselines,
) -> (Vec<Value>, Vec<(String, Check)>) {
    each_against_best(learners, b, Side::Above)
}

/// "Each of `learners` scores below the best trivial baseline": [`beats_each`] in the other
/// direction, a Holm family of its own over the same learners, as `<name>_below_baseline.p`,
/// the seeds where the learner scores lower (`<name>.below_baseline_seeds`) and the claim
/// `<name>_below_baseline`. A learner can be shown above or below the baseline, not both, so
/// the two families never both speak for one learner.
pub fn below_each(
    learners: &[(&str, &[f64])],
    b: &Baselines,
) -> (Vec<Value>, Vec<(String, Check)>) {
    each_against_best(learners, b, Side::Below)
}

/// Which side of the best trivial baseline a family of tests asks about.
#[derive(Clone, Copy)]
enum Side {
    Above,
    Below,
}

/// The family of paired one-sided tests of every learner against the best trivial policy on
/// `side`: values, and the checks that each Holm-adjusted p is below [`ALPHA`].
fn each_against_best(
    learners: &[(&str, &[f64])],
    b: &Baselines,
    side: Side,
) -> (Vec<Value>, Vec<(String, Check)>) {
    let best = b.best().1;
    let raw: Vec<f64> = learners
        .iter()
        .map(|(_, xs)| match side {
            Side::Above => stats::onesided::paired_greater(xs, best).p,
            Side::Below => stats::onesided::paired_greater(best, xs).p,
        })
        .collect();
    let adjusted = stats::onesided::holm(&raw);
    let (suffix, direction) = match side {
        Side::Above => ("vs_baseline", ""),
        Side::Below => ("below_baseline", " (below)"),
    };
    let method = format!(
        "exact sign-flip test, one-sided{direction}, paired by seed, Holm-adjusted over the {} comparisons with the best trivial baseline",
        learners.len()
    );
    let mut values = Vec::with_capacity(learners.len());
    let mut checks = Vec::with_capacity(learners.len());
    for ((name, xs), p) in learners.iter().zip(adjusted) {
        let id = format!("{name}_{suffix}");
        values.push(Value::number(&format!("{id}.p"), p, "", &method, 3));
        if let Side::Below = side {
            let lower = xs.iter().zip(best).filter(|(x, y)| x < y).count();
            let what = "seeds whose number is below the best trivial baseline's on the same seed";
            let count = Value::count(
                &format!("{name}.below_baseline_seeds"),
                lower as u64,
                "seeds",
                what,
            );
            values.push(count.with_n(xs.len()));
        }
        checks.push((id, Check::compare(p, Rel::Less, ALPHA)));
    }
    (values, checks)
}

/// "`per_seed` beats the best trivial baseline": its mean over seeds above the best policy's,
/// paired by seed (the baselines ran on the same evaluation streams).
pub fn beats(per_seed: &[f64], b: &Baselines) -> Check {
    Check::Greater {
        a: per_seed.to_vec(),
        b: b.best().1.to_vec(),
        shift: 0.0,
        paired: true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn of(rows: &[(&str, u64, f64)], seeds: &[u64]) -> Result<Baselines> {
        Baselines::of_rows(rows.iter().copied(), seeds)
    }

    #[test]
    fn the_best_is_the_largest_mean_and_seeds_must_match() {
        let rows = [
            ("random", 0, -3.0),
            ("random", 1, -1.0),
            ("zero", 0, -2.0),
            ("zero", 1, -1.0),
        ];
        let b = of(&rows, &[0, 1]).unwrap();
        assert_eq!(b.best(), ("zero", &[-2.0, -1.0][..]));
        let names: Vec<String> = b
            .values("eval", "", 1)
            .into_iter()
            .map(|v| v.name)
            .collect();
        assert_eq!(
            names,
            [
                "baseline.random.eval",
                "baseline.zero.eval",
                "baseline.best.eval"
            ]
        );
        assert!(of(&rows, &[0, 2]).is_err());
        assert!(of(&[], &[0, 1]).is_err());
        assert!(matches!(
            beats(&[0.0, 0.0], &b),
            Check::Greater { paired: true, .. }
        ));
    }

    #[test]
    fn beats_each_is_its_own_holm_family_against_the_best_policy() {
        let rows: Vec<(&str, u64, f64)> = (0..6u64)
            .flat_map(|i| [("random", i, -10.0), ("zero", i, -(i as f64))])
            .collect();
        let seeds: Vec<u64> = (0..6).collect();
        let b = of(&rows, &seeds).unwrap();
        // Above `zero` in every seed: p = 1/64 raw, 2/64 after Holm over two; below it: 1.
        let above = [1.0; 6];
        let below = [-20.0; 6];
        let (values, checks) = beats_each(&[("a", &above), ("b", &below)], &b);
        assert_eq!(values[0].name, "a_vs_baseline.p");
        assert_eq!(values[0].estimate, 2.0 / 64.0);
        assert_eq!(values[1].estimate, 1.0);
        assert_eq!(checks[0].0, "a_vs_baseline");
        let verdict = |c: &Check| match c {
            Check::Compare { left, rel, right } => *rel == Rel::Less && left < right,
            _ => panic!("a comparison of p with alpha"),
        };
        assert!(verdict(&checks[0].1));
        assert!(!verdict(&checks[1].1));
        // Above `random` in every seed but not above `zero`: the best policy is the one used.
        let middling = [-5.0; 6];
        let (_, checks) = beats_each(&[("c", &middling)], &b);
        assert!(!verdict(&checks[0].1));
        // The other direction: `below` is shown below, `above` not, and the seeds below count.
        let (values, checks) = below_each(&[("a", &above), ("b", &below)], &b);
        let names: Vec<&str> = values.iter().map(|v| v.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "a_below_baseline.p",
                "a.below_baseline_seeds",
                "b_below_baseline.p",
                "b.below_baseline_seeds"
            ]
        );
        assert_eq!(values[1].estimate, 0.0);
        assert_eq!(values[2].estimate, 2.0 / 64.0);
        assert_eq!(values[3].estimate, 6.0);
        assert_eq!(checks[1].0, "b_below_baseline");
        assert!(!verdict(&checks[0].1));
        assert!(verdict(&checks[1].1));
    }

    #[test]
    fn share_values_clip_to_the_unit_interval() {
        let rows = [
            ("random", 0, 0.0),
            ("random", 1, 0.0),
            ("random", 2, 0.9),
            ("left", 0, 0.0),
            ("left", 1, 0.0),
            ("left", 2, 0.0),
        ];
        let b = of(&rows, &[0, 1, 2]).unwrap();
        let v = b.share_values("s", "", 2);
        assert_eq!(v.last().unwrap().name, "baseline.best.s");
        for x in &v {
            if let Some(i) = &x.interval {
                assert!(i.low >= 0.0 && i.high <= 1.0, "{}: {i:?}", x.name);
            }
        }
    }
}

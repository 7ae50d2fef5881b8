//! A page's values and checks, gathered part by part: a derivation that splits its page into
//! parts (one function per topic) hands each part a [`Page`] to add to, and turns it into the
//! section's [`Derived`] at the end, the checks in the order the parts made them.

use crate::Result;
use crate::report::claims::{Check, Claims, Rel};
use crate::report::values::Value;
use crate::results::Derived;

/// The values and checks of a page so far.
#[derive(Debug, Default)]
pub struct Page {
    /// The values, in the order they were added.
    pub values: Vec<Value>,
    /// The checks, each with the claim it decides, in the order they were made.
    pub checks: Vec<(&'static str, Check)>,
}

impl Page {
    /// Adds a plain number shown with `digits` decimals ([`Value::number`]).
    pub fn number(&mut self, name: &str, x: f64, unit: &str, method: &str, digits: u8) {
        self.values
            .push(Value::number(name, x, unit, method, digits));
    }

    /// Adds a count `k`, out of `n` where the page quotes how many there could be.
    pub fn count(&mut self, name: &str, k: usize, n: Option<usize>, unit: &str, method: &str) {
        let v = Value::count(name, k as u64, unit, method);
        self.values.push(match n {
            Some(n) => v.with_n(n),
            None => v,
        });
    }

    /// Decides `claim` by `check`.
    pub fn check(&mut self, claim: &'static str, check: Check) {
        self.checks.push((claim, check));
    }

    /// Decides `claim`: all `n` have the property, and `k` do.
    pub fn all(&mut self, claim: &'static str, k: usize, n: usize) {
        self.check(claim, Check::all(k, n));
    }

    /// Decides `claim` by a yes or no of the derivation's own (a comparison of 1 with 1), for
    /// a claim that is one fact rather than a count or a number.
    pub fn holds(&mut self, claim: &'static str, yes: bool) {
        let left = if yes { 1.0 } else { 0.0 };
        let right = 1.0;
        self.check(
            claim,
            Check::Compare {
                left,
                rel: Rel::Equal,
                right,
            },
        );
    }

    /// The page's values and decided claims.
    pub fn finish(self) -> Result<Derived> {
        let mut claims = Claims::new(&self.values);
        for (claim, check) in self.checks {
            claims.check(claim, check);
        }
        Ok(Derived {
            claims: claims.finish()?,
            values: self.values,
            figures: Vec::new(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_checks_decide_their_claims_in_the_order_they_were_made() {
        let mut page = Page::default();
        page.count("cells", 3, Some(4), "cells", "test");
        page.all("every_cell", 3, 4);
        page.holds("one_fact", true);
        let d = page.finish().unwrap();
        assert_eq!(d.values.len(), 1);
        assert_eq!(d.values[0].n, Some(4));
        let decided: Vec<(&str, bool)> =
            d.claims.iter().map(|c| (c.id.as_str(), c.holds)).collect();
        assert_eq!(decided, [("every_cell", false), ("one_fact", true)]);
    }
}

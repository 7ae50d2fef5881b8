//! The reduction most sections share: runs arrive variant by variant, seed by seed; each
//! variant folds its seeds into some state (curve bands, per-seed tails) and keeps its first
//! run, seed 0's, whose policy and curve the figures draw.

/// One variant's share of a [`ByVariant`] fold.
#[derive(Debug)]
pub struct Kept<V, R, F> {
    /// The variant.
    pub variant: V,
    /// Its first run (seed 0's: run 0 uses the base seed).
    pub first: R,
    /// Its seeds folded together.
    pub fold: F,
}

/// Runs folded variant by variant, in the order they arrive.
#[derive(Debug)]
pub struct ByVariant<V, R, F> {
    kept: Vec<Kept<V, R, F>>,
}

impl<V, R, F> Default for ByVariant<V, R, F> {
    fn default() -> Self {
        ByVariant { kept: Vec::new() }
    }
}

impl<V: PartialEq, R, F> ByVariant<V, R, F> {
    /// Folds `run` of `variant` into its variant's state with `fold`, after starting that
    /// state with `start` when `variant` differs from the last run's; keeps `run` when it is
    /// its variant's first.
    pub fn add(
        &mut self,
        variant: V,
        run: R,
        start: impl FnOnce() -> crate::Result<F>,
        fold: impl FnOnce(&mut F, &R) -> crate::Result<()>,
    ) -> crate::Result<()> {
        match self.kept.last_mut() {
            Some(k) if k.variant == variant => fold(&mut k.fold, &run),
            _ => {
                let mut state = start()?;
                fold(&mut state, &run)?;
                self.kept.push(Kept {
                    variant,
                    first: run,
                    fold: state,
                });
                Ok(())
            }
        }
    }

    /// Every variant's first run and folded state, in the order the variants arrived.
    pub fn finish(self) -> Vec<Kept<V, R, F>> {
        self.kept
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_each_variants_first_run_and_folds_all_its_runs() {
        let mut f = ByVariant::<char, u32, Vec<u32>>::default();
        for (v, r) in [('a', 1), ('a', 2), ('b', 3), ('b', 4), ('b', 5)] {
            let push = |s: &mut Vec<u32>, r: &u32| {
                s.push(*r);
                Ok(())
            };
            f.add(v, r, || Ok(Vec::new()), push).unwrap();
        }
        let kept: Vec<_> = f
            .finish()
            .into_iter()
            .map(|k| (k.variant, k.first, k.fold))
            .collect();
        assert_eq!(kept, [('a', 1, vec![1, 2]), ('b', 3, vec![3, 4, 5])]);
    }

    #[test]
    fn a_failed_fold_is_the_error() {
        let mut f = ByVariant::<char, u32, ()>::default();
        let e = f.add(
            'a',
            1,
            || Ok(()),
            |_, _| Err(crate::Error::format("x", "no")),
        );
        assert!(e.is_err());
    }
}

//! [`header!`](crate::section::header): an [`Experiment`](crate::section::Experiment)'s (or a
//! [`Solve`](crate::section::solve::Solve)'s) id, title and types in two lines.
//!
//! Every section's `impl Experiment` used to open with the same eight lines (`const ID`,
//! `const TITLE`, then `type Config = Config;`, `type Variant = …;`, `type Record = Record;`,
//! `type Curves`, `type Exact`, `type Reduction`), most of them naming a type of the same name
//! or `()`. Stable Rust has no defaults for associated types, so the trait cannot provide them;
//! this macro does, and leaves the rest of the impl (variants, config, the run, the
//! derivation) written out as it reads in the chapter.

/// The opening of an `impl Experiment` (its id, its title and its six types) or of an
/// `impl Solve` (its id, its title, `Config, Solution`).
///
/// ```text
/// impl Experiment for Blackjack {
///     header! { "13.6.1": "Every-visit Monte-Carlo control on Blackjack-v1";
///               Config, Variant, Record, Curves = McRun, Exact, Reduction = Fold }
///     …
/// }
/// ```
///
/// `Config`, `Variant` and `Record` are required, in that order; a bare name is the section's
/// type of that name (`Config` is `type Config = Config;`) and `Variant = Coins` names another.
/// `Curves`, `Exact` and `Reduction` follow in that order where the section has them (`Exact`
/// bare, or `= T`; the other two `= T`), and are `()` where it leaves them out: no curves, no
/// exact numbers, nothing folded beyond the per-seed table. It expands to exactly the items an
/// impl writes by hand, so an impl may write them by hand instead.
#[macro_export]
macro_rules! experiment_header {
    (
        $id:literal : $title:literal ;
        Config $(= $config:ty)? , Variant $(= $variant:ty)? , Record $(= $record:ty)?
        $(, Curves = $curves:ty)? $(, Exact $(= $exact:ty)?)? $(, Reduction = $reduction:ty)?
        $(,)?
    ) => {
        const ID: &'static str = $id;
        const TITLE: &'static str = $title;
        type Config = $crate::__header_type!(Config $(= $config)?);
        type Variant = $crate::__header_type!(Variant $(= $variant)?);
        type Record = $crate::__header_type!(Record $(= $record)?);
        type Curves = $crate::__header_type!(() ; $(= $curves)?);
        type Exact = $crate::__header_type!(() ; $(Exact $(= $exact)?)?);
        type Reduction = $crate::__header_type!(() ; $(= $reduction)?);
    };
    (
        $id:literal : $title:literal ;
        Config $(= $config:ty)? , Solution $(= $solution:ty)? $(,)?
    ) => {
        const ID: &'static str = $id;
        const TITLE: &'static str = $title;
        type Config = $crate::__header_type!(Config $(= $config)?);
        type Solution = $crate::__header_type!(Solution $(= $solution)?);
    };
}

/// One type of [`experiment_header!`]: `Name` is the type `Name`, `Name = T` and `= T` are
/// `T`, and `D ;` followed by nothing is the default `D`.
#[doc(hidden)]
#[macro_export]
macro_rules! __header_type {
    ($name:ident) => {
        $name
    };
    ($name:ident = $t:ty) => {
        $t
    };
    ($default:ty ;) => {
        $default
    };
    ($default:ty ; = $t:ty) => {
        $t
    };
    ($default:ty ; $name:ident) => {
        $name
    };
    ($default:ty ; $name:ident = $t:ty) => {
        $t
    };
}

#[doc(inline)]
pub use crate::experiment_header as header;

#[cfg(test)]
mod tests {
    use crate::results::Derived;
    use crate::section::{Data, Experiment, Reduction, Scale, Seeded};

    #[derive(Clone, serde::Serialize, serde::Deserialize)]
    struct Config {
        seeds: usize,
    }
    #[derive(Clone, Copy, PartialEq, Debug, serde::Serialize, serde::Deserialize)]
    enum Only {
        One,
    }
    #[derive(serde::Serialize, serde::Deserialize)]
    struct Record {
        x: f64,
    }
    #[derive(Default, serde::Serialize, serde::Deserialize)]
    struct Exact {
        best: f64,
    }
    #[derive(Default)]
    struct Sum(f64);
    impl<E: Experiment<Curves = f64>> Reduction<E> for Sum {
        fn add(&mut self, _: &Seeded<E>, curves: f64) -> crate::Result<()> {
            self.0 += curves;
            Ok(())
        }
        fn finish(self, _: &E::Config, _: &mut crate::report::Report) -> crate::Result<()> {
            Ok(())
        }
    }

    /// Every role named: bare names, `= T`, and the optional three.
    struct Full;
    impl Experiment for Full {
        super::header! { "0.9": "every role"; Config, Variant = Only, Record,
        Curves = f64, Exact, Reduction = Sum }
        fn config(_: Scale) -> Config {
            Config { seeds: 1 }
        }
        fn run_seed(_: &Config, _: Only, _: u64) -> crate::Result<(Record, f64)> {
            Ok((Record { x: 1.0 }, 2.0))
        }
        fn derive(_: &Data<'_, Self>) -> crate::Result<Derived> {
            Ok(Derived::default())
        }
    }

    /// The optional three left out: `()` each.
    struct Bare;
    impl Experiment for Bare {
        super::header! { "0.8": "the least"; Config, Variant = Only, Record }
        fn config(_: Scale) -> Config {
            Config { seeds: 1 }
        }
        fn run_seed(_: &Config, _: Only, _: u64) -> crate::Result<(Record, ())> {
            Ok((Record { x: 1.0 }, ()))
        }
        fn derive(_: &Data<'_, Self>) -> crate::Result<Derived> {
            Ok(Derived::default())
        }
    }

    /// A deterministic section's opening.
    struct Once;
    impl crate::section::solve::Solve for Once {
        super::header! { "0.7": "solved once"; Config, Solution = f64 }
        fn config() -> Config {
            Config { seeds: 0 }
        }
        fn solve(_: &Config, _: &mut crate::report::Report) -> crate::Result<f64> {
            Ok(1.0)
        }
        fn derive(_: &crate::section::solve::Solved<'_, Self>) -> crate::Result<Derived> {
            Ok(Derived::default())
        }
    }

    #[test]
    fn the_header_names_each_role_as_a_hand_written_impl_would() {
        fn same<A: 'static, B: 'static>() -> bool {
            std::any::TypeId::of::<A>() == std::any::TypeId::of::<B>()
        }
        assert_eq!((Full::ID, Full::TITLE), ("0.9", "every role"));
        assert!(same::<<Full as Experiment>::Config, Config>());
        assert!(same::<<Full as Experiment>::Variant, Only>());
        assert!(same::<<Full as Experiment>::Record, Record>());
        assert!(same::<<Full as Experiment>::Curves, f64>());
        assert!(same::<<Full as Experiment>::Exact, Exact>());
        assert!(same::<<Full as Experiment>::Reduction, Sum>());
        assert_eq!((Bare::ID, Bare::TITLE), ("0.8", "the least"));
        assert!(same::<<Bare as Experiment>::Curves, ()>());
        assert!(same::<<Bare as Experiment>::Exact, ()>());
        assert!(same::<<Bare as Experiment>::Reduction, ()>());
        use crate::section::solve::Solve;
        assert_eq!((Once::ID, Once::TITLE), ("0.7", "solved once"));
        assert!(same::<<Once as Solve>::Config, Config>());
        assert!(same::<<Once as Solve>::Solution, f64>());
        let _ = (Only::One, Exact::default().best, Record { x: 0.0 }.x);
    }
}

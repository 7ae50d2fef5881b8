//! What 13.7.2's two references share on the page (the settings each sets against the
//! chapter's loop, its greedy evaluation over seeds and whether it solves the task), and the
//! first reference, `cleanrl` (CleanRL's `dqn.py` defaults), which adds only CleanRL's published
//! figure. The second, `zoo`, adds the comparison with stable-baselines3's runs ([`super::zoo`]).

use super::{Config, Dqn, Out, Seeds, Variant, corrected_steps};
use crate::deep::dqn::TdLoss;
use crate::deep::dqn_loop::Hyper;
use crate::deep::dqn_steps::StepSettings;
use crate::report::claims::{Check, Claim, Claims, Rel};
use crate::report::values::Value;
use crate::section::Data;
use crate::{Result, stats};

/// A setting of a reference's loop that the page sets against the chapter's (`Hidden(i)`: the
/// width of hidden layer `i`, from 0).
#[derive(Debug, Clone, Copy)]
pub(super) enum Setting {
    Lr,
    Batch,
    Buffer,
    Hidden(usize),
    EpsEnd,
    Gamma,
    Loss,
    MaxGradNorm,
}
use Setting::{Batch, Buffer, EpsEnd, Gamma, Hidden, Loss, Lr, MaxGradNorm};

impl Setting {
    /// The setting as (the chapter's value, the reference's value). The chapter's loop fits
    /// the squared error (loss 0; Huber is 1) and never clips its gradient (no clipping is an
    /// infinite bound); a layer one side lacks is NaN, which equals nothing.
    fn pair(self, h: &Hyper, r: &StepSettings) -> (f64, f64) {
        let width = |w: &[usize], i: usize| w.get(i).map_or(f64::NAN, |&x| x as f64);
        match self {
            Lr => (h.lr, r.lr),
            Batch => (h.batch as f64, r.batch as f64),
            Buffer => (h.buffer as f64, r.buffer as f64),
            Hidden(i) => (width(&h.hidden, i), width(&r.hidden, i)),
            EpsEnd => (h.eps_end, r.eps_end),
            Gamma => (h.gamma, r.gamma),
            Loss => (0.0, f64::from(u8::from(r.loss != TdLoss::Mse))),
            MaxGradNorm => (f64::INFINITY, r.max_grad_norm.unwrap_or(f64::INFINITY)),
        }
    }
}

/// A reference (its `key` in value and claim names) as its page sets it against the chapter's
/// loop: the settings the page says `differ` and those it says are `shared`. The lists are the
/// page's words; the checks count how many really differ or agree in the config that ran.
pub(super) struct Reference {
    pub key: &'static str,
    pub differ: &'static [Setting],
    pub shared: &'static [Setting],
}

/// CleanRL's `dqn.py` defaults against the chapter's loop.
pub(super) const CLEANRL: Reference = Reference {
    key: "cleanrl",
    differ: &[Lr, Batch, Hidden(0), Hidden(1), EpsEnd],
    shared: &[Buffer, Gamma],
};

/// rl-baselines3-zoo's CartPole-v1 settings against the chapter's loop.
pub(super) const ZOO: Reference = Reference {
    key: "zoo",
    differ: &[Lr, Buffer, Hidden(0), Hidden(1), EpsEnd, Loss, MaxGradNorm],
    shared: &[Batch, Gamma],
};

impl Reference {
    /// How many of the settings said to differ do, and of how many; how many of those said
    /// to be shared are, and of how many.
    pub fn apart(&self, h: &Hyper, r: &StepSettings) -> [(usize, usize); 2] {
        let count = |of: &[Setting], differs: bool| {
            let k = of.iter().filter(|s| {
                let (a, b) = s.pair(h, r);
                if differs { a != b } else { a == b }
            });
            (k.count(), of.len())
        };
        [count(self.differ, true), count(self.shared, false)]
    }

    /// The settings it ran with, as the run recorded them (`config.<key>.*`, its hidden
    /// widths one by one).
    pub fn settings_values(&self, d: &Data<'_, Dqn>, r: &StepSettings, out: &mut Out) {
        let prefix = format!("config.{}.", self.key);
        let recorded = d.section.config_values().into_iter();
        out.0
            .extend(recorded.filter(|v| v.name.starts_with(&prefix)));
        for (i, w) in r.hidden.iter().enumerate() {
            let name = format!("{prefix}hidden{}", i + 1);
            out.number(&name, *w as f64, "", "setting", 0);
        }
    }

    /// How many settings differ and are shared, as values (`<key>.settings_differ`, `_shared`).
    pub fn apart_values(&self, h: &Hyper, r: &StepSettings, out: &mut Out) {
        let [(k, n), (j, m)] = self.apart(h, r);
        out.seeds(&format!("{}.settings_differ", self.key), k, n, "settings");
        out.seeds(&format!("{}.settings_shared", self.key), j, m, "settings");
    }

    /// The checks that every setting said to differ does, and every one said to be shared is.
    pub fn apart_checks(&self, h: &Hyper, r: &StepSettings, c: &mut Claims) {
        let [(k, n), (j, m)] = self.apart(h, r);
        c.check(&format!("{}_settings_differ", self.key), Check::all(k, n));
        c.check(&format!("{}_settings_shared", self.key), Check::all(j, m));
    }
}

/// A side's greedy evaluation over seeds as values: its mean (`<key>.eval`), how many seeds
/// reach `solved` and that share with its Agresti–Coull interval.
pub(super) fn solve_values(out: &mut Out, key: &str, evals: &[f64], solved: f64) {
    let n = evals.len();
    out.mean(&format!("{key}.eval"), evals, "return");
    let k = evals.iter().filter(|&&x| x >= solved).count();
    out.seeds(&format!("{key}.eval_solved_seeds"), k, n, "seeds");
    let ci = stats::interval::agresti_coull(k, n);
    let what = "share of seeds whose greedy evaluation return is at least the threshold, \
                Agresti–Coull 95% interval";
    let name = format!("{key}.eval_solved_share");
    out.0.push(Value::interval(&name, &ci, n, "share", what, 2));
}

/// The checks that a side solves the task on average (`<key>_solves`), in most seeds
/// (`<key>_solves_most_seeds`) and in every seed (`<key>_solves_every_seed`), each a pair of
/// sentences on the page: "most" alone would undersell a side that solves it in all.
pub(super) fn solve_checks(c: &mut Claims, key: &str, evals: &[f64], solved: f64) {
    let mean = Check::compare(stats::mean(evals), Rel::AtLeast, solved);
    c.either(&format!("{key}_solves"), mean);
    let (k, n) = (evals.iter().filter(|&&x| x >= solved).count(), evals.len());
    c.either(&format!("{key}_solves_most_seeds"), Check::most(k, n));
    c.either(&format!("{key}_solves_every_seed"), Check::all(k, n));
}

/// The check that a reference's budget of `steps` environment steps stands `rel` to a corrected
/// run's mean steps.
pub(super) fn budget_check(steps: usize, rel: Rel, s: &Seeds) -> Check {
    Check::compare(steps as f64, rel, corrected_steps(s))
}

/// CleanRL's published figure for its `dqn.py` defaults on CartPole-v1: the mean and standard
/// deviation over its seeds of the episodic return at the end of training (its benchmark page).
const CLEANRL_PUBLISHED: (f64, f64, usize) = (488.69, 16.11, 3);

/// The `cleanrl` reference's values: its settings as the run recorded them, its greedy
/// evaluation over seeds, its budget against the chapter's loop, CleanRL's published figure,
/// and the settings that set it apart.
pub(super) fn cleanrl_values(s: &Seeds, d: &Data<'_, Dqn>, out: &mut Out) {
    let r = &d.config.cleanrl;
    CLEANRL.settings_values(d, r, out);
    let evals = s.evals(Variant::Cleanrl);
    solve_values(out, CLEANRL.key, &evals, s.solved_at);
    let (mean, sd, seeds) = CLEANRL_PUBLISHED;
    let cite = "CleanRL's published figure for dqn.py on CartPole-v1";
    out.number("cleanrl.published_mean", mean, "return", cite, 2);
    out.number("cleanrl.published_sd", sd, "return", cite, 2);
    out.number("cleanrl.published_seeds", seeds as f64, "seeds", cite, 0);
    let above = evals.iter().filter(|&&x| x > mean).count();
    out.seeds("cleanrl.above_published_seeds", above, evals.len(), "seeds");
    let what = "mean over seeds of a corrected run's environment steps";
    let steps = corrected_steps(s);
    out.number("corrected.mean_env_steps", steps, "steps", what, 0);
    let what = "the reference's step budget over a corrected run's mean steps";
    out.number("cleanrl.steps_ratio", r.steps as f64 / steps, "", what, 0);
    CLEANRL.apart_values(&d.config.chapter, r, out);
}

/// The `cleanrl` reference's claims: whether it solves the task, in most seeds, whether every
/// seed of ours scores above CleanRL's published mean, which settings set it apart, and that
/// it trains longer than a corrected run. None of them is a test over seeds, so the page's
/// Holm family stays the chapter's.
pub(super) fn cleanrl_claims(s: &Seeds, cfg: &Config, values: &[Value]) -> Result<Vec<Claim>> {
    let evals = s.evals(Variant::Cleanrl);
    let mut c = Claims::new(values);
    solve_checks(&mut c, CLEANRL.key, &evals, s.solved_at);
    // Ten seeds with most of them at the 500-step limit admit no valid interval of the mean,
    // so CleanRL's figure is set against each seed instead.
    let above = evals.iter().filter(|&&x| x > CLEANRL_PUBLISHED.0).count();
    c.either(
        "cleanrl_every_seed_above_published",
        Check::all(above, evals.len()),
    );
    CLEANRL.apart_checks(&cfg.chapter, &cfg.cleanrl, &mut c);
    let longer = budget_check(cfg.cleanrl.steps, Rel::Greater, s);
    c.check("cleanrl_trains_longer", longer);
    c.finish()
}

//! Observation and reward normalisation over vectorised environments, with the semantics of
//! stable-baselines3's `VecNormalize` (`common/vec_env/vec_normalize.py`).
//!
//! ```text
//! reset:  obs statistics merge the n_envs reset observations (training only); returns ← 0
//! step:   obs statistics merge the n_envs observations after the step (for a finished env the
//!         auto-reset observation, as DummyVecEnv returns it), then every observation is
//!         normalised with the updated statistics: clip((o − μ)/√(σ² + 1e-8), ±10);
//!         returns ← γ·returns + r, the return statistics merge the n_envs returns (training);
//!         reward ← clip(r/√(σ_R² + 1e-8), ±10) (no mean subtracted);
//!         a finished env's terminal observation is normalised with the same updated statistics;
//!         returns of finished envs ← 0 (after the reward was scaled)
//! ```
//! Both statistics are SB3's `RunningMeanStd(epsilon=1e-4)`: mean 0, variance 1, count 1e-4,
//! the same parallel merge as [`RunningNorm`], whose update and ε = 1e-8 are reused here. The
//! zoo's `normalize: true` builds `VecNormalize(env)` with these defaults (γ 0.99, clips 10;
//! `rl_zoo3/exp_manager.py` passes γ only when the entry sets one, which MountainCar-v0's
//! does not), and evaluates with `training=False, norm_reward=False`: [`VecNormalize::freeze`].
//! Observations come out as float32 (SB3's `.astype(np.float32)`), rewards as float32 too.

use super::running_norm::RunningNorm;
use crate::{Error, Result};

/// Settings of [`VecNormalize`], with SB3's names and defaults ([`VecNormalizeConfig::sb3`]).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct VecNormalizeConfig {
    /// Normalise observations.
    pub norm_obs: bool,
    /// Scale rewards by the running standard deviation of the discounted return.
    pub norm_reward: bool,
    /// Bound on |normalised observation| (> 0).
    pub clip_obs: f64,
    /// Bound on |scaled reward| (> 0).
    pub clip_reward: f64,
    /// Discount of the running return whose variance scales the rewards, in [0, 1].
    pub gamma: f64,
}

impl VecNormalizeConfig {
    /// `VecNormalize(venv)`: both normalisations on, clips 10, γ 0.99.
    pub fn sb3() -> Self {
        VecNormalizeConfig {
            norm_obs: true,
            norm_reward: true,
            clip_obs: 10.0,
            clip_reward: 10.0,
            gamma: 0.99,
        }
    }

    fn validate(&self) -> Result<()> {
        let ok = |x: f64| x.is_finite() && x > 0.0;
        if !ok(self.clip_obs) || !ok(self.clip_reward) || !(0.0..=1.0).contains(&self.gamma) {
            return Err(Error::InvalidConfig {
                field: "vec_normalize",
                reason: format!("clips must be finite and > 0, gamma in [0, 1]: {self:?}"),
            });
        }
        Ok(())
    }
}

/// `VecNormalize`'s state: the observation and return statistics, each env's running return,
/// and whether the statistics still learn (`training`).
#[derive(Debug, Clone, PartialEq)]
pub struct VecNormalize {
    cfg: VecNormalizeConfig,
    obs_rms: RunningNorm,
    ret_rms: RunningNorm,
    returns: Vec<f64>,
    training: bool,
}

impl VecNormalize {
    /// Fresh statistics for `n_envs` environments of `obs_dim`-dimensional observations, in
    /// training mode.
    pub fn new(n_envs: usize, obs_dim: usize, cfg: VecNormalizeConfig) -> Result<Self> {
        cfg.validate()?;
        if n_envs == 0 || obs_dim == 0 {
            return Err(Error::InvalidConfig {
                field: "vec_normalize sizes",
                reason: "n_envs and obs_dim must be > 0".into(),
            });
        }
        Ok(VecNormalize {
            cfg,
            obs_rms: RunningNorm::new(obs_dim),
            ret_rms: RunningNorm::new(1),
            returns: vec![0.0; n_envs],
            training: true,
        })
    }

    /// The settings.
    pub fn config(&self) -> &VecNormalizeConfig {
        &self.cfg
    }

    /// The observation statistics.
    pub fn obs_stats(&self) -> &RunningNorm {
        &self.obs_rms
    }

    /// The statistics of the discounted returns.
    pub fn return_stats(&self) -> &RunningNorm {
        &self.ret_rms
    }

    /// Each env's running discounted return (zeroed at reset and when its episode ends).
    pub fn returns(&self) -> &[f64] {
        &self.returns
    }

    /// Whether the statistics are updated by [`VecNormalize::reset`] and [`VecNormalize::step`].
    pub fn training(&self) -> bool {
        self.training
    }

    /// The evaluation mode the zoo loads (`training=False, norm_reward=False`): statistics
    /// frozen, rewards passed through.
    pub fn freeze(&mut self) {
        self.training = false;
        self.cfg.norm_reward = false;
    }

    /// `reset`: `obs` holds the n_envs reset observations (row-major); their normalised copy
    /// goes into `out`.
    ///
    /// # Panics
    /// On shapes other than `n_envs × obs_dim`.
    pub fn reset(&mut self, obs: &[f32], out: &mut [f32]) {
        self.returns.fill(0.0);
        if self.training && self.cfg.norm_obs {
            self.merge_obs(obs);
        }
        self.normalize_obs(obs, out);
    }

    /// `step_wait` after the envs stepped: `obs` are the observations the policy sees next
    /// (auto-reset ones for finished envs), `rewards` the env rewards, `dones` which episodes
    /// ended; writes the normalised observations and scaled rewards. A terminal observation
    /// is normalised afterwards with [`VecNormalize::normalize_obs`] (the updated statistics).
    ///
    /// # Panics
    /// On shapes other than `n_envs` rows.
    pub fn step(
        &mut self,
        obs: &[f32],
        rewards: &[f64],
        dones: &[bool],
        out_obs: &mut [f32],
        out_rewards: &mut [f32],
    ) {
        let m = self.returns.len();
        assert!(
            rewards.len() == m && dones.len() == m && out_rewards.len() == m,
            "vec_normalize: one reward and done per env"
        );
        if self.training && self.cfg.norm_obs {
            self.merge_obs(obs);
        }
        self.normalize_obs(obs, out_obs);
        if self.training {
            for (g, r) in self.returns.iter_mut().zip(rewards) {
                *g = *g * self.cfg.gamma + r;
            }
            self.ret_rms.update(&self.returns, m);
        }
        for (o, &r) in out_rewards.iter_mut().zip(rewards) {
            *o = self.normalize_reward(r);
        }
        for (g, &d) in self.returns.iter_mut().zip(dones) {
            if d {
                *g = 0.0;
            }
        }
    }

    fn merge_obs(&mut self, obs: &[f32]) {
        let rows: Vec<f64> = obs.iter().map(|&x| f64::from(x)).collect();
        let m = self.returns.len();
        assert_eq!(
            rows.len(),
            m * self.obs_rms.mean().len(),
            "vec_normalize: obs"
        );
        self.obs_rms.update(&rows, m);
    }

    /// Normalises rows of observations with the current statistics (no update):
    /// clip((o − μ)/√(σ² + 1e-8), ±clip_obs), rounded to float32; a copy if `norm_obs` is off.
    ///
    /// # Panics
    /// If the lengths differ or are not a multiple of the observation dimension.
    pub fn normalize_obs(&self, obs: &[f32], out: &mut [f32]) {
        let d = self.obs_rms.mean().len();
        assert!(
            obs.len() == out.len() && obs.len().is_multiple_of(d),
            "vec_normalize: obs rows"
        );
        if !self.cfg.norm_obs {
            out.copy_from_slice(obs);
            return;
        }
        let c = self.cfg.clip_obs;
        let (mut x, mut y) = (vec![0.0; d], vec![0.0; d]);
        for (row, o) in obs.chunks_exact(d).zip(out.chunks_exact_mut(d)) {
            for (xi, &v) in x.iter_mut().zip(row) {
                *xi = f64::from(v);
            }
            self.obs_rms.normalize(&x, &mut y);
            for (oi, &v) in o.iter_mut().zip(&y) {
                *oi = v.clamp(-c, c) as f32;
            }
        }
    }

    /// clip(r/√(σ_R² + 1e-8), ±clip_reward) with the current return statistics, as float32;
    /// `r` itself (as float32) if `norm_reward` is off.
    pub fn normalize_reward(&self, r: f64) -> f32 {
        if !self.cfg.norm_reward {
            return r as f32;
        }
        let c = self.cfg.clip_reward;
        (r / (self.ret_rms.var()[0] + RunningNorm::EPS).sqrt()).clamp(-c, c) as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_envs() -> VecNormalize {
        VecNormalize::new(2, 1, VecNormalizeConfig::sb3()).unwrap()
    }

    /// One merge of population moments (m, v, n) into (mean, var, count).
    fn merge(mean: f64, var: f64, count: f64, m: f64, v: f64, n: f64) -> (f64, f64, f64) {
        let tot = count + n;
        let d = m - mean;
        (
            mean + d * n / tot,
            (var * count + v * n + d * d * count * n / tot) / tot,
            tot,
        )
    }

    #[test]
    fn observations_follow_the_reset_and_one_step_by_hand() {
        let mut vn = two_envs();
        let mut out = [0.0f32; 2];
        vn.reset(&[1.0, 3.0], &mut out);
        // Reset rows {1, 3}: mean 2, var 1, n 2 merged into (0, 1, 1e-4).
        let (m1, v1, c1) = merge(0.0, 1.0, 1e-4, 2.0, 1.0, 2.0);
        let want = |x: f64, m: f64, v: f64| ((x - m) / (v + 1e-8).sqrt()) as f32;
        assert_eq!(out, [want(1.0, m1, v1), want(3.0, m1, v1)]);
        let mut r = [0.0f32; 2];
        vn.step(&[5.0, 9.0], &[0.0, 0.0], &[false, false], &mut out, &mut r);
        // Step rows {5, 9}: mean 7, var 4.
        let (m2, v2, c2) = merge(m1, v1, c1, 7.0, 4.0, 2.0);
        assert!((vn.obs_stats().mean()[0] - m2).abs() < 1e-12);
        assert!((vn.obs_stats().count() - c2).abs() < 1e-12);
        assert_eq!(out, [want(5.0, m2, v2), want(9.0, m2, v2)]);
    }

    #[test]
    fn rewards_are_scaled_by_the_running_return_deviation_by_hand() {
        let mut vn = two_envs();
        let mut o = [0.0f32; 2];
        vn.reset(&[0.0, 0.0], &mut o);
        let mut r = [0.0f32; 2];
        vn.step(&[0.0, 0.0], &[1.0, 3.0], &[false, false], &mut o, &mut r);
        // Returns {1, 3}: mean 2, var 1.
        let (m1, v1, c1) = merge(0.0, 1.0, 1e-4, 2.0, 1.0, 2.0);
        assert_eq!(
            r,
            [
                (1.0 / (v1 + 1e-8).sqrt()) as f32,
                (3.0 / (v1 + 1e-8).sqrt()) as f32
            ]
        );
        vn.step(&[0.0, 0.0], &[1.0, -1.0], &[false, false], &mut o, &mut r);
        // Returns 0.99·{1, 3} + {1, −1} = {1.99, 1.97}: mean 1.98, var 1e-4.
        assert!((vn.returns()[0] - 1.99).abs() < 1e-12 && (vn.returns()[1] - 1.97).abs() < 1e-12);
        let (_, v2, _) = merge(m1, v1, c1, 1.98, 1e-4, 2.0);
        assert!((vn.return_stats().var()[0] - v2).abs() < 1e-9);
        let want = -1.0 / (v2 + 1e-8).sqrt();
        assert!(
            (f64::from(r[1]) - want).abs() < 1e-4 * want.abs(),
            "{r:?} vs {want}"
        );
    }

    #[test]
    fn observations_and_rewards_are_clipped_at_ten() {
        let mut vn = two_envs();
        let mut o = [0.0f32; 2];
        vn.reset(&[0.0, 0.0], &mut o);
        // Statistics now: mean ≈ 0, var ≈ 1e-4·1/2.0001 (tiny): any large value clips.
        let mut out = [0.0f32; 2];
        vn.normalize_obs(&[5.0, -5.0], &mut out);
        assert_eq!(out, [10.0, -10.0]);
        let mut r = [0.0f32; 2];
        vn.step(
            &[0.0, 0.0],
            &[1000.0, 1000.0],
            &[false, false],
            &mut o,
            &mut r,
        );
        // Returns {1000, 1000}: variance ≈ 1000²·1e-4/2.0001² ≈ 25, so 1000/σ ≈ 200 clips.
        assert_eq!(r, [10.0, 10.0]);
    }

    #[test]
    fn the_return_of_a_finished_env_restarts_after_its_reward_was_scaled() {
        let mut vn = two_envs();
        let mut o = [0.0f32; 2];
        vn.reset(&[0.0, 0.0], &mut o);
        let mut r = [0.0f32; 2];
        vn.step(&[0.0, 0.0], &[1.0, 1.0], &[true, false], &mut o, &mut r);
        assert_eq!(vn.returns(), &[0.0, 1.0]);
        // The done env's return took part in the statistics before it was reset.
        assert!((vn.return_stats().mean()[0] - 2.0 / 2.0001).abs() < 1e-12);
        vn.step(&[0.0, 0.0], &[1.0, 1.0], &[false, false], &mut o, &mut r);
        assert_eq!(vn.returns(), &[1.0, 1.99]);
    }

    #[test]
    fn frozen_statistics_stay_and_rewards_pass_through() {
        let mut vn = two_envs();
        let mut o = [0.0f32; 2];
        vn.reset(&[1.0, 3.0], &mut o);
        let mut r = [0.0f32; 2];
        vn.step(&[2.0, 4.0], &[1.0, 2.0], &[false, false], &mut o, &mut r);
        let (obs0, ret0) = (vn.obs_stats().clone(), vn.return_stats().clone());
        vn.freeze();
        vn.reset(&[100.0, -100.0], &mut o);
        vn.step(&[7.0, 8.0], &[-3.0, 5.0], &[true, false], &mut o, &mut r);
        assert_eq!((vn.obs_stats(), vn.return_stats()), (&obs0, &ret0));
        assert_eq!(r, [-3.0, 5.0]);
        let mut want = [0.0f32; 2];
        vn.normalize_obs(&[7.0, 8.0], &mut want);
        assert_eq!(o, want);
        assert_ne!(o, [7.0, 8.0]);
    }
}

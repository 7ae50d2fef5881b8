//! Speed of one PPO update (SB3's `PPO.train`) on a collected Pendulum-v1 rollout, for the
//! chapter's two configs: A (8,192 samples, 10 epochs of minibatch 64 = 1,280 minibatch steps)
//! and B (20 epochs of 128 = 1,280 steps on twice the samples per step), and of one rollout
//! collection (2,048 lockstep steps of 4 envs). Elements per second are samples processed.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rlbook::deep::ppo::Ppo;
use rlbook::env::Pendulum;
use rlbook::reproductions::Scale;
use rlbook::reproductions::s13_08_2_ppo::Config;
use std::hint::black_box;

fn learner(config: usize) -> Ppo<Pendulum> {
    let rc = &Config::for_scale(Scale::Full).configs[config];
    let envs = (0..rc.ppo.n_envs).map(|_| Pendulum::new()).collect();
    Ppo::new(rc.ppo.clone(), envs, 0).unwrap()
}

fn update(c: &mut Criterion) {
    let mut group = c.benchmark_group("ppo_update");
    group.sample_size(10);
    for (i, name) in [(0, "config_A"), (1, "config_B")] {
        let mut ppo = learner(i);
        ppo.collect_rollout().unwrap();
        let cfg = ppo.config().clone();
        group.throughput(Throughput::Elements(
            (cfg.rollout_size() * cfg.n_epochs) as u64,
        ));
        // Each iteration trains again on the same rollout: the cost does not depend on the
        // parameters' values.
        group.bench_function(name, |b| b.iter(|| black_box(ppo.train().unwrap())));
    }
    group.finish();
}

fn rollout(c: &mut Criterion) {
    let mut group = c.benchmark_group("ppo_rollout");
    group.sample_size(10);
    let mut ppo = learner(0);
    group.throughput(Throughput::Elements(ppo.config().rollout_size() as u64));
    group.bench_function("n_steps_2048_x_4_envs", |b| {
        b.iter(|| black_box(ppo.collect_rollout().unwrap()))
    });
    group.finish();
}

criterion_group!(benches, update, rollout);
criterion_main!(benches);

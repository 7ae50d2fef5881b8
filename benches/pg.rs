//! Policy-gradient speed at the chapter's sizes: one REINFORCE update on Pendulum-v1 (4 × 300
//! environment steps with an actor forward each, then batched actor and critic passes over the
//! 1,200 steps, two AdamW steps) and one A2C episode on MountainCar-v0 (up to 200 steps with a
//! 2-256-256 forward each, then the batched update and an RMSprop step). Both include the
//! environment steps, as the chapter's loop does, so they compare with tools/peers/.

use criterion::{Criterion, criterion_group, criterion_main};
use rlbook::deep::a2c::{A2c, A2cConfig};
use rlbook::deep::reinforce::{Reinforce, ReinforceConfig};
use rlbook::rng;
use std::hint::black_box;
use std::time::Duration;

fn reinforce_update(c: &mut Criterion) {
    let mut group = c.benchmark_group("pg");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(5));
    for (name, fixed) in [
        ("reinforce_update_faithful", false),
        ("reinforce_update_corrected", true),
    ] {
        let cfg = ReinforceConfig {
            per_episode_returns: fixed,
            per_step_products: fixed,
            ..ReinforceConfig::chapter()
        };
        let mut l =
            Reinforce::new(&cfg, &mut rng::stream(0, "a"), &mut rng::stream(0, "c")).unwrap();
        let (mut e, mut p) = (rng::stream(0, "env"), rng::stream(0, "pi"));
        let mut u = 0u64;
        group.bench_function(name, |b| {
            b.iter(|| {
                l.collect(&mut e, &mut p).unwrap();
                u += 1;
                black_box(l.update(u).unwrap())
            })
        });
    }
    let mut l = A2c::new(&A2cConfig::chapter(), &mut rng::stream(0, "init")).unwrap();
    let (mut e, mut p) = (rng::stream(0, "env"), rng::stream(0, "pi"));
    let mut ep = 0u64;
    group.bench_function("a2c_episode_update", |b| {
        b.iter(|| {
            ep += 1;
            black_box(l.train_episode(ep, &mut e, &mut p).unwrap())
        })
    });
    group.finish();
}

criterion_group!(benches, reinforce_update);
criterion_main!(benches);

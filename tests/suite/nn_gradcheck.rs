//! Finite-difference checks of every layer, activation, loss and head of the network core, and
//! the determinism of training across thread counts.

use rand::RngExt;
use rlbook::nn::gradcheck::{max_relative_error, norm_relative_error, numeric_gradient};
use rlbook::nn::kernels::Accumulate;
use rlbook::nn::{Activation, Adam, AdamConfig, Mlp, Optimizer, Tape, loss};
use rlbook::rng;

/// Gradient errors this small mean the analytic gradient is right up to the central
/// difference's own error (truncation ~h² = 1e-12, cancellation ~1e-16·|L|/h = 1e-10, against
/// the floor of 1e-4 below which absolute error counts); a wrong term gives errors near 1.
const F64_TOL: f64 = 1e-6;
/// See [`F64_TOL`].
const FLOOR: f64 = 1e-4;

fn random_vec(n: usize, seed: u64, scale: f64) -> Vec<f64> {
    let mut r = rng::stream(seed, "gradcheck");
    (0..n)
        .map(|_| scale * (2.0 * r.random::<f64>() - 1.0))
        .collect()
}

/// L = Σ c ⊙ net(x) for fixed weights c, so that dL/dout = c.
fn check_net(
    sizes: &[usize],
    hidden: Activation,
    output: Activation,
    batch: usize,
    accumulate: Accumulate,
) -> (f64, f64) {
    let mut net: Mlp<f64> = Mlp::torch_default(sizes, hidden, output, &mut rng::stream(11, "init"))
        .unwrap()
        .with_accumulate(accumulate);
    let x = random_vec(batch * sizes[0], 12, 1.5);
    let c = random_vec(batch * net.outputs(), 13, 1.0);
    let mut tape = Tape::new();
    net.forward(&x, batch, &mut tape);
    let mut grads = vec![0.0; net.n_params()];
    let mut dx = vec![0.0; x.len()];
    net.backward(&mut tape, &c, &mut grads, Some(&mut dx));

    let p0 = net.params().to_vec();
    let loss_of = |net: &Mlp<f64>, x: &[f64], tape: &mut Tape<f64>| -> f64 {
        net.forward(x, batch, tape)
            .iter()
            .zip(&c)
            .map(|(o, c)| o * c)
            .sum()
    };
    let mut t2 = Tape::new();
    let mut probe = net.clone();
    let num = numeric_gradient(&p0, 1e-6, |p| {
        probe.params_mut().copy_from_slice(p);
        loss_of(&probe, &x, &mut t2)
    });
    let param_err = max_relative_error(&grads, &num, FLOOR);
    net.params_mut().copy_from_slice(&p0);
    let num_x = numeric_gradient(&x, 1e-6, |xp| loss_of(&net, xp, &mut t2));
    let input_err = max_relative_error(&dx, &num_x, FLOOR);
    (param_err, input_err)
}

#[test]
fn dense_layers_with_every_activation_pass_the_f64_gradient_check() {
    for (hidden, output) in [
        (Activation::Relu, Activation::Identity),
        (Activation::Tanh, Activation::Identity),
        (Activation::Tanh, Activation::Tanh),
        (Activation::Relu, Activation::Relu),
        (Activation::Identity, Activation::Identity),
    ] {
        // Widths above and below the 16-column tile, odd batch: every kernel path, with both
        // accumulations (the fused one tiles rows by four).
        for acc in [Accumulate::Separate, Accumulate::Fused] {
            let (pe, ie) = check_net(&[5, 19, 17, 3], hidden, output, 5, acc);
            println!("{hidden:?}/{output:?}/{acc:?}: params {pe:.2e}, inputs {ie:.2e}");
            assert!(
                pe < F64_TOL && ie < F64_TOL,
                "{hidden:?}/{output:?}/{acc:?}: {pe:e} {ie:e}"
            );
        }
    }
}

#[test]
fn the_dqn_shape_passes_the_gradient_check_in_f32_with_a_stated_tolerance() {
    // f32 central differences: larger steps cross ReLU kinks (h = 1e-2 gives 6e-2), smaller
    // ones drown in f32 rounding of the loss (h = 1e-5 gives 2e-2); h = 1e-4 is the best
    // measured (2e-3). Norm-wise, with 5e-3 as the stated tolerance (a wrong term gives ~1).
    let sizes = [4, 64, 64, 2];
    let mut net: Mlp<f32> = Mlp::torch_default(
        &sizes,
        Activation::Relu,
        Activation::Identity,
        &mut rng::stream(3, "init"),
    )
    .unwrap();
    let batch = 8;
    let x: Vec<f32> = random_vec(batch * 4, 4, 1.0)
        .iter()
        .map(|&v| v as f32)
        .collect();
    let t: Vec<f32> = random_vec(batch * 2, 5, 1.0)
        .iter()
        .map(|&v| v as f32)
        .collect();
    let mut tape = Tape::new();
    let out = net.forward(&x, batch, &mut tape).to_vec();
    let mut dout = vec![0.0f32; out.len()];
    loss::mse(&out, &t, &mut dout);
    let mut grads = vec![0.0f32; net.n_params()];
    net.backward(&mut tape, &dout, &mut grads, None);
    let p0: Vec<f64> = net.params().iter().map(|&v| f64::from(v)).collect();
    let g: Vec<f64> = grads.iter().map(|&v| f64::from(v)).collect();
    let mut scratch = vec![0.0f32; out.len()];
    let num = numeric_gradient(&p0, 1e-4, |p| {
        for (d, s) in net.params_mut().iter_mut().zip(p) {
            *d = *s as f32;
        }
        let o = net.forward(&x, batch, &mut tape).to_vec();
        loss::mse(&o, &t, &mut scratch)
    });
    let err = norm_relative_error(&g, &num);
    println!("f32 4-64-64-2 ReLU + MSE: norm-wise {err:.2e}");
    assert!(err < 5e-3, "{err:e}");
}

fn check_loss(f: impl Fn(&[f64], &[f64], &mut [f64]) -> f64) -> f64 {
    // Differences spread over [−3, 3] so that Huber's both branches are exercised.
    let p = random_vec(40, 21, 3.0);
    let t = random_vec(40, 22, 0.2);
    let mut g = vec![0.0; 40];
    f(&p, &t, &mut g);
    let mut scratch = vec![0.0; 40];
    let num = numeric_gradient(&p, 1e-6, |pp| f(pp, &t, &mut scratch));
    max_relative_error(&g, &num, FLOOR)
}

#[test]
fn losses_pass_the_gradient_check() {
    let mse = check_loss(loss::mse);
    let huber1 = check_loss(|p, t, g| loss::huber(p, t, 1.0, g));
    let huber_half = check_loss(|p, t, g| loss::huber(p, t, 0.5, g));
    println!("mse {mse:.2e}, huber(1) {huber1:.2e}, huber(0.5) {huber_half:.2e}");
    assert!(mse < F64_TOL && huber1 < F64_TOL && huber_half < F64_TOL);
    // Values: the mean of the per-element formulas.
    let mut g = [0.0; 2];
    assert_eq!(loss::mse(&[1.0, -1.0], &[0.0, 1.0], &mut g), 2.5);
    assert_eq!(g, [1.0, -2.0]);
    assert_eq!(
        loss::huber(&[0.5, 3.0], &[0.0, 0.0], 1.0, &mut g),
        (0.125 + 2.5) / 2.0
    );
    assert_eq!(g, [0.25, 0.5]);
}

#[test]
fn the_dueling_head_passes_the_gradient_check() {
    let (batch, k) = (3, 4);
    let head = random_vec(batch * (k + 1), 31, 2.0);
    let c = random_vec(batch * k, 32, 1.0);
    let mut dq = vec![0.0; batch * k];
    dq.copy_from_slice(&c);
    let mut dhead = vec![0.0; head.len()];
    loss::dueling_backward(&dq, batch, k, &mut dhead);
    let mut q = vec![0.0; batch * k];
    let num = numeric_gradient(&head, 1e-6, |h| {
        loss::dueling_forward(h, batch, k, &mut q);
        q.iter().zip(&c).map(|(a, b)| a * b).sum()
    });
    let err = max_relative_error(&dhead, &num, FLOOR);
    println!("dueling {err:.2e}");
    assert!(err < F64_TOL, "{err:e}");
    // The advantages are centred: Q − V sums to zero over actions.
    loss::dueling_forward(&head, batch, k, &mut q);
    for b in 0..batch {
        let s: f64 = (0..k).map(|a| q[b * k + a] - head[b * (k + 1)]).sum();
        assert!(s.abs() < 1e-12);
    }
}

/// A short regression run: returns the final parameters' bits.
fn train(seed: u64) -> Vec<u32> {
    let mut net: Mlp<f32> = Mlp::torch_default(
        &[4, 64, 64, 2],
        Activation::Relu,
        Activation::Identity,
        &mut rng::stream(seed, "init"),
    )
    .unwrap();
    let mut opt = Adam::new(net.n_params(), AdamConfig::adam(1e-3)).unwrap();
    let mut data = rng::stream(seed, "data");
    let mut tape = Tape::new();
    let mut grads = vec![0.0f32; net.n_params()];
    let mut dout = vec![0.0f32; 128];
    for _ in 0..20 {
        let x: Vec<f32> = (0..256).map(|_| data.random::<f32>() - 0.5).collect();
        let t: Vec<f32> = x
            .chunks(4)
            .flat_map(|r| [r[0] + r[1], r[2] * r[3]])
            .collect();
        let out = net.forward(&x, 64, &mut tape).to_vec();
        loss::mse(&out, &t, &mut dout);
        grads.fill(0.0);
        net.backward(&mut tape, &dout, &mut grads, None);
        let p = net.params_mut();
        opt.step(p, &grads).unwrap();
    }
    net.params().iter().map(|v| v.to_bits()).collect()
}

#[test]
fn the_same_seed_gives_the_same_bits_with_one_thread_or_two() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| rlbook::seeds::run_parallel(7, 4, |_, seed| Ok(train(seed)), || {}))
            .unwrap()
    };
    let one = run(1);
    let two = run(2);
    assert_eq!(one, two);
    assert_ne!(one[0], one[1], "different seeds must train differently");
    assert_eq!(one[2], train(9), "run 2 of base seed 7 is seed 9");
}

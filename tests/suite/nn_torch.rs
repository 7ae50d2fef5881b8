//! The network core against PyTorch itself: a 3-8-8-2 MLP (Tanh and ReLU) trained for ten MSE
//! steps with each optimiser, from the same initial weights, recorded by
//! `tools/make_nn_fixture.py` in `tests/fixtures/nn_torch.json`.
//!
//! Bits cannot agree (PyTorch's matrix kernels sum in another order and may fuse multiply-adds),
//! so the check is a tolerance: after ten steps every parameter within 5e-6 of PyTorch's (the
//! largest difference measured is 5e-7), every loss within 1e-5 relative. A wrong update rule (a missing bias correction, eps inside the
//! square root, coupled instead of decoupled decay) moves parameters by ~1e-3 per step.

use rlbook::nn::{
    Activation, Adam, AdamConfig, Mlp, Optimizer, RmsProp, RmsPropConfig, Tape, clip_grad_norm,
    loss,
};
use serde_json::Value;

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn optimizer(name: &str, n: usize) -> Box<dyn Optimizer> {
    match name {
        "adam" => Box::new(Adam::new(n, AdamConfig::adam(1e-2)).unwrap()),
        "adamw" => Box::new(Adam::new(n, AdamConfig::adamw(1e-2)).unwrap()),
        "adam_l2_eps" => Box::new(
            Adam::new(
                n,
                AdamConfig {
                    weight_decay: 0.1,
                    ..AdamConfig::adam(1e-2).with_eps(1e-5)
                },
            )
            .unwrap(),
        ),
        "rmsprop" => Box::new(RmsProp::new(n, RmsPropConfig::rmsprop(1e-2)).unwrap()),
        "rmsprop_centered_momentum" => Box::new(
            RmsProp::new(
                n,
                RmsPropConfig {
                    alpha: 0.9,
                    eps: 1e-5,
                    momentum: 0.9,
                    centered: true,
                    weight_decay: 0.01,
                    ..RmsPropConfig::rmsprop(1e-2)
                },
            )
            .unwrap(),
        ),
        other => panic!("unknown optimiser {other} in the fixture"),
    }
}

fn torch_params(layers: &Value, sizes: &[usize]) -> Vec<f64> {
    // Into rlbook's layout: per layer the weights input-major, then the biases.
    let mut out = Vec::new();
    for (l, layer) in layers.as_array().unwrap().iter().enumerate() {
        let (i_n, o_n) = (sizes[l], sizes[l + 1]);
        let w = floats(&layer["weight"]);
        for i in 0..i_n {
            for o in 0..o_n {
                out.push(w[o * i_n + i]);
            }
        }
        out.extend(floats(&layer["bias"]));
    }
    out
}

#[test]
fn training_matches_pytorch_for_every_optimiser() {
    let text = std::fs::read_to_string("tests/fixtures/nn_torch.json").unwrap();
    let fx: Value = serde_json::from_str(&text).unwrap();
    let sizes: Vec<usize> = floats(&fx["sizes"]).iter().map(|&v| v as usize).collect();
    let batch = fx["batch"].as_u64().unwrap() as usize;
    let x: Vec<f32> = floats(&fx["x"]).iter().map(|&v| v as f32).collect();
    let t: Vec<f32> = floats(&fx["t"]).iter().map(|&v| v as f32).collect();
    let mut worst = 0.0f64;
    for case in fx["cases"].as_array().unwrap() {
        let act = match case["activation"].as_str().unwrap() {
            "tanh" => Activation::Tanh,
            _ => Activation::Relu,
        };
        let name = case["optimizer"].as_str().unwrap();
        let mut net: Mlp<f32> = Mlp::new(&sizes, act, Activation::Identity).unwrap();
        for (l, layer) in case["init"].as_array().unwrap().iter().enumerate() {
            net.set_layer_torch(l, &floats(&layer["weight"]), &floats(&layer["bias"]))
                .unwrap();
        }
        let mut opt = optimizer(name, net.n_params());
        let clip = case["clip"].as_f64();
        let mut tape = Tape::new();
        let mut grads = vec![0.0f32; net.n_params()];
        let mut dout = vec![0.0f32; t.len()];
        for (k, step) in case["steps"].as_array().unwrap().iter().enumerate() {
            let out = net.forward(&x, batch, &mut tape).to_vec();
            let l = loss::mse(&out, &t, &mut dout);
            let want_loss = step["loss"].as_f64().unwrap();
            assert!(
                (l - want_loss).abs() <= 1e-5 * want_loss.abs(),
                "{name}/{act:?} step {k}: loss {l} vs {want_loss}"
            );
            grads.fill(0.0);
            net.backward(&mut tape, &dout, &mut grads, None);
            if let Some(c) = clip {
                let norm = clip_grad_norm(&mut [&mut grads[..]], c).unwrap();
                let want = step["grad_norm"].as_f64().unwrap();
                assert!(
                    (norm - want).abs() <= 1e-5 * want,
                    "{name} step {k}: norm {norm} vs {want}"
                );
            }
            opt.step(net.params_mut(), &grads).unwrap();
            let want = torch_params(&step["params"], &sizes);
            let err = net
                .params()
                .iter()
                .zip(&want)
                .map(|(a, b)| (f64::from(*a) - b).abs())
                .fold(0.0, f64::max);
            worst = worst.max(err);
            assert!(err < 5e-6, "{name}/{act:?} step {k}: max |Δθ| = {err:e}");
        }
    }
    println!("largest parameter difference from PyTorch over all cases and steps: {worst:.2e}");
}

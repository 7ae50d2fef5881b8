//! Multi-layer perceptrons: dense layers with an activation each, batched forward and explicit
//! backward passes over flat parameter and gradient slices.

use super::aligned::Aligned;
use super::kernels::{Accumulate, Start, gemm_at_acc, gemm_from, transpose};
use super::{Scalar, init};
use crate::cost::Elementwise;
use crate::rng::Rng;
use crate::{Error, Result};

/// The nonlinearity applied after a dense layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Activation {
    /// y = x (output layers).
    Identity,
    /// y = max(x, 0); the derivative at exactly 0 is 0, as in PyTorch.
    Relu,
    /// y = tanh(x) through [`crate::math`].
    Tanh,
}

impl Activation {
    #[inline]
    fn apply<T: Scalar>(self, x: T) -> T {
        match self {
            Activation::Identity => x,
            Activation::Relu => {
                if x > T::ZERO {
                    x
                } else {
                    T::ZERO
                }
            }
            Activation::Tanh => x.tanh(),
        }
    }

    /// dL/dx from dL/dy and the output y (all three activations' derivatives are functions of
    /// the output, so the tape keeps outputs only).
    #[inline]
    fn backward<T: Scalar>(self, y: T, dy: T) -> T {
        match self {
            Activation::Identity => dy,
            Activation::Relu => {
                if y > T::ZERO {
                    dy
                } else {
                    T::ZERO
                }
            }
            // PyTorch's tanh_backward: dy · (1 − y²).
            Activation::Tanh => dy * (T::ONE - y * y),
        }
    }
}

/// Shape and parameter offsets of one dense layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layer {
    /// Input width.
    pub inputs: usize,
    /// Output width.
    pub outputs: usize,
    /// Activation after the affine map.
    pub activation: Activation,
    /// Offset of the weights in the parameter vector; stored input-major (`inputs × outputs`,
    /// the transpose of PyTorch's `weight`), so that element `[i][o]` is at `w + i·outputs + o`.
    pub w: usize,
    /// Offset of the `outputs` biases, directly after the weights.
    pub b: usize,
}

/// A multi-layer perceptron whose parameters live in one flat vector (so optimisers and
/// clipping work on plain slices).
#[derive(Debug, Clone, PartialEq)]
pub struct Mlp<T: Scalar = f32> {
    layers: Vec<Layer>,
    /// On a cache-line boundary ([`super::aligned`]): the per-step forward passes stream the
    /// weights in vector loads.
    params: Aligned<T>,
    accumulate: Accumulate,
}

/// The activations of one forward pass, kept for the backward pass, plus scratch buffers.
/// Reusing one tape across calls avoids all allocation after the first.
#[derive(Debug, Clone, Default)]
pub struct Tape<T: Scalar = f32> {
    batch: usize,
    /// `acts[0]` is the input, `acts[l + 1]` the output of layer `l` (after its activation).
    acts: Vec<Vec<T>>,
    /// The backward pass's error signal and its next layer's, and the weights transposed:
    /// right operands of its products, on cache-line boundaries ([`super::aligned`]).
    delta: Aligned<T>,
    delta_prev: Aligned<T>,
    wt: Aligned<T>,
    /// `batch` ones: the bias gradient is the product 1ᵀ·δ.
    ones: Vec<T>,
}

impl<T: Scalar> Tape<T> {
    /// An empty tape.
    pub fn new() -> Self {
        Tape {
            batch: 0,
            acts: Vec::new(),
            delta: Aligned::default(),
            delta_prev: Aligned::default(),
            wt: Aligned::default(),
            ones: Vec::new(),
        }
    }

    /// The network output of the last forward pass (`batch × outputs`, row-major).
    pub fn output(&self) -> &[T] {
        self.acts.last().map(Vec::as_slice).unwrap_or(&[])
    }

    /// The batch size of the last forward pass.
    pub fn batch(&self) -> usize {
        self.batch
    }

    /// Forgets the recorded rows (keeping the buffers), so that [`Tape::append`] starts a new
    /// batch.
    pub fn clear(&mut self) {
        self.batch = 0;
        self.acts.iter_mut().for_each(Vec::clear);
    }

    /// Appends the rows of the forward pass recorded on `other` (by the same network, with
    /// the same parameters) after this tape's rows, so that [`Mlp::backward`] sees one batch.
    ///
    /// The result has the same bits as one [`Mlp::forward`] over all the rows: each output of
    /// a product is summed in an order fixed by the layer's shape, never by the batch size
    /// (see [`gemm_from`]), and the activations act element by element. A rollout that runs
    /// the network one step at a time can so keep its activations for the update instead of
    /// recomputing them.
    ///
    /// # Panics
    /// If the tapes hold forward passes of networks with different numbers of layers.
    pub fn append(&mut self, other: &Tape<T>) {
        if self.batch == 0 {
            self.acts.resize_with(other.acts.len(), Vec::new);
            self.acts.iter_mut().for_each(Vec::clear);
        }
        assert_eq!(self.acts.len(), other.acts.len(), "append: another network");
        for (mine, theirs) in self.acts.iter_mut().zip(&other.acts) {
            mine.extend_from_slice(theirs);
        }
        self.batch += other.batch;
    }

    /// Makes this tape hold `rows` rows of the network whose forward pass `like` recorded,
    /// every value zero, for [`Tape::put_row`] to fill in any order.
    ///
    /// # Panics
    /// If `like` holds no rows.
    pub fn zeroed_like(&mut self, like: &Tape<T>, rows: usize) {
        assert!(like.batch > 0, "zeroed_like: an empty tape");
        self.acts.resize_with(like.acts.len(), Vec::new);
        for (mine, theirs) in self.acts.iter_mut().zip(&like.acts) {
            mine.clear();
            mine.resize(rows * (theirs.len() / like.batch), T::ZERO);
        }
        self.batch = rows;
    }

    /// Copies row `from` of the forward pass recorded on `other` into row `to` of this tape,
    /// which [`Tape::zeroed_like`] shaped. Like [`Tape::append`], the rows so gathered have the
    /// bits of one forward pass over them in their new order: a rollout that steps several
    /// episodes together can lay its rows out episode after episode.
    ///
    /// # Panics
    /// If either row is out of range or the tapes are of different networks.
    pub fn put_row(&mut self, to: usize, other: &Tape<T>, from: usize) {
        assert!(
            to < self.batch && from < other.batch && self.acts.len() == other.acts.len(),
            "put_row: row {to} of {} from row {from} of {}",
            self.batch,
            other.batch
        );
        for (mine, theirs) in self.acts.iter_mut().zip(&other.acts) {
            let w = theirs.len() / other.batch;
            assert_eq!(mine.len(), self.batch * w, "put_row: another network");
            mine[to * w..(to + 1) * w].copy_from_slice(&theirs[from * w..(from + 1) * w]);
        }
    }
}

impl<T: Scalar> Mlp<T> {
    /// A network with layer widths `sizes` (input first, at least two entries, all positive),
    /// `hidden` after every layer but the last and `output` after the last; parameters zero.
    pub fn new(sizes: &[usize], hidden: Activation, output: Activation) -> Result<Self> {
        if sizes.len() < 2 || sizes.contains(&0) {
            return Err(Error::InvalidConfig {
                field: "mlp sizes",
                reason: format!("need at least two positive widths, got {sizes:?}"),
            });
        }
        let mut layers = Vec::with_capacity(sizes.len() - 1);
        let mut offset = 0;
        for (l, pair) in sizes.windows(2).enumerate() {
            let (inputs, outputs) = (pair[0], pair[1]);
            let activation = if l + 2 == sizes.len() { output } else { hidden };
            layers.push(Layer {
                inputs,
                outputs,
                activation,
                w: offset,
                b: offset + inputs * outputs,
            });
            offset += inputs * outputs + outputs;
        }
        Ok(Mlp {
            layers,
            params: Aligned::filled(T::ZERO, offset),
            accumulate: Accumulate::Separate,
        })
    }

    /// The same network with its matrix products accumulated as `accumulate` says (the
    /// default is [`Accumulate::Separate`]); the forward and backward passes both use it.
    pub fn with_accumulate(mut self, accumulate: Accumulate) -> Self {
        self.accumulate = accumulate;
        self
    }

    /// How the matrix products of the passes add their terms.
    pub fn accumulate(&self) -> Accumulate {
        self.accumulate
    }

    /// [`Mlp::new`] with PyTorch's default `nn.Linear` initialisation of every layer, layer by
    /// layer from `rng` (see [`init::torch_linear`]).
    pub fn torch_default(
        sizes: &[usize],
        hidden: Activation,
        output: Activation,
        rng: &mut Rng,
    ) -> Result<Self> {
        let mut net = Self::new(sizes, hidden, output)?;
        for l in 0..net.layers.len() {
            let Layer {
                inputs, outputs, ..
            } = net.layers[l];
            let (w, b) = init::torch_linear(outputs, inputs, rng);
            net.set_layer_torch(l, &w, &b)?;
        }
        Ok(net)
    }

    /// [`Mlp::new`] with orthogonal weights (`gains[l]` for layer `l`, see [`init::orthogonal`])
    /// and zero biases, as stable-baselines3 initialises its policies.
    pub fn orthogonal(
        sizes: &[usize],
        hidden: Activation,
        output: Activation,
        gains: &[f64],
        rng: &mut Rng,
    ) -> Result<Self> {
        let mut net = Self::new(sizes, hidden, output)?;
        if gains.len() != net.layers.len() || gains.iter().any(|g| !g.is_finite()) {
            return Err(Error::InvalidConfig {
                field: "orthogonal gains",
                reason: format!(
                    "need one finite gain per layer ({}), got {gains:?}",
                    net.layers.len()
                ),
            });
        }
        for l in 0..net.layers.len() {
            let Layer {
                inputs, outputs, ..
            } = net.layers[l];
            let w = init::orthogonal(outputs, inputs, gains[l], rng);
            net.set_layer_torch(l, &w, &vec![0.0; outputs])?;
        }
        Ok(net)
    }

    /// Sets layer `l` from a PyTorch-layout weight (`outputs × inputs`, row-major) and bias.
    pub fn set_layer_torch(&mut self, l: usize, weight: &[f64], bias: &[f64]) -> Result<()> {
        let layer = *self.layers.get(l).ok_or_else(|| Error::InvalidConfig {
            field: "layer",
            reason: format!("layer {l} of {}", self.layers.len()),
        })?;
        if weight.len() != layer.inputs * layer.outputs || bias.len() != layer.outputs {
            return Err(Error::InvalidConfig {
                field: "layer parameters",
                reason: format!(
                    "layer {l} is {}x{}: got {} weights and {} biases",
                    layer.outputs,
                    layer.inputs,
                    weight.len(),
                    bias.len()
                ),
            });
        }
        for o in 0..layer.outputs {
            for i in 0..layer.inputs {
                self.params[layer.w + i * layer.outputs + o] =
                    T::from_f64(weight[o * layer.inputs + i]);
            }
            self.params[layer.b + o] = T::from_f64(bias[o]);
        }
        Ok(())
    }

    /// The layers, input side first.
    pub fn layers(&self) -> &[Layer] {
        &self.layers
    }

    /// Input width.
    pub fn inputs(&self) -> usize {
        self.layers[0].inputs
    }

    /// Output width.
    pub fn outputs(&self) -> usize {
        self.layers[self.layers.len() - 1].outputs
    }

    /// All parameters, layer by layer (weights input-major, then biases).
    pub fn params(&self) -> &[T] {
        &self.params
    }

    /// Mutable parameters (for optimisers).
    pub fn params_mut(&mut self) -> &mut [T] {
        &mut self.params
    }

    /// Number of parameters.
    pub fn n_params(&self) -> usize {
        self.params.len()
    }

    /// Copies all parameters from `other` (a hard target-network update). Fails if the
    /// architectures differ.
    pub fn copy_from(&mut self, other: &Mlp<T>) -> Result<()> {
        if self.layers != other.layers {
            return Err(Error::InvalidConfig {
                field: "copy_from",
                reason: "the networks have different architectures".to_string(),
            });
        }
        self.params.copy_from_slice(&other.params);
        Ok(())
    }

    /// Forward pass of `batch` rows of `x` (`batch × inputs`, row-major), recorded on `tape`;
    /// returns the output (`batch × outputs`).
    ///
    /// Each output is `bias + Σ_i x_i·w_io`, then the activation; the sum runs in increasing
    /// `i`, or for a layer of one output in eight interleaved partial sums
    /// ([`gemm_from`]'s order).
    ///
    /// # Panics
    /// If `x.len() != batch · inputs` (a shape bug in the caller).
    pub fn forward<'t>(&self, x: &[T], batch: usize, tape: &'t mut Tape<T>) -> &'t [T] {
        assert_eq!(x.len(), batch * self.inputs(), "forward: input shape");
        tape.batch = batch;
        tape.acts.resize_with(self.layers.len() + 1, Vec::new);
        tape.acts[0].clear();
        tape.acts[0].extend_from_slice(x);
        for (l, layer) in self.layers.iter().enumerate() {
            let (before, after) = tape.acts.split_at_mut(l + 1);
            let input = &before[l];
            let out = &mut after[0];
            // Every element is overwritten; resizing only writes when the batch grows.
            out.resize(batch * layer.outputs, T::ZERO);
            let bias = &self.params[layer.b..layer.b + layer.outputs];
            let w = &self.params[layer.w..layer.b];
            gemm_from(
                self.accumulate,
                Start::Row(bias),
                batch,
                layer.inputs,
                layer.outputs,
                input,
                w,
                out,
            );
            activate(layer.activation, out);
        }
        tape.output()
    }

    /// Backward pass for the forward pass recorded on `tape`: given `dout` = dL/d(output)
    /// (`batch × outputs`), **adds** dL/dθ into `grads` (same layout as [`Mlp::params`]) and, if
    /// `dinput` is given, writes dL/d(input) into it (`batch × inputs`).
    ///
    /// Orders: the weight gradient `[i][o]` adds `x_bi·δ_bo` for `b = 0, 1, …` onto its current
    /// value; the bias gradient likewise, except that a layer of one output sums
    /// over `b` in [`gemm_from`]'s eight partial sums; the input gradient `[b][i]` sums
    /// `δ_bo·w_io` for `o = 0, 1, …` from zero (in the partial sums, for one input).
    ///
    /// # Panics
    /// On shape mismatches (a bug in the caller), or if `tape` holds no forward pass of this
    /// network.
    pub fn backward(
        &self,
        tape: &mut Tape<T>,
        dout: &[T],
        grads: &mut [T],
        dinput: Option<&mut [T]>,
    ) {
        let batch = tape.batch;
        assert_eq!(tape.acts.len(), self.layers.len() + 1, "backward: no tape");
        assert_eq!(dout.len(), batch * self.outputs(), "backward: dout shape");
        assert_eq!(grads.len(), self.params.len(), "backward: grads shape");
        if let Some(d) = dinput.as_deref() {
            assert_eq!(d.len(), batch * self.inputs(), "backward: dinput shape");
        }
        let mut delta = std::mem::take(&mut tape.delta);
        let mut prev = std::mem::take(&mut tape.delta_prev);
        delta.clear();
        delta.extend_from_slice(dout);
        for l in (0..self.layers.len()).rev() {
            let layer = self.layers[l];
            let y = &tape.acts[l + 1];
            activation_grad(layer.activation, y, &mut delta);
            let x = &tape.acts[l];
            let (gw, gb) = grads[layer.w..layer.b + layer.outputs].split_at_mut(layer.b - layer.w);
            // dW[i][o] += Σ_b x[b][i] δ[b][o]: the kernel reads x as xᵀ, so that the sum runs
            // over b in order and outputs o vectorise.
            gemm_at_acc(
                self.accumulate,
                layer.inputs,
                batch,
                layer.outputs,
                x,
                &delta,
                gw,
            );
            // db[o] += Σ_b δ[b][o] as the product 1ᵀ·δ: each term 1·δ is exact, so this is
            // a plain sum over b (fused or not) in the product's order, with the sums held in
            // registers across the rows instead of stored and reloaded for each row.
            tape.ones.resize(batch, T::ONE);
            gemm_from(
                self.accumulate,
                Start::Current,
                1,
                batch,
                layer.outputs,
                &tape.ones,
                &delta,
                gb,
            );
            let need_dx = l > 0 || dinput.is_some();
            if need_dx {
                // Both are overwritten whole below (the product starts from zero).
                prev.resize_to_overwrite(batch * layer.inputs, T::ZERO);
                // dx[b][i] = Σ_o δ[b][o] w[i][o], summed over o in the product's order: the
                // same kernel on the weights transposed to output-major (PyTorch's layout).
                tape.wt
                    .resize_to_overwrite(layer.inputs * layer.outputs, T::ZERO);
                transpose(
                    &self.params[layer.w..layer.b],
                    layer.inputs,
                    layer.outputs,
                    &mut tape.wt,
                );
                gemm_from(
                    self.accumulate,
                    Start::Zero,
                    batch,
                    layer.outputs,
                    layer.inputs,
                    &delta,
                    &tape.wt,
                    &mut prev,
                );
                std::mem::swap(&mut delta, &mut prev);
            }
        }
        if let Some(d) = dinput {
            d.copy_from_slice(&delta);
        }
        tape.delta = delta;
        tape.delta_prev = prev;
    }

    /// Greedy action of one observation: the index of the largest output, the first on ties
    /// (as `torch.argmax`). Uses `tape` as scratch.
    pub fn argmax(&self, x: &[T], tape: &mut Tape<T>) -> usize {
        argmax(self.forward(x, 1, tape))
    }
}

/// Applies `activation` to every element of `out` in place, counting the elements for the
/// open cost account ([`crate::cost::add_elements`]). One loop per activation, so that each
/// vectorises (tanh is branch-free).
pub(crate) fn activate<T: Scalar>(activation: Activation, out: &mut [T]) {
    match activation {
        Activation::Identity => {}
        Activation::Relu => {
            crate::cost::add_elements(Elementwise::Relu, out.len() as u64);
            out.iter_mut().for_each(|v| *v = Activation::Relu.apply(*v));
        }
        Activation::Tanh => {
            crate::cost::add_elements(Elementwise::Tanh, out.len() as u64);
            T::tanh_in_place(out);
        }
    }
}

/// Turns `delta` = dL/d(output of `activation`) into dL/d(its input) in place, given the
/// activation's outputs `y`, counting the elements for the open cost account.
pub(crate) fn activation_grad<T: Scalar>(activation: Activation, y: &[T], delta: &mut [T]) {
    let n = delta.len().min(y.len()) as u64;
    // One loop per activation, as in the forward pass.
    match activation {
        Activation::Identity => {}
        Activation::Relu => {
            crate::cost::add_elements(Elementwise::ReluGrad, n);
            for (d, &yv) in delta.iter_mut().zip(y) {
                *d = Activation::Relu.backward(yv, *d);
            }
        }
        Activation::Tanh => {
            crate::cost::add_elements(Elementwise::TanhGrad, n);
            for (d, &yv) in delta.iter_mut().zip(y) {
                *d = Activation::Tanh.backward(yv, *d);
            }
        }
    }
}

/// Index of the largest value, the first among equals (as `torch.argmax`; a NaN is never chosen
/// over a number, which the callers' finiteness checks make moot).
pub fn argmax<T: Scalar>(xs: &[T]) -> usize {
    let mut best = 0;
    for (i, &v) in xs.iter().enumerate() {
        if v > xs[best] {
            best = i;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::kernels::Accumulate;
    use crate::rng;

    #[test]
    fn rows_appended_one_at_a_time_are_the_batch_forward_pass() {
        // Widths that take the register tiles, the columns after them and the narrow one-output
        // sums; both accumulations and all three activations.
        let nets = [
            (&[3, 40, 40, 2][..], Activation::Relu, Activation::Identity),
            (&[2, 33, 1][..], Activation::Tanh, Activation::Identity),
            (&[5, 16, 3][..], Activation::Relu, Activation::Tanh),
        ];
        for (sizes, hidden, output) in nets {
            for acc in [Accumulate::Fused, Accumulate::Separate] {
                let net =
                    Mlp::<f32>::torch_default(sizes, hidden, output, &mut rng::stream(3, "w"))
                        .unwrap()
                        .with_accumulate(acc);
                let batch = 17;
                let x: Vec<f32> = (0..batch * sizes[0])
                    .map(|i| ((i * 29 % 23) as f32 - 11.0) / 7.0)
                    .collect();
                let (mut whole, mut step, mut rows) = (Tape::new(), Tape::new(), Tape::new());
                let want = net.forward(&x, batch, &mut whole).to_vec();
                // A stale batch first: `clear` must forget it.
                net.forward(&x[..2 * sizes[0]], 2, &mut rows);
                rows.clear();
                for row in x.chunks_exact(sizes[0]) {
                    net.forward(row, 1, &mut step);
                    rows.append(&step);
                }
                assert_eq!(rows.batch(), batch);
                let bits = |v: &[f32]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(rows.output()), bits(&want), "{sizes:?} {acc:?}");
                let dout: Vec<f32> = (0..want.len()).map(|i| (i % 5) as f32 - 2.0).collect();
                let (mut g_whole, mut g_rows) =
                    (vec![0.0; net.n_params()], vec![0.0; net.n_params()]);
                net.backward(&mut whole, &dout, &mut g_whole, None);
                net.backward(&mut rows, &dout, &mut g_rows, None);
                assert_eq!(bits(&g_rows), bits(&g_whole), "{sizes:?} {acc:?}");
                assert!(g_whole.iter().any(|&g| g != 0.0));
            }
        }
    }
}

//! A small neural-network kit on `nalgebra` for the deep baselines: dense layers, tanh / ReLU,
//! softmax and its losses, hand-written backward passes, and Adam with PyTorch's update rule.
//!
//! Everything is `f64` and single-sample; minibatches accumulate gradients sample by sample, so
//! results do not depend on any BLAS threading. Forward and backward passes write into buffers
//! allocated once with the network.

use nalgebra::{DMatrix, DVector};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Hidden-layer nonlinearity.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Activation {
    /// `tanh(x)` (Stable-Baselines3's default for on-policy MLPs).
    Tanh,
    /// `max(0, x)` (Stable-Baselines3's default for DQN).
    Relu,
}

impl Activation {
    fn apply(self, x: f64) -> f64 {
        match self {
            Activation::Tanh => x.tanh(),
            Activation::Relu => x.max(0.0),
        }
    }

    /// Derivative expressed through the output `y = f(x)` (and `x` for ReLU).
    fn derivative(self, x: f64, y: f64) -> f64 {
        match self {
            Activation::Tanh => 1.0 - y * y,
            Activation::Relu => {
                if x > 0.0 {
                    1.0
                } else {
                    0.0
                }
            }
        }
    }
}

/// A fully connected layer `y = W x + b`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Dense {
    /// Weights, `outputs x inputs`.
    pub w: DMatrix<f64>,
    /// Biases.
    pub b: DVector<f64>,
}

impl Dense {
    /// PyTorch's default `nn.Linear` initialisation: weights and biases uniform in
    /// `[-1/sqrt(inputs), 1/sqrt(inputs)]`, scaled by `gain`.
    pub(crate) fn new(inputs: usize, outputs: usize, gain: f64, rng: &mut ChaCha8Rng) -> Dense {
        let bound = gain / (inputs as f64).sqrt();
        Dense {
            w: DMatrix::from_fn(outputs, inputs, |_, _| rng.random_range(-bound..bound)),
            b: DVector::from_fn(outputs, |_, _| rng.random_range(-bound..bound)),
        }
    }

    /// `y = W x + b`, written into `y`.
    pub(crate) fn forward(&self, x: &DVector<f64>, y: &mut DVector<f64>) {
        y.copy_from(&self.b);
        y.gemv(1.0, &self.w, x, 1.0);
    }

    /// Accumulates `dL/dW += g x^T`, `dL/db += g` into `grads` and writes `dL/dx = W^T g` into `gx`.
    pub(crate) fn backward(
        &self,
        x: &DVector<f64>,
        g: &DVector<f64>,
        grads: &mut Dense,
        gx: &mut DVector<f64>,
    ) {
        grads.w.ger(1.0, g, x, 1.0);
        grads.b += g;
        gx.gemv_tr(1.0, &self.w, g, 0.0);
    }

    fn zeros_like(&self) -> Dense {
        Dense {
            w: DMatrix::zeros(self.w.nrows(), self.w.ncols()),
            b: DVector::zeros(self.b.len()),
        }
    }
}

/// A multilayer perceptron: dense layers with `activation` between them and a linear output.
///
/// The network holds only parameters; the activations a backward pass needs live in a
/// [`Workspace`], so a forward pass takes `&self` (as candle-nn's `forward(&self)`) and one
/// network can be evaluated from several places without copying it.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Mlp {
    /// The layers, input first.
    pub layers: Vec<Dense>,
    /// Hidden nonlinearity.
    pub activation: Activation,
}

/// Buffers of one forward and backward pass through an [`Mlp`], allocated once and reused.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Workspace {
    /// Layer inputs of the last forward pass (`acts[0]` is the network input).
    acts: Vec<DVector<f64>>,
    /// Pre-activations of the last forward pass (the last one is the output).
    pre: Vec<DVector<f64>>,
    /// Backward scratch: gradient w.r.t. each layer's output and input.
    grad_out: Vec<DVector<f64>>,
}

impl Mlp {
    /// `sizes = [inputs, hidden..., outputs]`; the last layer's initial weights are scaled by
    /// `output_gain` (small for policy heads, as Stable-Baselines3 does).
    ///
    /// # Panics
    /// If `sizes` has fewer than two entries (a network needs an input and an output).
    pub(crate) fn new(
        sizes: &[usize],
        activation: Activation,
        output_gain: f64,
        rng: &mut ChaCha8Rng,
    ) -> Mlp {
        assert!(sizes.len() >= 2, "an Mlp needs input and output sizes");
        let last = sizes.len() - 2;
        let layers: Vec<Dense> = sizes
            .windows(2)
            .enumerate()
            .map(|(i, pair)| {
                Dense::new(
                    pair[0],
                    pair[1],
                    if i == last { output_gain } else { 1.0 },
                    rng,
                )
            })
            .collect();
        Mlp { layers, activation }
    }

    /// Buffers shaped for this network.
    #[must_use]
    pub(crate) fn workspace(&self) -> Workspace {
        let inputs = self.layers.iter().map(|l| l.w.ncols());
        let outputs = self.layers.iter().map(|l| l.b.len());
        Workspace {
            acts: inputs.clone().map(DVector::zeros).collect(),
            pre: outputs.clone().map(DVector::zeros).collect(),
            grad_out: inputs.take(1).chain(outputs).map(DVector::zeros).collect(),
        }
    }

    /// Number of outputs.
    pub(crate) fn outputs(&self) -> usize {
        self.layers.last().map_or(0, |l| l.b.len())
    }

    /// Forward pass into `workspace` (which keeps it for [`Mlp::backward`]); returns the output.
    pub(crate) fn forward<'w>(
        &self,
        input: &[f64],
        workspace: &'w mut Workspace,
    ) -> &'w DVector<f64> {
        let ws = workspace;
        ws.acts[0].copy_from_slice(input);
        let last = self.layers.len() - 1;
        for (i, layer) in self.layers.iter().enumerate() {
            let (before, after) = ws.acts.split_at_mut(i + 1);
            layer.forward(&before[i], &mut ws.pre[i]);
            if i < last {
                for (y, x) in after[0].iter_mut().zip(ws.pre[i].iter()) {
                    *y = self.activation.apply(*x);
                }
            }
        }
        &ws.pre[last]
    }

    /// Index of the largest output for `input` (first on ties), with a workspace of its own.
    pub(crate) fn argmax_output(&self, input: &[f64]) -> usize {
        let mut workspace = self.workspace();
        crate::math::argmax(self.forward(input, &mut workspace).iter().copied())
    }

    /// Backward pass for the last forward pass in `workspace`: accumulates parameter gradients
    /// into `grads` given `dL/d(output)`.
    pub(crate) fn backward(
        &self,
        workspace: &mut Workspace,
        grad_output: &[f64],
        grads: &mut MlpGrads,
    ) {
        let ws = workspace;
        let n = self.layers.len();
        ws.grad_out[n].copy_from_slice(grad_output);
        for i in (0..n).rev() {
            if i < n - 1 {
                // through the activation that produced layer i+1's input
                let (pre, act) = (&ws.pre[i], &ws.acts[i + 1]);
                for ((g, x), y) in ws.grad_out[i + 1]
                    .iter_mut()
                    .zip(pre.iter())
                    .zip(act.iter())
                {
                    *g *= self.activation.derivative(*x, *y);
                }
            }
            let (low, high) = ws.grad_out.split_at_mut(i + 1);
            self.layers[i].backward(&ws.acts[i], &high[0], &mut grads.layers[i], &mut low[i]);
        }
    }

    /// Zero gradients shaped like this network.
    #[must_use]
    pub(crate) fn zero_grads(&self) -> MlpGrads {
        MlpGrads {
            layers: self.layers.iter().map(Dense::zeros_like).collect(),
        }
    }

    /// Copies the parameters of `other` (a target network sync).
    pub(crate) fn copy_params_from(&mut self, other: &Mlp) {
        for (mine, theirs) in self.layers.iter_mut().zip(&other.layers) {
            mine.w.copy_from(&theirs.w);
            mine.b.copy_from(&theirs.b);
        }
    }
}

/// Gradients of an [`Mlp`]'s parameters.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct MlpGrads {
    /// Per layer, shaped like the layer.
    pub layers: Vec<Dense>,
}

impl MlpGrads {
    /// Sets every gradient to zero.
    pub(crate) fn clear(&mut self) {
        for layer in &mut self.layers {
            layer.w.fill(0.0);
            layer.b.fill(0.0);
        }
    }

    /// Multiplies every gradient by `factor` (e.g. `1 / batch`).
    pub(crate) fn scale(&mut self, factor: f64) {
        for layer in &mut self.layers {
            layer.w *= factor;
            layer.b *= factor;
        }
    }

    /// Euclidean norm over all gradients.
    pub(crate) fn norm(&self) -> f64 {
        self.layers
            .iter()
            .map(|l| l.w.norm_squared() + l.b.norm_squared())
            .sum::<f64>()
            .sqrt()
    }

    /// Rescales so the global norm is at most `max_norm` (PyTorch's `clip_grad_norm_`).
    pub(crate) fn clip_norm(&mut self, max_norm: f64) {
        let norm = self.norm();
        if norm > max_norm {
            self.scale(max_norm / (norm + 1e-6));
        }
    }
}

/// Adam with PyTorch's update rule: bias-corrected moments, `eps` added to `sqrt(v_hat)`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Adam {
    /// Learning rate.
    pub lr: f64,
    /// First-moment decay.
    pub beta1: f64,
    /// Second-moment decay.
    pub beta2: f64,
    /// Denominator term.
    pub eps: f64,
    step: i32,
    m: MlpGrads,
    v: MlpGrads,
}

impl Adam {
    /// PyTorch's defaults (betas 0.9 / 0.999, eps 1e-8) with learning rate `lr`, for `net`.
    pub(crate) fn new(net: &Mlp, lr: f64) -> Adam {
        Adam {
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            step: 0,
            m: net.zero_grads(),
            v: net.zero_grads(),
        }
    }

    /// One update of `net` along the gradients `grads` (of the loss to minimise).
    pub(crate) fn step(&mut self, net: &mut Mlp, grads: &MlpGrads) {
        self.step += 1;
        let (b1, b2) = (self.beta1, self.beta2);
        let correction1 = 1.0 - b1.powi(self.step);
        let correction2 = 1.0 - b2.powi(self.step);
        let step_size = self.lr / correction1;
        for (((layer, g), m), v) in net
            .layers
            .iter_mut()
            .zip(&grads.layers)
            .zip(&mut self.m.layers)
            .zip(&mut self.v.layers)
        {
            let params = layer.w.iter_mut().chain(layer.b.iter_mut());
            let gs = g.w.iter().chain(g.b.iter());
            let ms = m.w.iter_mut().chain(m.b.iter_mut());
            let vs = v.w.iter_mut().chain(v.b.iter_mut());
            for (((p, g), m), v) in params.zip(gs).zip(ms).zip(vs) {
                *m = b1 * *m + (1.0 - b1) * g;
                *v = b2 * *v + (1.0 - b2) * g * g;
                *p -= step_size * *m / ((*v / correction2).sqrt() + self.eps);
            }
        }
    }
}

/// Numerically stable `log softmax(logits)` into `out`.
pub(crate) fn log_softmax(logits: &[f64], out: &mut [f64]) {
    let max = logits.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let log_sum = logits.iter().map(|l| (l - max).exp()).sum::<f64>().ln() + max;
    for (o, l) in out.iter_mut().zip(logits) {
        *o = l - log_sum;
    }
}

/// Half squared error `0.5 (y - target)^2` and its derivative in `y`.
pub(crate) fn mse(y: f64, target: f64) -> (f64, f64) {
    let d = y - target;
    (0.5 * d * d, d)
}

/// Huber loss with threshold 1 (PyTorch's `smooth_l1_loss`) and its derivative in `y`.
pub(crate) fn huber(y: f64, target: f64) -> (f64, f64) {
    let d = y - target;
    if d.abs() < 1.0 {
        (0.5 * d * d, d)
    } else {
        (d.abs() - 0.5, d.signum())
    }
}

/// Most actions a categorical head supports (the loss helpers keep log-probabilities on the stack).
pub const MAX_ACTIONS: usize = 16;

/// `log softmax(logits)` into a stack buffer; returns it and its length.
fn log_probs(logits: &[f64]) -> [f64; MAX_ACTIONS] {
    assert!(logits.len() <= MAX_ACTIONS, "at most {MAX_ACTIONS} actions");
    let mut logp = [0.0; MAX_ACTIONS];
    log_softmax(logits, &mut logp[..logits.len()]);
    logp
}

/// `log softmax(logits)` in a stack buffer (its first `logits.len()` entries) and the policy's
/// entropy, nats.
fn log_policy(logits: &[f64]) -> ([f64; MAX_ACTIONS], f64) {
    let logp = log_probs(logits);
    let h = entropy(&logp[..logits.len()]);
    (logp, h)
}

/// Entropy of `softmax(logits)`, nats.
pub(crate) fn softmax_entropy(logits: &[f64]) -> f64 {
    log_policy(logits).1
}

/// Entropy `H = -sum p log p` from log-probabilities.
fn entropy(logp: &[f64]) -> f64 {
    -logp.iter().map(|l| l.exp() * l).sum::<f64>()
}

/// Gradient w.r.t. the logits of `-c log pi(action) - entropy_coef * H`, written into `grad`:
/// `d(-c log pi_a)/dz_k = -c (1[k = a] - p_k)` and `dH/dz_k = -p_k (log p_k + H)`.
fn categorical_gradient(
    logp: &[f64],
    entropy: f64,
    action: usize,
    c: f64,
    entropy_coef: f64,
    grad: &mut [f64],
) {
    for (k, g) in grad.iter_mut().enumerate() {
        let p = logp[k].exp();
        let indicator = if k == action { 1.0 } else { 0.0 };
        *g = -c * (indicator - p) + entropy_coef * p * (logp[k] + entropy);
    }
}

/// Policy-gradient loss of a categorical policy, `-advantage * log pi(action) - entropy_coef * H(pi)`,
/// and its gradient with respect to the logits, written into `grad`.
pub(crate) fn policy_gradient_loss(
    logits: &[f64],
    action: usize,
    advantage: f64,
    entropy_coef: f64,
    grad: &mut [f64],
) -> f64 {
    let (logp, h) = log_policy(logits);
    let logp = &logp[..logits.len()];
    categorical_gradient(logp, h, action, advantage, entropy_coef, grad);
    -advantage * logp[action] - entropy_coef * h
}

/// PPO's clipped surrogate for one sample (to minimise), `-min(r A, clip(r, 1-c, 1+c) A)` with
/// `r = exp(log pi(a) - old_log_prob)`, minus `entropy_coef * H`, and its gradient w.r.t. the logits.
pub(crate) fn ppo_clip_loss(
    logits: &[f64],
    action: usize,
    old_log_prob: f64,
    advantage: f64,
    clip: f64,
    entropy_coef: f64,
    grad: &mut [f64],
) -> f64 {
    let (logp, h) = log_policy(logits);
    let logp = &logp[..logits.len()];
    let ratio = (logp[action] - old_log_prob).exp();
    let unclipped = ratio * advantage;
    let clipped = ratio.clamp(1.0 - clip, 1.0 + clip) * advantage;
    // d(r A)/dz = r A d(log pi_a)/dz, and only through the unclipped branch when it is the smaller
    let c = if unclipped <= clipped {
        advantage * ratio
    } else {
        0.0
    };
    categorical_gradient(logp, h, action, c, entropy_coef, grad);
    -unclipped.min(clipped) - entropy_coef * h
}

/// Samples an index from the categorical distribution `softmax(logits)`; returns it and its
/// log-probability.
pub(crate) fn sample_categorical(logits: &[f64], rng: &mut ChaCha8Rng) -> (usize, f64) {
    let n = logits.len();
    let logp = log_probs(logits);
    let u: f64 = rng.random();
    let mut cumulative = 0.0;
    for (k, l) in logp[..n].iter().enumerate() {
        cumulative += l.exp();
        if u < cumulative {
            return (k, *l);
        }
    }
    (n - 1, logp[n - 1])
}

/// Log-probability of `action` under `softmax(logits)`.
pub(crate) fn log_prob(logits: &[f64], action: usize) -> f64 {
    log_probs(logits)[action]
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn rng() -> ChaCha8Rng {
        ChaCha8Rng::seed_from_u64(11)
    }

    fn random_vec(n: usize, rng: &mut ChaCha8Rng) -> Vec<f64> {
        (0..n).map(|_| rng.random_range(-1.0..1.0)).collect()
    }

    fn assert_close(analytic: f64, numeric: f64, what: &str) {
        let scale = analytic.abs().max(numeric.abs()).max(1e-3);
        assert!(
            ((analytic - numeric) / scale).abs() < 1e-4,
            "{what}: analytic {analytic}, numeric {numeric}"
        );
    }

    /// Central differences of a scalar function of one parameter.
    fn numeric(mut f: impl FnMut(f64) -> f64, at: f64) -> f64 {
        let h = 1e-6;
        (f(at + h) - f(at - h)) / (2.0 * h)
    }

    /// Checks every parameter's and input's gradient of `loss(net(x))` for an MLP.
    fn check_mlp(activation: Activation) {
        let mut rng = rng();
        let mut net = Mlp::new(&[4, 6, 5, 3], activation, 1.0, &mut rng);
        let x = random_vec(4, &mut rng);
        let weights = random_vec(3, &mut rng);
        let mut ws = net.workspace();
        let loss = |net: &Mlp, x: &[f64]| -> f64 {
            net.forward(x, &mut net.workspace())
                .iter()
                .zip(&weights)
                .map(|(y, w)| w * y * y)
                .sum()
        };
        net.forward(&x, &mut ws);
        let grad_out: Vec<f64> = ws.pre[net.layers.len() - 1]
            .iter()
            .zip(&weights)
            .map(|(y, w)| 2.0 * w * y)
            .collect();
        let mut grads = net.zero_grads();
        net.backward(&mut ws, &grad_out, &mut grads);
        /// A layer's weights (`bias = false`) or biases as one flat slice.
        fn params(layer: &mut Dense, bias: bool) -> &mut [f64] {
            if bias {
                layer.b.as_mut_slice()
            } else {
                layer.w.as_mut_slice()
            }
        }
        for l in 0..net.layers.len() {
            for bias in [false, true] {
                let analytic = params(&mut grads.layers[l], bias).to_vec();
                for (idx, expected) in analytic.iter().enumerate() {
                    let at = params(&mut net.layers[l], bias)[idx];
                    let n = numeric(
                        |v| {
                            let mut probe = net.clone();
                            params(&mut probe.layers[l], bias)[idx] = v;
                            loss(&probe, &x)
                        },
                        at,
                    );
                    assert_close(
                        *expected,
                        n,
                        &format!("{activation:?} layer {l} bias {bias} [{idx}]"),
                    );
                }
            }
        }
        // input gradient, as a dense layer hands it back
        net.forward(&x, &mut ws);
        net.backward(&mut ws, &grad_out, &mut grads);
        for i in 0..x.len() {
            let n = numeric(
                |v| {
                    let mut probe = x.clone();
                    probe[i] = v;
                    loss(&net, &probe)
                },
                x[i],
            );
            assert_close(ws.grad_out[0][i], n, &format!("{activation:?} input {i}"));
        }
    }

    #[test]
    fn mlp_backward_matches_finite_differences_tanh() {
        check_mlp(Activation::Tanh);
    }

    #[test]
    fn mlp_backward_matches_finite_differences_relu() {
        check_mlp(Activation::Relu);
    }

    #[test]
    fn losses_match_finite_differences() {
        let mut rng = rng();
        for _ in 0..20 {
            let (y, t) = (rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0));
            assert_close(mse(y, t).1, numeric(|v| mse(v, t).0, y), "mse");
            assert_close(huber(y, t).1, numeric(|v| huber(v, t).0, y), "huber");
            let logits = random_vec(5, &mut rng);
            let action = rng.random_range(0..5);
            let advantage = rng.random_range(-2.0..2.0);
            let old = rng.random_range(-2.5..-0.5);
            let mut grad = vec![0.0; 5];
            policy_gradient_loss(&logits, action, advantage, 0.01, &mut grad);
            let mut ppo_grad = vec![0.0; 5];
            ppo_clip_loss(&logits, action, old, advantage, 0.2, 0.01, &mut ppo_grad);
            let mut scratch = vec![0.0; 5];
            for k in 0..5 {
                let probe = |v: f64| {
                    let mut l = logits.clone();
                    l[k] = v;
                    l
                };
                let n = numeric(
                    |v| policy_gradient_loss(&probe(v), action, advantage, 0.01, &mut scratch),
                    logits[k],
                );
                assert_close(grad[k], n, "policy gradient");
                let n = numeric(
                    |v| ppo_clip_loss(&probe(v), action, old, advantage, 0.2, 0.01, &mut scratch),
                    logits[k],
                );
                assert_close(ppo_grad[k], n, "ppo clip");
                let mut out = vec![0.0; 5];
                log_softmax(&logits, &mut out);
                let n = numeric(
                    |v| {
                        let mut o = vec![0.0; 5];
                        log_softmax(&probe(v), &mut o);
                        o[action]
                    },
                    logits[k],
                );
                let analytic = if k == action { 1.0 } else { 0.0 } - out[k].exp();
                assert_close(analytic, n, "log softmax");
            }
        }
    }

    #[test]
    fn adam_reproduces_three_hand_computed_updates() {
        // One weight at 0.5, gradients 1, -2, 0.5, lr 0.1, betas 0.9 / 0.999, eps 1e-8. By hand:
        // t=1: m=0.1, v=0.001, m^=1, v^=1                    -> 0.5 - 0.1 / (1 + 1e-8)
        // t=2: m=-0.11, v=0.004999, m^=-0.5789, v^=2.5008    -> + 0.036610
        // t=3: m=-0.049, v=0.005244, m^=-0.1808, v^=1.7497   -> + 0.013669
        let mut rng = rng();
        let mut net = Mlp::new(&[1, 1], Activation::Tanh, 1.0, &mut rng);
        net.layers[0].w[0] = 0.5;
        net.layers[0].b[0] = 0.0;
        let mut adam = Adam::new(&net, 0.1);
        let mut grads = net.zero_grads();
        let expected = [0.400_000_001, 0.436_610_353_472, 0.450_279_419_674];
        for (g, want) in [1.0, -2.0, 0.5].into_iter().zip(expected) {
            grads.clear();
            grads.layers[0].w[0] = g;
            adam.step(&mut net, &grads);
            assert!(
                (net.layers[0].w[0] - want).abs() < 1e-11,
                "{} vs {want}",
                net.layers[0].w[0]
            );
        }
        assert_eq!(
            net.layers[0].b[0], 0.0,
            "a zero gradient leaves the bias alone"
        );
    }

    #[test]
    fn categorical_sampling_follows_softmax() {
        let mut rng = rng();
        let logits = [0.0, (3.0f64).ln(), f64::NEG_INFINITY];
        let mut counts = [0usize; 3];
        for _ in 0..20000 {
            counts[sample_categorical(&logits, &mut rng).0] += 1;
        }
        assert_eq!(counts[2], 0);
        let share = counts[1] as f64 / 20000.0;
        assert!((share - 0.75).abs() < 0.015, "{share}");
    }
}

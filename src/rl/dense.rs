//! The networks' training arithmetic in plain Rust: a minibatch's forward
//! pass with its activations kept, and the backward pass into a flat
//! gradient laid out as the parameters ([`NetShape::layout`]).
//!
//! Why: libtorch's update spends about as long on per-operation work
//! (dispatch, autograd bookkeeping, one memory pass per elementwise op) as
//! on the GEMMs themselves (docs/training.md, "Where the update's time
//! goes"). Here each layer is one GEMM (nalgebra's, which runs
//! `matrixmultiply`'s AVX2/FMA kernels: 64-67 GFLOP/s on the critic's
//! shapes, as OpenBLAS) and one fused pass for its activation (the
//! branch-free tanh and sigmoid the acting networks of `policy::net` use).
//!
//! Layout: a minibatch of m rows is held as column-major matrices of
//! (features x m), each column one sample, which is the same memory as the
//! row-major (m x features) the buffers hold. A weight stored row-major
//! [k x n] (y = x W + b) is a column-major (n x k) matrix W^T, so a layer is
//! Y = W^T X + b.

use super::adam::{ADAM_BETAS, ADAM_EPS, ADAM_FLUSH_EVERY};
use super::config::KlRule;
// The activations the acting networks use (`policy::net`): training and
// acting share one tanh and one sigmoid.
use crate::policy::net::{sigmoid, tanh};
use crate::policy::NetShape;
use nalgebra::{DMatrixView, DMatrixViewMut, Dyn, MatrixView};

/// nalgebra hands a product to `matrixmultiply` (which takes any strides,
/// so a transposed operand is a view, not a copy) only when every
/// dimension exceeds this (its `SMALL_DIM`); below, it takes dot products
/// that misread strided views, so those operands are copied contiguous.
const GEMM_MIN_DIM: usize = 6;

/// What a forward pass keeps for its backward pass.
#[derive(Default)]
pub struct Activations {
    rows: usize,
    /// [x, h] per sample: (input + lstm) x m.
    xh: Vec<f32>,
    /// The cell state fed in: lstm x m.
    c_in: Vec<f32>,
    /// The gates after their nonlinearities, [i; f; g; o]: 4 lstm x m.
    gates: Vec<f32>,
    /// tanh(c'): lstm x m.
    tanh_c: Vec<f32>,
    /// h' and then every hidden layer's output.
    layers: Vec<Vec<f32>>,
    /// The head's output: output x m.
    out: Vec<f32>,
}

impl Activations {
    /// The network's output of the last forward pass, row-major (m x output).
    pub fn output(&self) -> &[f32] {
        &self.out
    }
}

/// Offsets of every parameter block of `shape` in the flat vector.
fn offsets(shape: &NetShape) -> Vec<usize> {
    let mut off = Vec::new();
    let mut at = 0;
    for (r, c) in shape.layout() {
        off.push(at);
        at += r * c;
    }
    off
}

/// Y = W^T X + b for a weight block at `w` (row-major k x n) and a bias at
/// `b`, X (k x m) column-major; Y (n x m) is overwritten.
#[allow(clippy::too_many_arguments)]
fn affine(params: &[f32], w: usize, b: usize, k: usize, n: usize, x: &[f32], m: usize, y: &mut Vec<f32>) {
    y.resize(n * m, 0.0);
    for col in y.chunks_exact_mut(n) {
        col.copy_from_slice(&params[b..b + n]);
    }
    let wt = DMatrixView::from_slice(&params[w..w + k * n], n, k);
    let xv = DMatrixView::from_slice(x, k, m);
    let mut yv = DMatrixViewMut::from_slice(y, n, m);
    yv.gemm(1.0, &wt, &xv, 1.0);
}

/// The forward pass of a minibatch: `x` (m x input), `h` and `c` (m x
/// lstm), all row-major; keeps what [`backward`] needs in `act`.
pub fn forward(shape: &NetShape, params: &[f32], x: &[f32], h: &[f32], c: &[f32], act: &mut Activations) {
    let (ni, nh) = (shape.input, shape.lstm);
    act.xh.clear();
    for (xr, hr) in x.chunks_exact(ni).zip(h.chunks_exact(nh)) {
        act.xh.extend_from_slice(xr);
        act.xh.extend_from_slice(hr);
    }
    act.c_in.clear();
    act.c_in.extend_from_slice(c);
    forward_gathered(shape, params, act);
}

/// The rows `idx` of an epoch's row-major inputs (obs, h, c) gathered
/// straight into `act`'s [x, h] and cell-state blocks, then [`forward`].
pub fn forward_rows(
    shape: &NetShape,
    params: &[f32],
    (obs, h, c): (&[f32], &[f32], &[f32]),
    idx: &[i64],
    act: &mut Activations,
) {
    let (ni, nh) = (shape.input, shape.lstm);
    act.xh.clear();
    act.c_in.clear();
    for &i in idx {
        let i = i as usize;
        act.xh.extend_from_slice(&obs[i * ni..(i + 1) * ni]);
        act.xh.extend_from_slice(&h[i * nh..(i + 1) * nh]);
        act.c_in.extend_from_slice(&c[i * nh..(i + 1) * nh]);
    }
    forward_gathered(shape, params, act);
}

/// [`forward`] on the inputs already in `act.xh` and `act.c_in`.
fn forward_gathered(shape: &NetShape, params: &[f32], act: &mut Activations) {
    let (ni, nh) = (shape.input, shape.lstm);
    let m = act.c_in.len() / nh;
    let off = offsets(shape);
    act.rows = m;
    affine(params, off[0], off[1], ni + nh, 4 * nh, &act.xh, m, &mut act.gates);
    act.layers.resize_with(shape.hidden.len() + 1, Vec::new);
    act.tanh_c.resize(nh * m, 0.0);
    let h2 = &mut act.layers[0];
    h2.resize(nh * m, 0.0);
    for s in 0..m {
        let g = &mut act.gates[s * 4 * nh..(s + 1) * 4 * nh];
        for v in &mut g[..2 * nh] {
            *v = sigmoid(*v);
        }
        for v in &mut g[2 * nh..3 * nh] {
            *v = tanh(*v);
        }
        for v in &mut g[3 * nh..] {
            *v = sigmoid(*v);
        }
        // Zipped slices rather than indices, so the loop has no bounds
        // checks and compiles to vector instructions (the same arithmetic).
        let (gi, rest) = g.split_at(nh);
        let (gf, rest) = rest.split_at(nh);
        let (gg, go) = rest.split_at(nh);
        let c_in = &act.c_in[s * nh..(s + 1) * nh];
        let tanh_c = &mut act.tanh_c[s * nh..(s + 1) * nh];
        let h_out = &mut h2[s * nh..(s + 1) * nh];
        for ((((((tc, h), &i), &f), &gv), &o), &c) in
            tanh_c.iter_mut().zip(h_out.iter_mut()).zip(gi).zip(gf).zip(gg).zip(go).zip(c_in)
        {
            let c2 = f * c + i * gv;
            *tc = tanh(c2);
            *h = o * *tc;
        }
    }
    let mut prev = nh;
    for (l, &width) in shape.hidden.iter().enumerate() {
        let (done, rest) = act.layers.split_at_mut(l + 1);
        affine(params, off[2 + 2 * l], off[3 + 2 * l], prev, width, &done[l], m, &mut rest[0]);
        for v in rest[0].iter_mut() {
            *v = tanh(*v);
        }
        prev = width;
    }
    let n = shape.hidden.len();
    affine(params, off[2 + 2 * n], off[3 + 2 * n], prev, shape.output, &act.layers[n], m, &mut act.out);
}

/// `dst` (cols x rows) = the transpose of `src` (rows x cols), both
/// column-major: the operands of the products below [`GEMM_MIN_DIM`].
fn transpose_into(src: &[f32], rows: usize, cols: usize, dst: &mut Vec<f32>) {
    dst.resize(rows * cols, 0.0);
    for (j, col) in src.chunks_exact(rows).enumerate() {
        for (i, v) in col.iter().enumerate() {
            dst[j + i * cols] = *v;
        }
    }
}

/// dW^T (n x k) = dY X^T and db = the row sums of dY, written into `grad`.
#[allow(clippy::too_many_arguments)]
fn affine_grads(
    grad: &mut [f32],
    w: usize,
    b: usize,
    k: usize,
    n: usize,
    x: &[f32],
    dy: &[f32],
    m: usize,
    xt_buf: &mut Vec<f32>,
) {
    let dyv = DMatrixView::from_slice(dy, n, m);
    let mut dw = DMatrixViewMut::from_slice(&mut grad[w..w + k * n], n, k);
    if n.min(k).min(m) >= GEMM_MIN_DIM {
        // X^T as a view: row stride k, column stride 1.
        let xt =
            MatrixView::<f32, Dyn, Dyn, Dyn, Dyn>::from_slice_with_strides_generic(x, Dyn(m), Dyn(k), Dyn(k), Dyn(1));
        dw.gemm(1.0, &dyv, &xt, 0.0);
    } else {
        transpose_into(x, k, m, xt_buf);
        dw.gemm(1.0, &dyv, &DMatrixView::from_slice(xt_buf, m, k), 0.0);
    }
    let db = &mut grad[b..b + n];
    db.fill(0.0);
    for col in dy.chunks_exact(n) {
        for (d, v) in db.iter_mut().zip(col) {
            *d += v;
        }
    }
}

/// dX (k x m) = W dY: the gradient reaching a layer's input (W as a
/// strided view, or a contiguous copy below [`GEMM_MIN_DIM`]; nalgebra's
/// `gemm_tr` takes dot products, not the GEMM kernel).
#[allow(clippy::too_many_arguments)]
fn input_grad(
    params: &[f32],
    w: usize,
    k: usize,
    n: usize,
    dy: &[f32],
    m: usize,
    dx: &mut Vec<f32>,
    w_buf: &mut Vec<f32>,
) {
    dx.resize(k * m, 0.0);
    let dyv = DMatrixView::from_slice(dy, n, m);
    let mut dxv = DMatrixViewMut::from_slice(dx, k, m);
    if n.min(k).min(m) >= GEMM_MIN_DIM {
        // W (k x n) as a view of its row-major storage: row stride n, column stride 1.
        let wv = MatrixView::<f32, Dyn, Dyn, Dyn, Dyn>::from_slice_with_strides_generic(
            &params[w..w + k * n],
            Dyn(k),
            Dyn(n),
            Dyn(n),
            Dyn(1),
        );
        dxv.gemm(1.0, &wv, &dyv, 0.0);
    } else {
        transpose_into(&params[w..w + k * n], n, k, w_buf);
        dxv.gemm(1.0, &DMatrixView::from_slice(w_buf, k, n), &dyv, 0.0);
    }
}

/// Scratch space of [`backward`], kept between minibatches.
#[derive(Default)]
pub struct Scratch {
    dy: Vec<f32>,
    dx: Vec<f32>,
    transposed: Vec<f32>,
}

/// The gradient of sum(d_out . output) over the last forward pass's
/// minibatch with respect to every parameter, written into `grad` (laid out
/// as the parameters; a log-sigma block, which the forward pass does not
/// use, is left as it is). `d_out` is row-major (m x output).
pub fn backward(
    shape: &NetShape,
    params: &[f32],
    act: &Activations,
    d_out: &[f32],
    grad: &mut [f32],
    scratch: &mut Scratch,
) {
    let (ni, nh, m) = (shape.input, shape.lstm, act.rows);
    let off = offsets(shape);
    let n = shape.hidden.len();
    let mut width = shape.output;
    let mut prev = if n == 0 { nh } else { shape.hidden[n - 1] };
    scratch.dy.clear();
    scratch.dy.extend_from_slice(d_out);
    // The head, then the hidden layers from the top: dY -> dW, db, dX.
    for l in (0..=n).rev() {
        let (w, b) = (off[2 + 2 * l], off[3 + 2 * l]);
        affine_grads(grad, w, b, prev, width, &act.layers[l], &scratch.dy, m, &mut scratch.transposed);
        input_grad(params, w, prev, width, &scratch.dy, m, &mut scratch.dx, &mut scratch.transposed);
        std::mem::swap(&mut scratch.dy, &mut scratch.dx);
        if l > 0 {
            // Through the tanh of layer l's input (hidden layer l - 1's output).
            for (d, y) in scratch.dy.iter_mut().zip(&act.layers[l]) {
                *d *= 1.0 - y * y;
            }
            width = prev;
            prev = if l >= 2 { shape.hidden[l - 2] } else { nh };
        }
    }
    // scratch.dy is dh' (lstm x m): through the cell to the gates' inputs.
    let dh = &scratch.dy;
    let dg = &mut scratch.dx;
    dg.resize(4 * nh * m, 0.0);
    for s in 0..m {
        let g = &act.gates[s * 4 * nh..(s + 1) * 4 * nh];
        let (gi, rest) = g.split_at(nh);
        let (gf, rest) = rest.split_at(nh);
        let (gg, go) = rest.split_at(nh);
        let d = &mut dg[s * 4 * nh..(s + 1) * 4 * nh];
        let (di, rest) = d.split_at_mut(nh);
        let (df, rest) = rest.split_at_mut(nh);
        let (dgg, dgo) = rest.split_at_mut(nh);
        let rows = s * nh..(s + 1) * nh;
        let (tcs, dhs, cs) = (&act.tanh_c[rows.clone()], &dh[rows.clone()], &act.c_in[rows]);
        // Zipped, as the forward's cell loop, so it vectorises (the same arithmetic).
        let gates = gi.iter().zip(gf).zip(gg).zip(go).zip(tcs).zip(dhs).zip(cs);
        let out = di.iter_mut().zip(df.iter_mut()).zip(dgg.iter_mut()).zip(dgo.iter_mut());
        for (((((((&i, &f), &gv), &o), &tc), &dhv), &cv), (((di, df), dgg), dgo)) in gates.zip(out) {
            let dc = dhv * o * (1.0 - tc * tc);
            *di = dc * gv * i * (1.0 - i);
            *df = dc * cv * f * (1.0 - f);
            *dgg = dc * i * (1.0 - gv * gv);
            *dgo = dhv * tc * o * (1.0 - o);
        }
    }
    affine_grads(grad, off[0], off[1], ni + nh, 4 * nh, &act.xh, dg, m, &mut scratch.transposed);
}

/// Adam over parameters held in Rust: the step of [`super::adam::Adam`]
/// (clipping to the total norm, bias-corrected moments, the same epsilon,
/// subnormal moments flushed every [`ADAM_FLUSH_EVERY`] steps) as one pass
/// over the parameters instead of about eleven libtorch passes, each a
/// memory stream over all of them (1.2 ms a step on the critic's 276 k).
pub struct DenseAdam {
    pub m: Vec<f32>,
    pub v: Vec<f32>,
    pub steps: i64,
}

impl DenseAdam {
    /// Clips `grad` to `max_norm` and moves `params` one step; returns the
    /// norm before clipping.
    pub fn step(&mut self, params: &mut [f32], grad: &[f32], lr: f64, max_norm: f64) -> f64 {
        let norm = sum_of_squares(grad).sqrt();
        let scale = if norm.is_finite() && norm > max_norm { max_norm / (norm + 1e-6) } else { 1.0 } as f32;
        self.steps += 1;
        let (b1, b2) = ADAM_BETAS;
        let bc1 = 1.0 - b1.powi(self.steps as i32);
        let bc2 = 1.0 - b2.powi(self.steps as i32);
        let (b1, b2) = (b1 as f32, b2 as f32);
        let step = (lr / bc1) as f32;
        let inv_sqrt_bc2 = (1.0 / bc2.sqrt()) as f32;
        let eps = ADAM_EPS as f32;
        for (((p, g), m), v) in params.iter_mut().zip(grad).zip(&mut self.m).zip(&mut self.v) {
            let g = g * scale;
            *m = b1 * *m + (1.0 - b1) * g;
            *v = b2 * *v + (1.0 - b2) * g * g;
            *p -= step * *m / (v.sqrt() * inv_sqrt_bc2 + eps);
        }
        if self.steps % ADAM_FLUSH_EVERY == 0 {
            for x in self.m.iter_mut().chain(self.v.iter_mut()) {
                if x.abs() < f32::MIN_POSITIVE {
                    *x = 0.0;
                }
            }
        }
        norm
    }
}

/// The sum of squares in f64 over eight interleaved partial sums (one
/// running sum would be a dependency chain as long as the vector).
fn sum_of_squares(x: &[f32]) -> f64 {
    let mut acc = [0f64; 8];
    let chunks = x.chunks_exact(8);
    let rest = chunks.remainder();
    for c in chunks {
        for (a, v) in acc.iter_mut().zip(c) {
            *a += f64::from(*v) * f64::from(*v);
        }
    }
    acc.iter().sum::<f64>() + rest.iter().map(|v| f64::from(*v) * f64::from(*v)).sum::<f64>()
}

/// The critic's minibatch steps in plain Rust: forward, the gradient of
/// the mean squared error against the targets, one [`DenseAdam`] step.
///
/// A minibatch's gradient is the sum of its two halves' (the first
/// ceil(m/2) rows, then the rest), each half's forward and backward on its
/// own activations: on two threads the halves run at once, on one one
/// after the other, and the sum is the same either way, so the numbers do
/// not depend on the thread count.
pub struct DenseCritic {
    pub shape: NetShape,
    pub params: Vec<f32>,
    pub adam: DenseAdam,
    halves: [CriticHalf; 2],
}

/// The epoch's critic inputs as plain vectors: obs (n x input), h and c
/// (n x lstm), the targets (n).
pub struct CriticRows {
    pub obs: Vec<f32>,
    pub h: Vec<f32>,
    pub c: Vec<f32>,
    pub ret: Vec<f32>,
}

/// One half of a critic minibatch: its activations, scratch and gradient.
#[derive(Default)]
struct CriticHalf {
    act: Activations,
    scratch: Scratch,
    grad: Vec<f32>,
    d_out: Vec<f32>,
}

impl CriticHalf {
    /// The gradient of the squared errors of the rows `idx` over `n` (the
    /// whole minibatch's row count) into `self.grad`; returns the rows'
    /// sum of squared errors.
    fn run(&mut self, shape: &NetShape, params: &[f32], data: &CriticRows, idx: &[i64], n: usize) -> f64 {
        self.grad.resize(params.len(), 0.0);
        forward_rows(shape, params, (&data.obs, &data.h, &data.c), idx, &mut self.act);
        let n = n as f32;
        self.d_out.clear();
        let mut loss = 0f64;
        for (v, &i) in self.act.output().iter().zip(idx) {
            let e = v - data.ret[i as usize];
            loss += f64::from(e * e);
            self.d_out.push(2.0 * e / n);
        }
        backward(shape, params, &self.act, &self.d_out, &mut self.grad, &mut self.scratch);
        loss
    }
}

/// A minibatch's two halves: the first ceil(m/2) rows and the rest.
fn halves(chunk: &[i64]) -> (&[i64], &[i64]) {
    chunk.split_at(chunk.len().div_ceil(2))
}

impl DenseCritic {
    pub fn new(shape: NetShape, params: Vec<f32>, adam: DenseAdam) -> Self {
        Self { shape, params, adam, halves: Default::default() }
    }

    /// One pass over the minibatches of `minibatch` rows of `order`, each
    /// one step; on `threads` (1 or 2) threads, the same numbers either
    /// way. Returns (the sum of the minibatches' mean losses, the steps).
    pub fn pass(
        &mut self,
        data: &CriticRows,
        order: &[i64],
        minibatch: usize,
        lr: f64,
        max_norm: f64,
        threads: usize,
    ) -> (f64, usize) {
        let Self { shape, params, adam, halves: [first, second] } = self;
        let (mut loss_sum, mut steps) = (0.0, 0);
        if threads <= 1 {
            for chunk in order.chunks(minibatch) {
                let (a, b) = halves(chunk);
                let mut loss = first.run(shape, params, data, a, chunk.len());
                if !b.is_empty() {
                    loss += second.run(shape, params, data, b, chunk.len());
                    add_into(&mut first.grad, &second.grad);
                }
                adam.step(params, &first.grad, lr, max_norm);
                loss_sum += loss / chunk.len() as f64;
                steps += 1;
            }
            return (loss_sum, steps);
        }
        // The second half on a worker thread: the parameters behind a lock
        // (both halves read them, Adam writes them between minibatches),
        // the worker's half handed over with each job and handed back.
        let shared = std::sync::RwLock::new(std::mem::take(params));
        let mut spare = Some(std::mem::take(second));
        std::thread::scope(|scope| {
            let (job_tx, job_rx) = std::sync::mpsc::channel::<(&[i64], usize, CriticHalf)>();
            let (done_tx, done_rx) = std::sync::mpsc::channel::<(CriticHalf, f64)>();
            let (shape, shared_ref) = (&*shape, &shared);
            scope.spawn(move || {
                for (rows, n, mut half) in job_rx {
                    let loss = half.run(shape, &shared_ref.read().expect("critic parameters"), data, rows, n);
                    if done_tx.send((half, loss)).is_err() {
                        return;
                    }
                }
            });
            for chunk in order.chunks(minibatch) {
                let (a, b) = halves(chunk);
                if !b.is_empty() {
                    let half = spare.take().expect("the worker's half is back");
                    job_tx.send((b, chunk.len(), half)).expect("the critic's worker thread ended");
                }
                let mut loss = first.run(shape, &shared.read().expect("critic parameters"), data, a, chunk.len());
                if !b.is_empty() {
                    let (half, other) = done_rx.recv().expect("the critic's worker thread ended");
                    loss += other;
                    add_into(&mut first.grad, &half.grad);
                    spare = Some(half);
                }
                adam.step(&mut shared.write().expect("critic parameters"), &first.grad, lr, max_norm);
                loss_sum += loss / chunk.len() as f64;
                steps += 1;
            }
        });
        *params = shared.into_inner().expect("critic parameters");
        *second = spare.unwrap_or_default();
        (loss_sum, steps)
    }
}

/// `acc` += `other`, elementwise.
fn add_into(acc: &mut [f32], other: &[f32]) {
    for (a, b) in acc.iter_mut().zip(other) {
        *a += b;
    }
}

/// The epoch's actor inputs as plain vectors: obs (n x input), h and c
/// (n x lstm), the actions taken (n x output), their log-probabilities
/// when taken and the advantages (n).
pub struct ActorRows {
    pub obs: Vec<f32>,
    pub h: Vec<f32>,
    pub c: Vec<f32>,
    pub actions: Vec<f32>,
    pub logp_old: Vec<f32>,
    pub adv: Vec<f32>,
}

/// The clipped PPO objective's settings ([`super::config::PpoConfig`]'s).
pub struct PpoLoss {
    pub clip: f32,
    pub ent_coef: f32,
    /// Advantages standardised over each minibatch (`adv_norm_scope = "minibatch"`).
    pub norm_adv_minibatch: bool,
    pub kl_rule: KlRule,
}

/// A minibatch's objective before the step: the clipped surrogate loss,
/// the approximate KL the KL rule reads, the Gaussian's entropy and the
/// fraction of ratios outside the clip range.
pub struct ActorEval {
    pub policy_loss: f64,
    pub approx_kl: f64,
    pub entropy: f64,
    pub clip_fraction: f64,
}

/// The actor's minibatch step in plain Rust: [`DenseActor::evaluate`]
/// (forward, the loss and its gradient at the action means and the
/// log-sigma), then, if the KL rule lets it, [`DenseActor::apply`]
/// (backward, one [`DenseAdam`] step).
pub struct DenseActor {
    pub shape: NetShape,
    pub params: Vec<f32>,
    pub adam: DenseAdam,
    act: Activations,
    scratch: Scratch,
    grad: Vec<f32>,
    /// d loss / d mu of the last evaluation (m x output).
    d_mu: Vec<f32>,
    /// d loss / d log-sigma of the last evaluation (output).
    d_log_sigma: Vec<f32>,
}

impl DenseActor {
    pub fn new(shape: NetShape, params: Vec<f32>, adam: DenseAdam) -> Self {
        assert!(shape.log_sigma, "the actor has a log-sigma");
        let grad = vec![0.0; params.len()];
        Self {
            shape,
            params,
            adam,
            act: Activations::default(),
            scratch: Scratch::default(),
            grad,
            d_mu: Vec::new(),
            d_log_sigma: Vec::new(),
        }
    }

    /// The objective of the rows `idx` of `data` (as libtorch's
    /// `actor_pass` writes it: log N(a; mu, sigma) summed over the action
    /// dimensions, the ratio to the old probability, the clipped
    /// surrogate minus `ent_coef` times the entropy), and its gradient at
    /// the head's output and the log-sigma, kept for [`DenseActor::apply`].
    ///
    /// The surrogate's gradient follows autograd's where its pieces have
    /// none: min(r A, clip(r) A) passes its gradient to the smaller term,
    /// half to each on a tie (r inside the range, where the two are
    /// equal), and clip passes it where r lies in the closed range.
    pub fn evaluate(&mut self, data: &ActorRows, idx: &[i64], loss: &PpoLoss) -> ActorEval {
        const HALF_LN_2PI: f32 = 0.918_938_5;
        const HALF_LN_2PI_E: f64 = 1.418_938_533_204_672_7;
        let na = self.shape.output;
        forward_rows(&self.shape, &self.params, (&data.obs, &data.h, &data.c), idx, &mut self.act);
        let ls = &self.params[self.params.len() - na..];
        let inv_sigma: Vec<f32> = ls.iter().map(|l| (-l).exp()).collect();
        let m = idx.len();
        // The minibatch's advantages, standardised when asked (unbiased std).
        let mut adv: Vec<f32> = idx.iter().map(|&i| data.adv[i as usize]).collect();
        if loss.norm_adv_minibatch && m > 1 {
            let mean = adv.iter().map(|&a| f64::from(a)).sum::<f64>() / m as f64;
            let var = adv.iter().map(|&a| (f64::from(a) - mean).powi(2)).sum::<f64>() / (m - 1) as f64;
            let (mean, sd) = (mean as f32, var.sqrt() as f32);
            adv.iter_mut().for_each(|a| *a = (*a - mean) / (sd + 1e-8));
        }
        let (lo, hi) = (1.0 - loss.clip, 1.0 + loss.clip);
        self.d_mu.clear();
        self.d_mu.resize(m * na, 0.0);
        self.d_log_sigma.clear();
        self.d_log_sigma.resize(na, -loss.ent_coef);
        let (mut pg, mut kl, mut clipped) = (0f64, 0f64, 0usize);
        let rows = self.act.output().chunks_exact(na).zip(self.d_mu.chunks_exact_mut(na));
        for ((&i, (mu, d_mu)), &a_hat) in idx.iter().zip(rows).zip(&adv) {
            let i = i as usize;
            let action = &data.actions[i * na..(i + 1) * na];
            let mut logp = 0f32;
            for (((&a, &mu), &l), &s) in action.iter().zip(mu).zip(ls).zip(&inv_sigma) {
                let z = (a - mu) * s;
                logp += z * z * -0.5 - l - HALF_LN_2PI;
            }
            let logratio = logp - data.logp_old[i];
            let ratio = logratio.exp();
            let (unclipped, clipped_term) = (ratio * a_hat, ratio.clamp(lo, hi) * a_hat);
            pg -= f64::from(unclipped.min(clipped_term));
            kl += f64::from(match loss.kl_rule {
                KlRule::StopEpoch => (ratio - 1.0) - logratio,
                KlRule::SkipMinibatch => -logratio,
            });
            clipped += usize::from((ratio - 1.0).abs() > loss.clip);
            let weight = if unclipped < clipped_term {
                1.0
            } else if unclipped > clipped_term {
                0.0
            } else if (lo..=hi).contains(&ratio) {
                1.0
            } else {
                0.5
            };
            // d loss / d log p = d loss / d ratio x ratio.
            let d_logp = -a_hat * weight / m as f32 * ratio;
            for ((((d, &a), &mu), &s), dl) in
                d_mu.iter_mut().zip(action).zip(mu).zip(&inv_sigma).zip(self.d_log_sigma.iter_mut())
            {
                let z = (a - mu) * s;
                *d = d_logp * z * s;
                *dl += d_logp * (z * z - 1.0);
            }
        }
        let entropy = ls.iter().map(|&l| f64::from(l) + HALF_LN_2PI_E).sum::<f64>();
        ActorEval {
            policy_loss: pg / m as f64,
            approx_kl: kl / m as f64,
            entropy,
            clip_fraction: clipped as f64 / m as f64,
        }
    }

    /// The gradient of the last evaluated objective with respect to every
    /// parameter (laid out as the parameters).
    pub fn gradient(&mut self) -> &[f32] {
        backward(&self.shape, &self.params, &self.act, &self.d_mu, &mut self.grad, &mut self.scratch);
        let n = self.grad.len();
        self.grad[n - self.shape.output..].copy_from_slice(&self.d_log_sigma);
        &self.grad
    }

    /// One Adam step on the last evaluated objective.
    pub fn apply(&mut self, lr: f64, max_norm: f64) {
        self.gradient();
        self.adam.step(&mut self.params, &self.grad, lr, max_norm);
    }
}

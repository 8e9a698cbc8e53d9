//! The paper's recurrent network in plain Rust, for acting: an LSTM cell
//! (sequence length 1), tanh MLP layers and a linear head, evaluated for a
//! batch of rows at once. The trainer (`rl::nets`, on tch) holds the same
//! parameters in one flat tensor in the order of [`NetShape::layout`];
//! [`Network::from_flat`] reads that order, so one flat vector is the whole
//! exchange between the two.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// Shapes of one network.
#[derive(Debug, Clone, PartialEq)]
pub struct NetShape {
    pub input: usize,
    pub lstm: usize,
    pub hidden: Vec<usize>,
    pub output: usize,
    /// Actor: a trailing log-sigma vector of `output` entries.
    pub log_sigma: bool,
}

impl NetShape {
    /// (rows, cols) of every parameter in order; a bias is (1, n). The LSTM
    /// gate matrix is [input + lstm, 4 lstm] over [x, h], gates in PyTorch's
    /// order (input, forget, cell, output).
    pub fn layout(&self) -> Vec<(usize, usize)> {
        let mut v = vec![(self.input + self.lstm, 4 * self.lstm), (1, 4 * self.lstm)];
        let mut prev = self.lstm;
        for &h in &self.hidden {
            v.push((prev, h));
            v.push((1, h));
            prev = h;
        }
        v.push((prev, self.output));
        v.push((1, self.output));
        if self.log_sigma {
            v.push((1, self.output));
        }
        v
    }

    pub fn num_params(&self) -> usize {
        self.layout().iter().map(|(r, c)| r * c).sum()
    }

    /// Initial flat parameters: LSTM U(-1/sqrt(H), 1/sqrt(H)) (PyTorch's),
    /// hidden layers N(0, 1/fan_in) with zero bias (the original's), the
    /// head Xavier-normal with gain `head_gain * 5/3` (tanh), log-sigma
    /// `log_sigma_init`.
    pub fn init(&self, rng: &mut ChaCha8Rng, head_gain: f64, log_sigma_init: f64) -> Vec<f32> {
        let mut out = Vec::with_capacity(self.num_params());
        let k = 1.0 / (self.lstm as f64).sqrt();
        for _ in 0..(self.input + self.lstm + 1) * 4 * self.lstm {
            out.push(rng.random_range(-k..k) as f32);
        }
        let mut prev = self.lstm;
        let mut normal = |n_in: usize, n_out: usize, std: f64, out: &mut Vec<f32>| {
            let d = Normal::new(0.0, std).expect("positive std");
            for _ in 0..n_in * n_out {
                out.push(d.sample(rng) as f32);
            }
            out.extend(std::iter::repeat_n(0.0f32, n_out));
        };
        for &h in &self.hidden {
            normal(prev, h, (1.0 / prev as f64).sqrt(), &mut out);
            prev = h;
        }
        let head_std = head_gain * 5.0 / 3.0 * (2.0 / (prev + self.output) as f64).sqrt();
        normal(prev, self.output, head_std, &mut out);
        if self.log_sigma {
            out.extend(std::iter::repeat_n(log_sigma_init as f32, self.output));
        }
        out
    }
}

/// One affine layer, its weights packed for the kernel: the trainer stores
/// W as [inputs x outputs] row-major; here each tile of [`TILE`] output
/// columns is one contiguous [inputs x TILE] block, then a tile of 4 if as
/// many columns are left, then the last columns as [inputs x rest].
#[derive(Debug, Clone, PartialEq)]
struct Layer {
    inputs: usize,
    packed: Vec<f32>,
    b: Vec<f32>,
}

/// Output columns per register tile, and batch rows per tile: 4 rows x 8
/// columns of f32 accumulators, a weight tile and a temporary fit the 16
/// SSE registers of the x86-64 baseline, so the kernel reads each weight
/// once per 4 rows and keeps every sum in a register. (Baseline SSE on
/// purpose: no FMA, so the same bits on every x86-64 machine.)
const TILE: usize = 8;
const ROWS: usize = 4;
/// Lanes of one SSE register: an input is broadcast over these.
const LANES: usize = 4;

/// The column tiles of a layer of `m` outputs: (first column, width).
fn column_tiles(m: usize) -> impl Iterator<Item = (usize, usize)> {
    let full = m / TILE * TILE;
    let four = if m - full >= 4 { 4 } else { 0 };
    (0..full)
        .step_by(TILE)
        .map(|j| (j, TILE))
        .chain((four > 0).then_some((full, 4)))
        .chain((full + four < m).then_some((full + four, m - full - four)))
}

impl Layer {
    fn new(inputs: usize, w: &[f32], b: Vec<f32>) -> Self {
        let m = b.len();
        let mut packed = Vec::with_capacity(w.len());
        for (j, width) in column_tiles(m) {
            for row in w.chunks_exact(m) {
                packed.extend_from_slice(&row[j..j + width]);
            }
        }
        Self { inputs, packed, b }
    }

    fn outputs(&self) -> usize {
        self.b.len()
    }

    /// out[r] = b + x[r] W for every row r of `x` ([rows x inputs]). Each
    /// output is b + x_0 w_0 + x_1 w_1 + ... summed in that order, whatever
    /// the batch (a row gives the same bits alone or in a batch). `xt` is
    /// scratch space.
    fn forward(&self, x: &[f32], out: &mut [f32], xt: &mut Vec<f32>) {
        let (k, m) = (self.inputs, self.outputs());
        for (xs, os) in x.chunks(ROWS * k).zip(out.chunks_mut(ROWS * m)) {
            let rows = xs.len() / k;
            // x transposed and broadcast: for each input i, the rows' x_i
            // each repeated over a register, so the kernel multiplies whole registers.
            xt.resize(k * rows * LANES, 0.0);
            for (i, at_i) in xt.chunks_exact_mut(rows * LANES).enumerate() {
                for (r, lanes) in at_i.chunks_exact_mut(LANES).enumerate() {
                    lanes.fill(xs[r * k + i]);
                }
            }
            match rows {
                4 => self.row_group::<4>(xt, os),
                3 => self.row_group::<3>(xt, os),
                2 => self.row_group::<2>(xt, os),
                _ => self.row_group::<1>(xt, os),
            }
        }
    }

    fn row_group<const R: usize>(&self, xt: &[f32], out: &mut [f32]) {
        let (k, m) = (self.inputs, self.outputs());
        let (xt, _) = xt.as_chunks::<LANES>();
        let (xt, _) = xt.as_chunks::<R>();
        let mut off = 0;
        for (j, width) in column_tiles(m) {
            let block = &self.packed[off..off + k * width];
            match width {
                TILE => self.tile::<R, TILE>(xt, block, j, out),
                4 => self.tile::<R, 4>(xt, block, j, out),
                _ => {
                    for q in 0..width {
                        for r in 0..R {
                            let mut s = self.b[j + q];
                            for (xv, w) in xt.iter().zip(block.chunks_exact(width)) {
                                s += xv[r][0] * w[q];
                            }
                            out[r * m + j + q] = s;
                        }
                    }
                }
            }
            off += k * width;
        }
    }

    /// The columns j..j + T of R rows: the accumulators stay in registers.
    fn tile<const R: usize, const T: usize>(&self, xt: &[[[f32; LANES]; R]], block: &[f32], j: usize, out: &mut [f32]) {
        let m = self.outputs();
        let mut acc = [[0.0f32; T]; R];
        for a in acc.iter_mut() {
            a.copy_from_slice(&self.b[j..j + T]);
        }
        let (block, _) = block.as_chunks::<T>();
        for (xv, wt) in xt.iter().zip(block) {
            for (a, xb) in acc.iter_mut().zip(xv) {
                // One broadcast register serves every lane group of the tile.
                for (sums, ws) in a.chunks_exact_mut(LANES).zip(wt.chunks_exact(LANES)) {
                    for ((s, x), w) in sums.iter_mut().zip(xb).zip(ws) {
                        *s += x * w;
                    }
                }
            }
        }
        for (r, a) in acc.iter().enumerate() {
            out[r * m + j..r * m + j + T].copy_from_slice(a);
        }
    }
}

/// e^x for the activations, branch-free so that loops over slices
/// vectorise: x = n ln 2 + r with |r| <= ln 2 / 2 (ln 2 split in two parts
/// for an exact product), e^r by its degree-6 minimax polynomial (the
/// Cephes coefficients), 2^n written into the exponent bits. Within 2 ulp
/// of e^x on [-87, 88]; arguments outside are clamped.
pub fn exp_f32(x: f32) -> f32 {
    const LOG2E: f32 = std::f32::consts::LOG2_E;
    const LN2_HI: f32 = 0.693_359_4;
    const LN2_LO: f32 = -2.121_944_4e-4;
    let x = x.clamp(-87.0, 88.0);
    // Round to nearest through the 1.5 x 2^23 shifter: n sits in the low mantissa bits.
    let t = x * LOG2E + 12_582_912.0;
    let n = t - 12_582_912.0;
    let r = x - n * LN2_HI - n * LN2_LO;
    let mut p = 1.987_569_1e-4f32;
    p = p * r + 1.398_199_9e-3;
    p = p * r + 8.333_452e-3;
    p = p * r + 4.166_579_6e-2;
    p = p * r + 1.666_666_5e-1;
    p = p * r + 0.5;
    let er = p * r * r + r + 1.0;
    // 2^n: n + 127 into the exponent field (the shift drops the shifter's bits).
    er * f32::from_bits(t.to_bits().wrapping_add(127) << 23)
}

pub fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + exp_f32(-x))
}

/// tanh, branch-free: an odd polynomial below |x| = 0.625 (the Cephes
/// coefficients, where 1 - 2 / (e^2x + 1) would cancel), that expression above.
pub fn tanh(x: f32) -> f32 {
    let a = x.abs();
    let s = x * x;
    let mut p = -5.704_988_7e-3f32;
    p = p * s + 2.063_909e-2;
    p = p * s - 5.373_971_6e-2;
    p = p * s + 1.333_144_2e-1;
    p = p * s - 3.333_328e-1;
    let small = p * s * a + a;
    let large = 1.0 - 2.0 / (exp_f32(2.0 * a.min(10.0)) + 1.0);
    (if a < 0.625 { small } else { large }).copysign(x)
}

/// A network's parameters as plain f32 arrays.
#[derive(Debug, Clone, PartialEq)]
pub struct Network {
    shape: NetShape,
    /// The LSTM gate layer, then the hidden layers, then the head.
    layers: Vec<Layer>,
    log_sigma: Vec<f32>,
}

/// Scratch buffers of [`Network::step`], reused across calls.
#[derive(Debug, Default, Clone)]
pub struct Scratch {
    xh: Vec<f32>,
    xt: Vec<f32>,
    gates: Vec<f32>,
    a: Vec<f32>,
    b: Vec<f32>,
}

impl Network {
    /// The network of `shape` from its flat parameters (the trainer's order).
    pub fn from_flat(shape: NetShape, flat: &[f32]) -> Result<Self, String> {
        if flat.len() != shape.num_params() {
            return Err(format!("{} parameters for a network of {}", flat.len(), shape.num_params()));
        }
        let layout = shape.layout();
        let mut off = 0;
        let mut take = |n: usize| {
            let v = flat[off..off + n].to_vec();
            off += n;
            v
        };
        let mut layers = Vec::new();
        for pair in layout.chunks_exact(2) {
            let ((r, c), (_, n)) = (pair[0], pair[1]);
            let w = take(r * c);
            layers.push(Layer::new(r, &w, take(n)));
        }
        let log_sigma = if shape.log_sigma { take(shape.output) } else { Vec::new() };
        Ok(Self { shape, layers, log_sigma })
    }

    pub fn shape(&self) -> &NetShape {
        &self.shape
    }

    /// The actor's state-independent log-sigma (empty for a critic).
    pub fn log_sigma(&self) -> &[f32] {
        &self.log_sigma
    }

    /// One step for a batch: `x` is [rows x input]; `h`, `c` ([rows x lstm])
    /// are advanced in place; `out` ([rows x output]) receives the head.
    pub fn step(&self, x: &[f32], h: &mut [f32], c: &mut [f32], out: &mut [f32], s: &mut Scratch) {
        let (d, hn) = (self.shape.input, self.shape.lstm);
        let rows = x.len() / d.max(1);
        debug_assert!(h.len() == rows * hn && c.len() == rows * hn && out.len() == rows * self.shape.output);
        // gates = b + [x, h] W.
        s.xh.clear();
        for (xr, hr) in x.chunks_exact(d).zip(h.chunks_exact(hn)) {
            s.xh.extend_from_slice(xr);
            s.xh.extend_from_slice(hr);
        }
        s.gates.resize(rows * 4 * hn, 0.0);
        self.layers[0].forward(&s.xh, &mut s.gates, &mut s.xt);
        // The activations one kind at a time over whole slices (independent
        // elements, so they vectorise and pipeline), then the cell update.
        for (g, (h, c)) in s.gates.chunks_exact_mut(4 * hn).zip(h.chunks_exact_mut(hn).zip(c.chunks_exact_mut(hn))) {
            let (ifg, o) = g.split_at_mut(3 * hn);
            let (if_, gg) = ifg.split_at_mut(2 * hn);
            if_.iter_mut().for_each(|v| *v = sigmoid(*v));
            o.iter_mut().for_each(|v| *v = sigmoid(*v));
            gg.iter_mut().for_each(|v| *v = tanh(*v));
            let (i, f) = if_.split_at(hn);
            for (((c, f), i), g) in c.iter_mut().zip(f).zip(i).zip(gg.iter()) {
                *c = f * *c + i * g;
            }
            for ((h, c), o) in h.iter_mut().zip(c.iter()).zip(o.iter()) {
                *h = o * tanh(*c);
            }
        }
        // tanh layers ping-pong between two buffers; the head writes `out`.
        let (mut a, mut b) = (std::mem::take(&mut s.a), std::mem::take(&mut s.b));
        let (head, hidden) = self.layers[1..].split_last().expect("a network has a head");
        for (k, layer) in hidden.iter().enumerate() {
            let src: &[f32] = if k == 0 { h } else { &a };
            b.resize(rows * layer.outputs(), 0.0);
            layer.forward(src, &mut b, &mut s.xt);
            b.iter_mut().for_each(|v| *v = tanh(*v));
            std::mem::swap(&mut a, &mut b);
        }
        head.forward(if hidden.is_empty() { h } else { &a }, out, &mut s.xt);
        (s.a, s.b) = (a, b);
    }
}

#[cfg(test)]
mod activation_tests {
    use super::*;

    #[test]
    fn exp_f32_is_within_two_ulp_and_tanh_sigmoid_follow() {
        let mut x = -87.0f32;
        while x < 88.0 {
            let want = f64::from(x).exp();
            let err = (f64::from(exp_f32(x)) - want).abs() / want;
            assert!(err < 2.0 * f64::from(f32::EPSILON), "exp({x}): relative error {err:e}");
            x += 0.001;
        }
        for x in [-30.0f32, -3.0, -0.7, -0.5, 0.0, 1e-3, 0.6, 0.7, 4.0, 30.0] {
            assert!((tanh(x) - x.tanh()).abs() <= 2.0 * f32::EPSILON * x.tanh().abs().max(1e-3), "tanh({x})");
            assert!((sigmoid(x) - 1.0 / (1.0 + (-x).exp())).abs() < 1e-6, "sigmoid({x})");
        }
    }
}

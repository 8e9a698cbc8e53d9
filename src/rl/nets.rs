//! The paper's recurrent actor and critic on tch, with every parameter of a
//! network living in one flat tensor (so Adam, gradient clipping and the
//! checkpoint each touch one tensor instead of one per layer).
//!
//! Layout of both networks: an LSTM cell (sequence length 1: the state of
//! each step is stored in the rollout and fed back in the update, as the
//! original code trained), then tanh MLP layers, then a linear head. The
//! actor's head gives the action means; its log-sigma is a separate,
//! state-independent parameter. The shapes and the initialisation are
//! [`crate::policy::net`]'s, which runs the same networks without libtorch.

use tch::{Kind, Tensor};

pub use crate::policy::NetShape;

/// One network: a flat parameter tensor and leaf views of it.
pub struct Net {
    pub shape: NetShape,
    /// All parameters, [num_params] f32.
    pub flat: Tensor,
    /// Leaf tensors sharing `flat`'s storage, requiring gradients.
    params: Vec<Tensor>,
}

impl Net {
    pub fn from_flat(shape: NetShape, values: &[f32]) -> Result<Self, String> {
        if values.len() != shape.num_params() {
            return Err(format!("{} parameters for a network of {}", values.len(), shape.num_params()));
        }
        let flat = Tensor::of_slice(values);
        let mut params = Vec::new();
        let mut off = 0i64;
        for (r, c) in shape.layout() {
            let n = (r * c) as i64;
            let view = flat.narrow(0, off, n).view([r as i64, c as i64]).detach().set_requires_grad(true);
            params.push(view);
            off += n;
        }
        Ok(Self { shape, flat, params })
    }

    pub fn to_vec(&self) -> Vec<f32> {
        Vec::<f32>::from(&self.flat)
    }

    /// Overwrites every parameter with `values` (the flat layout).
    pub fn load_values(&mut self, values: &[f32]) {
        tch::no_grad(|| {
            self.flat.copy_(&Tensor::of_slice(values));
        });
    }

    /// The LSTM cell: returns (h', c').
    pub fn lstm(&self, x: &Tensor, h: &Tensor, c: &Tensor) -> (Tensor, Tensor) {
        let gates = self.params[1].addmm(&Tensor::cat(&[x, h], 1), &self.params[0]);
        let g = gates.chunk(4, 1);
        let (i, f, gg, o) = (g[0].sigmoid(), g[1].sigmoid(), g[2].tanh(), g[3].sigmoid());
        let c2 = f * c + i * gg;
        let h2 = o * c2.tanh();
        (h2, c2)
    }

    /// MLP head on the LSTM output.
    pub fn head(&self, h: &Tensor) -> Tensor {
        let mut y = h.shallow_clone();
        let n = self.shape.hidden.len();
        for l in 0..n {
            y = self.params[3 + 2 * l].addmm(&y, &self.params[2 + 2 * l]).tanh();
        }
        self.params[3 + 2 * n].addmm(&y, &self.params[2 + 2 * n])
    }

    /// The fraction of the hidden tanh layers' outputs with |y| > `limit`
    /// over a batch (every unit of every layer, each sample): a unit there
    /// passes less than 1 - limit^2 of its gradient. 0 for a network
    /// without hidden layers.
    pub fn saturation(&self, x: &Tensor, h: &Tensor, c: &Tensor, limit: f64) -> f64 {
        tch::no_grad(|| {
            let (mut y, _) = self.lstm(x, h, c);
            let (mut saturated, mut total) = (0.0, 0.0);
            for l in 0..self.shape.hidden.len() {
                y = self.params[3 + 2 * l].addmm(&y, &self.params[2 + 2 * l]).tanh();
                saturated += y.abs().gt(limit).sum(Kind::Float).double_value(&[]);
                total += y.numel() as f64;
            }
            if total > 0.0 {
                saturated / total
            } else {
                0.0
            }
        })
    }

    /// (output, h', c') for a batch.
    pub fn forward(&self, x: &Tensor, h: &Tensor, c: &Tensor) -> (Tensor, Tensor, Tensor) {
        let (h2, c2) = self.lstm(x, h, c);
        (self.head(&h2), h2, c2)
    }

    /// (output, h', c') for the rows `idx` of a stored batch (a minibatch).
    pub fn forward_rows(&self, x: &Tensor, h: &Tensor, c: &Tensor, idx: &Tensor) -> (Tensor, Tensor, Tensor) {
        self.forward(&x.index_select(0, idx), &h.index_select(0, idx), &c.index_select(0, idx))
    }

    /// Multiplies the last layer's weights by `scale` and sets its bias b
    /// to b scale + shift: the output o of every input becomes
    /// o scale + shift.
    pub fn rescale_head(&mut self, scale: f64, shift: f64) {
        let n = self.shape.hidden.len();
        tch::no_grad(|| {
            let _ = self.params[2 + 2 * n].g_mul_scalar_(scale);
            let _ = self.params[3 + 2 * n].g_mul_scalar_(scale).g_add_scalar_(shift);
        });
    }

    /// The actor's log-sigma, [1, output].
    pub fn log_sigma(&self) -> &Tensor {
        self.params.last().expect("actor has a log-sigma")
    }

    /// The gradient of every parameter as one flat tensor (zeros where none),
    /// written into `out` (allocated on first use, then reused).
    pub fn flat_grad_into(&self, out: &mut Option<Tensor>) -> Tensor {
        let parts: Vec<Tensor> = self
            .params
            .iter()
            .map(|p| {
                let g = p.grad();
                if g.defined() {
                    g.view([-1])
                } else {
                    Tensor::zeros(&[p.numel() as i64], (Kind::Float, tch::Device::Cpu))
                }
            })
            .collect();
        match out {
            Some(buf) => Tensor::cat_out(buf, &parts, 0),
            None => {
                let buf = Tensor::cat(&parts, 0);
                *out = Some(buf.shallow_clone());
                buf
            }
        }
    }

    pub fn zero_grad(&mut self) {
        for p in &mut self.params {
            p.zero_grad();
        }
    }
}

/// log N(a; mu, sigma) summed over the action dimensions.
pub fn gaussian_log_prob(a: &[f64], mu: &[f64], log_sigma: &[f64]) -> f64 {
    const HALF_LN_2PI: f64 = 0.918_938_533_204_672_7;
    a.iter()
        .zip(mu)
        .zip(log_sigma)
        .map(|((a, m), ls)| {
            let z = (a - m) / ls.exp();
            -0.5 * z * z - ls - HALF_LN_2PI
        })
        .sum()
}

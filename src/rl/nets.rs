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

    /// (output, h', c') for a batch.
    pub fn forward(&self, x: &Tensor, h: &Tensor, c: &Tensor) -> (Tensor, Tensor, Tensor) {
        let (h2, c2) = self.lstm(x, h, c);
        (self.head(&h2), h2, c2)
    }

    /// (output, h', c') for the rows `idx` of a stored batch (a minibatch).
    pub fn forward_rows(&self, x: &Tensor, h: &Tensor, c: &Tensor, idx: &Tensor) -> (Tensor, Tensor, Tensor) {
        self.forward(&x.index_select(0, idx), &h.index_select(0, idx), &c.index_select(0, idx))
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

/// Adam on a flat parameter tensor, its state saved with the checkpoint.
///
/// Every operation of a step works in place on persistent buffers: a step
/// on the critic's 276k parameters allocating its temporaries took twice as
/// long as the critic's forward pass, nearly all of it in page faults on
/// the fresh megabyte-sized allocations.
pub struct Adam {
    pub m: Tensor,
    pub v: Tensor,
    pub steps: i64,
    scratch: Tensor,
    /// The flat gradient, reused across steps.
    grad: Option<Tensor>,
}

pub const ADAM_BETAS: (f64, f64) = (0.9, 0.999);
pub const ADAM_EPS: f64 = 1e-8;
/// Steps between two flushes of subnormal moments to zero.
pub const ADAM_FLUSH_EVERY: i64 = 32;

impl Adam {
    pub fn new(n: usize) -> Self {
        let z = || Tensor::zeros(&[n as i64], (Kind::Float, tch::Device::Cpu));
        Self { m: z(), v: z(), steps: 0, scratch: z(), grad: None }
    }

    /// Restores moments read from a checkpoint.
    pub fn with_moments(m: Tensor, v: Tensor, steps: i64) -> Self {
        let scratch = m.zeros_like();
        Self { m, v, steps, scratch, grad: None }
    }

    pub fn reset(&mut self) {
        let _ = self.m.zero_();
        let _ = self.v.zero_();
        self.steps = 0;
    }

    /// One step on `net`'s current gradients; returns the gradient norm
    /// before clipping.
    pub fn step_net(&mut self, net: &mut Net, lr: f64, max_norm: f64) -> f64 {
        let mut grad = net.flat_grad_into(&mut self.grad);
        self.step(&mut net.flat, &mut grad, lr, max_norm)
    }

    /// Clips `grad` to `max_norm` (total L2 norm) and applies one Adam
    /// step to `flat`; returns the norm before clipping. `grad` is used as
    /// scratch space and left scaled.
    pub fn step(&mut self, flat: &mut Tensor, grad: &mut Tensor, lr: f64, max_norm: f64) -> f64 {
        tch::no_grad(|| {
            let norm = grad.norm().double_value(&[]);
            let scale = if norm.is_finite() && norm > max_norm { max_norm / (norm + 1e-6) } else { 1.0 };
            if scale < 1.0 {
                let _ = grad.g_mul_scalar_(scale);
            }
            self.steps += 1;
            let (b1, b2) = ADAM_BETAS;
            let bc1 = 1.0 - b1.powi(self.steps as i32);
            let bc2 = 1.0 - b2.powi(self.steps as i32);
            // m <- b1 m + (1 - b1) g;  v <- b2 v + (1 - b2) g^2
            let _ = self.m.lerp_(grad, 1.0 - b1);
            let _ = self.v.g_mul_scalar_(b2);
            let _ = grad.g_mul_scalar_((1.0 - b2).sqrt());
            let _ = self.v.addcmul_(grad, grad);
            // p <- p - lr (m / bc1) / (sqrt(v / bc2) + eps), written as
            // p + m / d with d = -(bc1 / lr) (sqrt(v) / sqrt(bc2) + eps).
            let _ = self.v.sqrt_out(&self.scratch);
            let _ = self.scratch.g_div_scalar_(bc2.sqrt());
            let _ = self.scratch.g_add_scalar_(ADAM_EPS);
            let _ = self.scratch.g_mul_scalar_(-bc1 / lr);
            let _ = flat.addcdiv_(&self.m, &self.scratch);
            if self.steps % ADAM_FLUSH_EVERY == 0 {
                flush_subnormals(&mut self.m);
                flush_subnormals(&mut self.v);
            }
            norm
        })
    }
}

/// Sets the subnormal entries of `t` to zero.
///
/// The moments of a parameter whose gradient is exactly zero (an LSTM
/// input weight of an observation channel that stays 0) decay by beta each
/// step into the subnormal range and stay there: round-to-nearest keeps
/// 0.9 x the smallest subnormal at the smallest subnormal. Every later
/// step's arithmetic on such a value takes a microcode assist; in
/// H-infinity-PPO training 56 % of the critic's first moments ended
/// subnormal and the last epochs ran at a third of the speed. Zero instead
/// changes no parameter: m / (sqrt(v) + eps) of a subnormal m is below the
/// rounding of any normal parameter.
pub fn flush_subnormals(t: &mut Tensor) {
    let tiny = t.abs().lt(f32::MIN_POSITIVE as f64);
    let _ = t.masked_fill_(&tiny, 0.0);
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

//! Adam on a flat parameter tensor (one tensor per network), in place on
//! persistent buffers, its moments saved with the checkpoint.

use super::nets::Net;
use tch::{Kind, Tensor};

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

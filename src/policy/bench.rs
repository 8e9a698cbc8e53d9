//! The forward-pass figure of `blimpsim bench`: the bundled blimp actor
//! (`models/policies/physical-blimp-hinf-ppo`, a 64-unit LSTM and three 64-unit
//! layers) for one batched step of [`ROWS`] environments, the paper's
//! N_env, here in plain Rust; `rl::bench` times the same inputs on tch.

use super::{default_policy_dir, Policy, PolicyError, Scratch};
use std::time::Instant;

/// Environments per batched step.
pub const ROWS: usize = 7;
/// Steps per timed round (the LSTM state carries through them).
pub const STEPS: usize = 2000;

/// The bundled policy the figure is measured on.
pub fn bundled() -> Result<Policy, PolicyError> {
    Policy::load(&default_policy_dir("physical-blimp-hinf-ppo"))
}

/// The observations of step `t`: [ROWS x dim] values in [-1, 1], different
/// per row and step (the same for both implementations).
pub fn inputs(dim: usize, t: usize) -> Vec<f32> {
    (0..ROWS * dim).map(|i| ((i * 7 + t * 3) as f32 * 0.37).sin()).collect()
}

/// Microseconds per batched step of the Rust forward pass, best of `rounds`.
pub fn rust_forward_us(policy: &Policy, rounds: usize) -> f64 {
    let net = policy.actor();
    let d = net.shape().input;
    let xs: Vec<Vec<f32>> = (0..16).map(|t| inputs(d, t)).collect();
    let mut state = policy.zero_state(ROWS);
    let mut mean = vec![0.0f32; ROWS * net.shape().output];
    let mut scratch = Scratch::default();
    let mut best = f64::INFINITY;
    for _ in 0..rounds.max(1) {
        let t = Instant::now();
        for k in 0..STEPS {
            net.step(&xs[k % xs.len()], &mut state.h, &mut state.c, &mut mean, &mut scratch);
            std::hint::black_box(&mean);
        }
        best = best.min(t.elapsed().as_secs_f64() * 1e6 / STEPS as f64);
    }
    best
}

//! The plain-Rust training arithmetic (`rl::dense`) against libtorch's
//! autograd on the same networks: the output and every parameter's
//! gradient of sum(d_out . output).

use blimpsim::policy::NetShape;
use blimpsim::rl::dense::{backward, forward, Activations, Scratch};
use blimpsim::rl::nets::Net;
use rand::{Rng, SeedableRng};
use tch::{Kind, Tensor};

fn check(shape: NetShape, rows: usize, seed: u64) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    // A large head gain so the head's gradient is not tiny next to the rest.
    let params = shape.init(&mut rng, 1.0, -0.5);
    let mut rand_vec = |n: usize, scale: f32| -> Vec<f32> { (0..n).map(|_| rng.random_range(-scale..scale)).collect() };
    let x = rand_vec(rows * shape.input, 2.0);
    let h = rand_vec(rows * shape.lstm, 0.8);
    let c = rand_vec(rows * shape.lstm, 1.5);
    let d_out = rand_vec(rows * shape.output, 1.0);

    let mut act = Activations::default();
    forward(&shape, &params, &x, &h, &c, &mut act);
    let mut grad = vec![0.0f32; params.len()];
    backward(&shape, &params, &act, &d_out, &mut grad, &mut Scratch::default());

    let net = Net::from_flat(shape.clone(), &params).unwrap();
    let t = |v: &[f32], cols: usize| Tensor::of_slice(v).view([rows as i64, cols as i64]);
    let (out, _, _) = net.forward(&t(&x, shape.input), &t(&h, shape.lstm), &t(&c, shape.lstm));
    (&out * t(&d_out, shape.output)).sum(Kind::Float).backward();
    let want_out = Vec::<f32>::from(out.detach().view([-1]));
    let mut buf = None;
    let want_grad = Vec::<f32>::from(net.flat_grad_into(&mut buf));

    let worst = |a: &[f32], b: &[f32]| {
        let scale = b.iter().fold(0f32, |m, v| m.max(v.abs())).max(1e-3);
        a.iter().zip(b).map(|(p, q)| (p - q).abs() / scale).fold(0f32, f32::max)
    };
    assert!(worst(act.output(), &want_out) < 2e-5, "output off by {}", worst(act.output(), &want_out));
    // Block by block, each against its own largest entry.
    let mut at = 0;
    for (i, (r, cols)) in shape.layout().into_iter().enumerate() {
        let n = r * cols;
        let last_is_sigma = shape.log_sigma && i + 1 == shape.layout().len();
        if !last_is_sigma {
            let e = worst(&grad[at..at + n], &want_grad[at..at + n]);
            assert!(e < 1e-4, "{shape:?} block {i} ({r} x {cols}): gradient off by {e} of its largest entry");
        }
        at += n;
    }
}

#[test]
fn dense_matches_autograd_on_the_critic_and_actor_shapes() {
    // The paper's blimp critic and actor, and a net without hidden layers.
    check(NetShape { input: 8, lstm: 196, hidden: vec![196, 196, 196], output: 1, log_sigma: false }, 128, 1);
    check(NetShape { input: 8, lstm: 64, hidden: vec![64, 64, 64], output: 4, log_sigma: true }, 64, 2);
    check(NetShape { input: 3, lstm: 5, hidden: vec![], output: 2, log_sigma: false }, 7, 3);
}

/// The one-pass Adam against libtorch's in-place one: the same parameters
/// and moments after 40 steps (clipping on, the subnormal flush at step 32
/// included) on the same gradients.
#[test]
fn dense_adam_steps_as_the_libtorch_adam() {
    use blimpsim::rl::adam::Adam;
    use blimpsim::rl::dense::DenseAdam;
    let n = 1000;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let mut p: Vec<f32> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
    let mut flat = Tensor::of_slice(&p);
    let (mut torch, mut dense) = (Adam::new(n), DenseAdam { m: vec![0.0; n], v: vec![0.0; n], steps: 0 });
    for step in 0..40 {
        // Every fourth gradient is large enough to be clipped; one entry is always 0.
        let scale = if step % 4 == 0 { 3.0 } else { 0.01 };
        let g: Vec<f32> = (0..n).map(|i| if i == 7 { 0.0 } else { rng.random_range(-scale..scale) }).collect();
        let nt = torch.step(&mut flat, &mut Tensor::of_slice(&g), 1e-3, 0.5);
        let nd = dense.step(&mut p, &g, 1e-3, 0.5);
        assert!((nt - nd).abs() <= 1e-5 * nt, "step {step}: norms {nt} vs {nd}");
    }
    let want = Vec::<f32>::from(&flat);
    let worst = p.iter().zip(&want).map(|(a, b)| (a - b).abs()).fold(0f32, f32::max);
    assert!(worst < 1e-6, "parameters differ by {worst}");
    let m = Vec::<f32>::from(&torch.m);
    let worst_m = dense.m.iter().zip(&m).map(|(a, b)| (a - b).abs() / b.abs().max(1e-3)).fold(0f32, f32::max);
    assert!(worst_m < 1e-5, "first moments differ by {worst_m} (relative)");
    assert_eq!(torch.steps, dense.steps);
}

/// The actor's clipped PPO objective in plain Rust against autograd on the
/// same objective as libtorch's `actor_pass` writes it (the Gaussian
/// log-probability with its log-sigma parameter, the ratio, the clipped
/// surrogate, the entropy bonus, advantages standardised per minibatch):
/// the loss, KL, entropy and clip fraction, and every parameter's gradient
/// including the log-sigma's, on a minibatch where about half the ratios
/// fall outside the clip range on either side.
#[test]
fn dense_actor_objective_and_gradient_match_autograd() {
    use blimpsim::rl::config::KlRule;
    use blimpsim::rl::dense::{ActorRows, DenseActor, DenseAdam, PpoLoss};
    use blimpsim::rl::ppo::clipped_surrogate;
    const HALF_LN_2PI_E: f64 = 1.418_938_533_204_672_7;
    let shape = NetShape { input: 8, lstm: 64, hidden: vec![64, 64], output: 4, log_sigma: true };
    let (n, m, clip, ent_coef) = (96usize, 64usize, 0.2f32, 0.01f32);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let params = shape.init(&mut rng, 1.0, -0.7);
    let mut rand_vec =
        |len: usize, lo: f32, hi: f32| -> Vec<f32> { (0..len).map(|_| rng.random_range(lo..hi)).collect() };
    let obs = rand_vec(n * shape.input, -2.0, 2.0);
    let h = rand_vec(n * shape.lstm, -0.8, 0.8);
    let c = rand_vec(n * shape.lstm, -1.5, 1.5);
    let actions = rand_vec(n * shape.output, -1.0, 1.0);
    let adv = rand_vec(n, -2.0, 3.0);
    let shift = rand_vec(n, -0.4, 0.4);
    // Every other row of the buffer, backwards: the gathering is tested too.
    let idx: Vec<i64> = (0..m as i64).map(|k| (n as i64 - 1 - k * 3 / 2) % n as i64).collect();

    let net = Net::from_flat(shape.clone(), &params).unwrap();
    let t = |v: &[f32], cols: usize| Tensor::of_slice(v).view([(v.len() / cols) as i64, cols as i64]);
    let (obs_t, h_t, c_t, a_t) =
        (t(&obs, shape.input), t(&h, shape.lstm), t(&c, shape.lstm), t(&actions, shape.output));
    let log_prob = |mu: &Tensor| {
        let ls = net.log_sigma();
        let z = (&a_t - mu) * (-ls).exp();
        (z.square() * -0.5 - ls - 0.918_938_533_204_672_7).sum_dim_intlist([1i64].as_slice(), false, Kind::Float)
    };
    // The old log-probabilities: the current ones shifted, so the ratios spread over [0.67, 1.49].
    let logp_now = tch::no_grad(|| Vec::<f32>::from(log_prob(&net.forward(&obs_t, &h_t, &c_t).0)));
    let logp_old: Vec<f32> = logp_now.iter().zip(&shift).map(|(l, s)| l + s).collect();

    let idx_t = Tensor::of_slice(&idx);
    let (mu_all, _, _) = net.forward(&obs_t, &h_t, &c_t);
    let logp = log_prob(&mu_all).index_select(0, &idx_t);
    let logratio = logp - Tensor::of_slice(&logp_old).index_select(0, &idx_t);
    let ratio = logratio.exp();
    let a_b = Tensor::of_slice(&adv).index_select(0, &idx_t);
    let a_b = (&a_b - a_b.mean(Kind::Float)) / (a_b.std(true) + 1e-8);
    let (pg, frac) = clipped_surrogate(&ratio, &a_b, f64::from(clip));
    let entropy = (net.log_sigma() + HALF_LN_2PI_E).sum(Kind::Float);
    let kl = ((ratio.shallow_clone() - 1.0) - &logratio).mean(Kind::Float).double_value(&[]);
    (&pg - &entropy * f64::from(ent_coef)).backward();
    let want_grad = Vec::<f32>::from(net.flat_grad_into(&mut None));

    let rows = ActorRows { obs, h, c, actions, logp_old, adv };
    let adam = DenseAdam { m: vec![0.0; params.len()], v: vec![0.0; params.len()], steps: 0 };
    let mut dense = DenseActor::new(shape.clone(), params.clone(), adam);
    let loss = PpoLoss { clip, ent_coef, norm_adv_minibatch: true, kl_rule: KlRule::StopEpoch };
    let e = dense.evaluate(&rows, &idx, &loss);
    let close = |name: &str, got: f64, want: f64| {
        assert!((got - want).abs() <= 1e-5 * want.abs().max(1.0), "{name}: {got} against autograd's {want}");
    };
    close("policy loss", e.policy_loss, pg.double_value(&[]));
    close("entropy", e.entropy, entropy.double_value(&[]));
    close("approx KL", e.approx_kl, kl);
    close("clip fraction", e.clip_fraction, frac.double_value(&[]));
    assert!((0.2..0.8).contains(&e.clip_fraction), "clip fraction {}: the test needs both sides", e.clip_fraction);
    let grad = dense.gradient().to_vec();
    let mut at = 0;
    for (i, (r, cols)) in shape.layout().into_iter().enumerate() {
        let len = r * cols;
        let (got, want) = (&grad[at..at + len], &want_grad[at..at + len]);
        let scale = want.iter().fold(0f32, |a, v| a.max(v.abs())).max(1e-6);
        let worst = got.iter().zip(want).map(|(p, q)| (p - q).abs() / scale).fold(0f32, f32::max);
        assert!(worst < 1e-4, "block {i} ({r} x {cols}): gradient off by {worst} of its largest entry {scale}");
        at += len;
    }
}

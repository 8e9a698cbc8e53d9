//! Temporary: where a critic minibatch step's time goes.
use blimpsim::rl::adam::Adam;
use blimpsim::rl::nets::Net;
use blimpsim::rl::ppo::PpoConfig;
use blimpsim::env::EnvKind;
use rand::SeedableRng;
use std::time::Instant;
use tch::{Kind, Tensor};

fn main() {
    blimpsim::rl::set_torch_threads(1);
    let cfg = PpoConfig::default_preset(EnvKind::Blimp);
    let which = std::env::args().nth(1).unwrap_or("critic".into());
    let shape = if which == "critic" { cfg.critic_shape(8) } else { cfg.actor_shape(8, 4) };
    let hn = shape.lstm;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut net = Net::from_flat(shape.clone(), &shape.init(&mut rng, 0.6, -1.0)).unwrap();
    let mut opt = Adam::new(shape.num_params());
    let m = 13440i64;
    let obs = Tensor::randn(&[m, 8], (Kind::Float, tch::Device::Cpu));
    let h = Tensor::randn(&[m, hn as i64], (Kind::Float, tch::Device::Cpu)) * 0.1;
    let c = Tensor::randn(&[m, hn as i64], (Kind::Float, tch::Device::Cpu)) * 0.1;
    let out_dim = shape.output as i64;
    let ret = Tensor::randn(&[m, out_dim], (Kind::Float, tch::Device::Cpu));
    let order: Vec<i64> = (0..m).rev().collect();
    let steps = 105 * 2;
    let time = |label: &str, f: &mut dyn FnMut(&Tensor)| {
        let t = Instant::now();
        for k in 0..steps {
            let chunk = &order[(k % 105) * 128..(k % 105 + 1) * 128];
            let idx = Tensor::of_slice(chunk);
            f(&idx);
        }
        println!("{label:40} {:8.1} us/step", t.elapsed().as_secs_f64() * 1e6 / steps as f64);
    };
    time("index_select x3", &mut |idx| {
        let _ = (obs.index_select(0, idx), h.index_select(0, idx), c.index_select(0, idx));
    });
    time("forward (no grad)", &mut |idx| {
        tch::no_grad(|| {
            let _ = net.forward_rows(&obs, &h, &c, idx);
        })
    });
    time("forward + loss", &mut |idx| {
        let (v, _, _) = net.forward_rows(&obs, &h, &c, idx);
        let _ = (v - ret.index_select(0, idx)).square().mean(Kind::Float);
    });
    time("forward + loss + backward", &mut |idx| {
        let (v, _, _) = net.forward_rows(&obs, &h, &c, idx);
        let loss = (v - ret.index_select(0, idx)).square().mean(Kind::Float);
        net.zero_grad();
        loss.backward();
    });
    let mut flat = None;
    time("... + flat_grad_into", &mut |idx| {
        let (v, _, _) = net.forward_rows(&obs, &h, &c, idx);
        let loss = (v - ret.index_select(0, idx)).square().mean(Kind::Float);
        net.zero_grad();
        loss.backward();
        let _ = net.flat_grad_into(&mut flat);
    });
    time("... + adam (full step)", &mut |idx| {
        let (v, _, _) = net.forward_rows(&obs, &h, &c, idx);
        let loss = (v - ret.index_select(0, idx)).square().mean(Kind::Float);
        net.zero_grad();
        loss.backward();
        opt.step_net(&mut net, 1e-4, 0.5);
        let _ = loss.double_value(&[]);
    });
    let mut g = Tensor::randn(&[shape.num_params() as i64], (Kind::Float, tch::Device::Cpu));
    let mut p = g.copy();
    time("adam alone", &mut |_| {
        opt.step(&mut p, &mut g, 1e-4, 0.5);
    });
}

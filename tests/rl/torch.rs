//! Proves the tch 0.10.3 / libtorch 1.13 dependency: an LSTM runs and its
//! gradient flows.

use tch::nn::{self, Module, OptimizerConfig, RNN};
use tch::{Device, Kind, Tensor};

#[test]
fn lstm_runs_and_learns_a_constant() {
    tch::manual_seed(7);
    let vs = nn::VarStore::new(Device::Cpu);
    let lstm = nn::lstm(vs.root() / "lstm", 3, 8, Default::default());
    let head = nn::linear(vs.root() / "head", 8, 1, Default::default());
    let mut opt = nn::Adam::default().build(&vs, 1e-2).unwrap();
    let input = Tensor::randn(&[4, 5, 3], (Kind::Float, Device::Cpu)); // batch, seq, feature
    let target = Tensor::full(&[4, 5, 1], 0.5, (Kind::Float, Device::Cpu));
    let loss_of = |lstm: &nn::LSTM, head: &nn::Linear| {
        let (out, _) = lstm.seq(&input);
        assert_eq!(out.size(), vec![4, 5, 8]);
        (head.forward(&out) - &target).pow_tensor_scalar(2).mean(Kind::Float)
    };
    let first = f64::from(loss_of(&lstm, &head));
    for _ in 0..100 {
        let loss = loss_of(&lstm, &head);
        opt.backward_step(&loss);
    }
    let last = f64::from(loss_of(&lstm, &head));
    assert!(last < 0.1 * first, "loss {first} -> {last}");
}

//! Dev probe: how many subnormal f32 values a checkpoint's tensors hold.
//! Usage: denormal_probe CHECKPOINT.pt
fn main() {
    let path = std::env::args().nth(1).expect("a checkpoint path");
    let (_, tensors) = blimpsim::rl::ppo::read_checkpoint(std::path::Path::new(&path)).expect("checkpoint");
    for (name, t) in tensors {
        if t.kind() != tch::Kind::Float {
            continue;
        }
        let v = Vec::<f32>::from(&t.flatten(0, -1));
        let sub = v.iter().filter(|x| x.is_subnormal()).count();
        let tiny = v.iter().filter(|x| **x != 0.0 && x.abs() < 1e-30).count();
        println!("{name:>16}: {} values, {sub} subnormal, {tiny} below 1e-30", v.len());
    }
}

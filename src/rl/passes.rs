//! The update's passes on one or two threads. The actor and the critic
//! share no parameter, and the actor's pass k needs only the advantages as
//! they are after the critic's pass k, so with two threads the actor's pass
//! k runs beside the critic's pass k + 1: every operation sees the inputs it
//! sees on one thread, in the same order per network, and the parameters
//! come out bit for bit the same (tested), in 0.7 of the wall time.

/// One pass per entry of `orders` for both networks: the critic's first,
/// then for each k `before_actor` (recomputing advantages, when asked) and
/// the actor's pass k, with the critic's pass k + 1 after it (`threads` 1)
/// or beside it on a second thread (`threads` 2).
pub(super) fn run<C, A: Send>(
    threads: usize,
    orders: &[Vec<i64>],
    critic: &mut C,
    actor: &mut A,
    mut critic_pass: impl FnMut(&mut C, &[i64]),
    actor_pass: impl Fn(&mut A, &[i64]) + Sync,
    mut before_actor: impl FnMut(&C, &mut A),
) {
    if let Some(first) = orders.first() {
        critic_pass(critic, first);
    }
    for (k, this_pass) in orders.iter().enumerate() {
        before_actor(critic, actor);
        let next = orders.get(k + 1);
        if threads <= 1 {
            actor_pass(actor, this_pass);
            if let Some(o) = next {
                critic_pass(critic, o);
            }
            continue;
        }
        std::thread::scope(|scope| {
            // The actor's side goes over as `&mut`: a tch Tensor is Send but not Sync.
            let (actor, pass) = (&mut *actor, &actor_pass);
            let worker = scope.spawn(move || pass(actor, this_pass));
            if let Some(o) = next {
                critic_pass(critic, o);
            }
            worker.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic));
        });
    }
}

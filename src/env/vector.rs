//! A vectorised runner: N environments stepped on worker threads with
//! auto-reset.
//!
//! Determinism: every environment owns all of its state and random streams,
//! and the seed of its k-th episode is a pure function of (base seed, its
//! index, k). Threads only decide *where* an environment is stepped, never
//! what it computes, so trajectories are identical for any thread count.

use super::api::{splitmix64, BoxSpace, Env, EnvError, Observation, StepInfo};

/// One environment's result from a vectorised step (Gymnasium's
/// auto-reset convention).
#[derive(Debug, Clone, PartialEq)]
pub struct VecStep {
    /// The observation to act on next: after a finished episode, the first
    /// observation of the new one.
    pub observation: Observation,
    pub reward: f64,
    pub terminated: bool,
    pub truncated: bool,
    pub info: StepInfo,
    /// The last observation of the finished episode (when it finished).
    pub final_observation: Option<Observation>,
}

/// The seed of episode `episode` of environment `index` under `base_seed`.
pub fn episode_seed(base_seed: u64, index: usize, episode: u64) -> u64 {
    splitmix64(splitmix64(base_seed ^ splitmix64(index as u64)).wrapping_add(episode))
}

struct Slot<E> {
    env: E,
    episode: u64,
}

pub struct VecEnv<E: Env> {
    slots: Vec<Slot<E>>,
    threads: usize,
    base_seed: u64,
    started: bool,
}

impl<E: Env> VecEnv<E> {
    /// `threads` = 0 uses the available parallelism; it is capped at the
    /// number of environments.
    pub fn new(envs: Vec<E>, threads: usize) -> Result<Self, EnvError> {
        if envs.is_empty() {
            return Err(EnvError::Config("a vectorised runner needs at least one environment".into()));
        }
        let (o, a) = (envs[0].observation_space(), envs[0].action_space());
        if envs.iter().any(|e| e.observation_space() != o || e.action_space() != a) {
            return Err(EnvError::Config("all environments must share their spaces".into()));
        }
        let threads = if threads == 0 {
            std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
        } else {
            threads
        };
        let threads = threads.min(envs.len()).max(1);
        Ok(Self {
            slots: envs.into_iter().map(|env| Slot { env, episode: 0 }).collect(),
            threads,
            base_seed: 0,
            started: false,
        })
    }

    pub fn num_envs(&self) -> usize {
        self.slots.len()
    }
    pub fn threads(&self) -> usize {
        self.threads
    }
    pub fn observation_space(&self) -> BoxSpace {
        self.slots[0].env.observation_space()
    }
    pub fn action_space(&self) -> BoxSpace {
        self.slots[0].env.action_space()
    }
    pub fn env(&self, index: usize) -> &E {
        &self.slots[index].env
    }
    pub fn env_mut(&mut self, index: usize) -> &mut E {
        &mut self.slots[index].env
    }
    /// Episodes finished so far by each environment.
    pub fn episodes(&self) -> Vec<u64> {
        self.slots.iter().map(|s| s.episode).collect()
    }

    /// Resets every environment; environment i starts episode 0 with
    /// `episode_seed(seed, i, 0)`.
    pub fn reset(&mut self, seed: u64) -> Result<Vec<Observation>, EnvError> {
        self.base_seed = seed;
        for s in &mut self.slots {
            s.episode = 0;
        }
        let out = self.par_map(|i, slot| {
            slot.env.reset(episode_seed(seed, i, 0))
        })?;
        self.started = true;
        Ok(out)
    }

    /// Steps every environment with its action; finished episodes are reset
    /// immediately with the next episode seed.
    pub fn step(&mut self, actions: &[Vec<f64>]) -> Result<Vec<VecStep>, EnvError> {
        if !self.started {
            return Err(EnvError::NeedsReset);
        }
        if actions.len() != self.slots.len() {
            return Err(EnvError::Config(format!(
                "got {} actions for {} environments",
                actions.len(),
                self.slots.len()
            )));
        }
        let base = self.base_seed;
        self.par_map(|i, slot| {
            let r = slot.env.step(&actions[i])?;
            if r.terminated || r.truncated {
                slot.episode += 1;
                let obs = slot.env.reset(episode_seed(base, i, slot.episode))?;
                Ok(VecStep {
                    observation: obs,
                    reward: r.reward,
                    terminated: r.terminated,
                    truncated: r.truncated,
                    info: r.info,
                    final_observation: Some(r.observation),
                })
            } else {
                Ok(VecStep {
                    observation: r.observation,
                    reward: r.reward,
                    terminated: false,
                    truncated: false,
                    info: r.info,
                    final_observation: None,
                })
            }
        })
    }

    /// Runs `f` on every slot, contiguous chunks per thread, results in
    /// environment order; the first error (lowest index) wins.
    fn par_map<R: Send>(
        &mut self,
        f: impl Fn(usize, &mut Slot<E>) -> Result<R, EnvError> + Sync,
    ) -> Result<Vec<R>, EnvError> {
        let n = self.slots.len();
        let wrap = |i: usize, e: EnvError| EnvError::InVector { index: i, source: Box::new(e) };
        if self.threads <= 1 {
            return self
                .slots
                .iter_mut()
                .enumerate()
                .map(|(i, s)| f(i, s).map_err(|e| wrap(i, e)))
                .collect();
        }
        let chunk = n.div_ceil(self.threads);
        let f = &f;
        let run_chunk = move |c: usize, slots: &mut [Slot<E>]| {
            slots
                .iter_mut()
                .enumerate()
                .map(|(j, s)| {
                    let i = c * chunk + j;
                    f(i, s).map_err(|e| wrap(i, e))
                })
                .collect::<Vec<_>>()
        };
        let mut results: Vec<Result<R, EnvError>> = Vec::with_capacity(n);
        std::thread::scope(|scope| {
            let mut chunks = self.slots.chunks_mut(chunk).enumerate();
            // The calling thread steps the first chunk itself: one spawn fewer.
            let (c0, first) = chunks.next().expect("at least one environment");
            let handles: Vec<_> = chunks.map(|(c, slots)| scope.spawn(move || run_chunk(c, slots))).collect();
            results.extend(run_chunk(c0, first));
            for h in handles {
                match h.join() {
                    Ok(v) => results.extend(v),
                    Err(p) => std::panic::resume_unwind(p),
                }
            }
        });
        results.into_iter().collect()
    }
}

/// Environment steps per wall-clock second of `vec` over `steps` vector steps
/// with the zero action (q = 1 flies the base controller), for benchmarks.
pub fn measure_step_rate<E: Env>(vec: &mut VecEnv<E>, seed: u64, steps: usize) -> Result<f64, EnvError> {
    let zero = vec![vec![0.0; vec.action_space().dim()]; vec.num_envs()];
    vec.reset(seed)?;
    let t0 = std::time::Instant::now();
    for _ in 0..steps {
        vec.step(&zero)?;
    }
    let dt = t0.elapsed().as_secs_f64().max(1e-9);
    Ok((steps * vec.num_envs()) as f64 / dt)
}

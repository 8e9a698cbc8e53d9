"""Residual PPO on blimpsim's training task, in the style of CleanRL's
one-file ppo_continuous_action.py, on PyTorch and blimpsim's native vector env.

The agent's action is the residual a_rl; the env mixes it with the
H-infinity controller's command at the q it shows in the observation (drawn
every step from U(0, 1), as `blimpsim train --q-dist uniform:0,1` does).
This is a plain feed-forward PPO, not the paper's LSTM agent: an example of
driving blimpsim from a standard training loop, not a reproduction.

    python examples/python/train_residual_ppo.py --total-steps 200000 --out runs/ppo

Every update appends a row to OUT/metrics.csv (global step, mean return of
the episodes finished since the last row, losses, steps/s).
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn as nn
from torch.distributions.normal import Normal

import blimpsim


def parse_args() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--env-id", default="blimpsim/BlimpWaypoints-v0")
    p.add_argument("--controller", default="hinf", help="base controller: hinf, pid or none")
    p.add_argument("--num-envs", type=int, default=4)
    p.add_argument("--threads", type=int, default=0, help="env worker threads (0: every core)")
    p.add_argument("--total-steps", type=int, default=200_000, help="env steps over all envs")
    p.add_argument("--num-steps", type=int, default=256, help="rollout steps per env per update")
    p.add_argument("--episode-steps", type=int, default=None, help="truncate episodes here (default: the env's 2400)")
    p.add_argument("--update-epochs", type=int, default=10)
    p.add_argument("--minibatches", type=int, default=8)
    p.add_argument("--lr", type=float, default=3e-4)
    p.add_argument("--gamma", type=float, default=0.99)
    p.add_argument("--gae-lambda", type=float, default=0.95)
    p.add_argument("--clip-coef", type=float, default=0.2)
    p.add_argument("--ent-coef", type=float, default=0.0)
    p.add_argument("--vf-coef", type=float, default=0.5)
    p.add_argument("--max-grad-norm", type=float, default=0.5)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=Path("runs/ppo"))
    return p.parse_args()


def layer(n_in: int, n_out: int, std: float = np.sqrt(2)) -> nn.Linear:
    lin = nn.Linear(n_in, n_out)
    nn.init.orthogonal_(lin.weight, std)
    nn.init.constant_(lin.bias, 0.0)
    return lin


class Agent(nn.Module):
    def __init__(self, obs_dim: int, act_dim: int) -> None:
        super().__init__()
        self.critic = nn.Sequential(layer(obs_dim, 64), nn.Tanh(), layer(64, 64), nn.Tanh(), layer(64, 1, 1.0))
        self.actor_mean = nn.Sequential(
            layer(obs_dim, 64), nn.Tanh(), layer(64, 64), nn.Tanh(), layer(64, act_dim, 0.01)
        )
        self.actor_logstd = nn.Parameter(torch.full((1, act_dim), -1.0))

    def value(self, x: torch.Tensor) -> torch.Tensor:
        return self.critic(x)

    def act(self, x: torch.Tensor, action: torch.Tensor | None = None):
        mean = self.actor_mean(x)
        dist = Normal(mean, self.actor_logstd.expand_as(mean).exp())
        if action is None:
            action = dist.sample()
        return action, dist.log_prob(action).sum(1), dist.entropy().sum(1), self.critic(x)


def main() -> None:
    args = parse_args()
    torch.manual_seed(args.seed)
    torch.set_num_threads(1)
    kwargs = {"controller": args.controller}
    if args.episode_steps is not None:
        kwargs["episode_steps"] = args.episode_steps
    envs = blimpsim.make_vec(args.env_id, num_envs=args.num_envs, threads=args.threads, **kwargs)
    n, obs_dim = envs.num_envs, envs.single_observation_space.shape[0]
    act_dim = envs.single_action_space.shape[0]
    agent = Agent(obs_dim, act_dim)
    optimizer = torch.optim.Adam(agent.parameters(), lr=args.lr, eps=1e-5)

    obs_buf = torch.zeros((args.num_steps, n, obs_dim))
    act_buf = torch.zeros((args.num_steps, n, act_dim))
    logp_buf, rew_buf, done_buf, val_buf = (torch.zeros((args.num_steps, n)) for _ in range(4))
    batch = args.num_steps * n
    minibatch = batch // args.minibatches
    updates = max(1, args.total_steps // batch)

    args.out.mkdir(parents=True, exist_ok=True)
    log = open(args.out / "metrics.csv", "w", newline="")
    writer = csv.writer(log)
    writer.writerow(["update", "global_step", "episodes", "mean_return", "mean_hits", "policy_loss", "value_loss", "entropy", "approx_kl", "steps_per_s"])

    next_obs = torch.as_tensor(envs.reset(seed=args.seed)[0])
    global_step, start = 0, time.time()
    for update in range(1, updates + 1):
        returns_done, hits_done = [], []
        # --- rollout ---
        for t in range(args.num_steps):
            obs_buf[t] = next_obs
            with torch.no_grad():
                action, logp, _, value = agent.act(next_obs)
            act_buf[t], logp_buf[t], val_buf[t] = action, logp, value.flatten()
            obs, reward, term, trunc, info = envs.step(action.numpy())
            global_step += n
            rew_buf[t] = torch.as_tensor(reward, dtype=torch.float32)
            # A truncated episode is bootstrapped from its last observation
            # (SAME_STEP auto-reset: `obs` is already the next episode's).
            if trunc.any():
                final = np.stack([info["final_obs"][i] for i in np.flatnonzero(trunc)])
                with torch.no_grad():
                    boot = agent.value(torch.as_tensor(final)).flatten()
                rew_buf[t, torch.as_tensor(np.flatnonzero(trunc))] += args.gamma * boot
            done_buf[t] = torch.as_tensor(term | trunc, dtype=torch.float32)
            if "final_info" in info:
                fi = info["final_info"]
                returns_done += list(fi["episode_return"][fi["_episode_return"]])
                hits_done += list(fi["hits"][fi["_hits"]]) if "hits" in fi else []
            next_obs = torch.as_tensor(obs)

        # --- GAE ---
        with torch.no_grad():
            next_value = agent.value(next_obs).flatten()
            adv = torch.zeros_like(rew_buf)
            last = torch.zeros(n)
            for t in reversed(range(args.num_steps)):
                nv = next_value if t == args.num_steps - 1 else val_buf[t + 1]
                nonterminal = 1.0 - done_buf[t]
                delta = rew_buf[t] + args.gamma * nv * nonterminal - val_buf[t]
                last = delta + args.gamma * args.gae_lambda * nonterminal * last
                adv[t] = last
            ret = adv + val_buf

        # --- update ---
        b_obs, b_act = obs_buf.reshape(batch, obs_dim), act_buf.reshape(batch, act_dim)
        b_logp, b_adv, b_ret = logp_buf.reshape(-1), adv.reshape(-1), ret.reshape(-1)
        for _ in range(args.update_epochs):
            for idx in torch.randperm(batch).split(minibatch):
                _, logp, entropy, value = agent.act(b_obs[idx], b_act[idx])
                logratio = logp - b_logp[idx]
                ratio = logratio.exp()
                approx_kl = ((ratio - 1) - logratio).mean()
                a = b_adv[idx]
                a = (a - a.mean()) / (a.std() + 1e-8)
                pg_loss = torch.max(-a * ratio, -a * ratio.clamp(1 - args.clip_coef, 1 + args.clip_coef)).mean()
                v_loss = 0.5 * ((value.flatten() - b_ret[idx]) ** 2).mean()
                loss = pg_loss - args.ent_coef * entropy.mean() + args.vf_coef * v_loss
                optimizer.zero_grad()
                loss.backward()
                nn.utils.clip_grad_norm_(agent.parameters(), args.max_grad_norm)
                optimizer.step()

        sps = global_step / (time.time() - start)
        mean_return = float(np.mean(returns_done)) if returns_done else float("nan")
        mean_hits = float(np.mean(hits_done)) if hits_done else float("nan")
        writer.writerow([update, global_step, len(returns_done), mean_return, mean_hits, pg_loss.item(), v_loss.item(), entropy.mean().item(), approx_kl.item(), round(sps)])
        log.flush()
        print(f"update {update}/{updates} step {global_step} episodes {len(returns_done)} "
              f"return {mean_return:.1f} hits {mean_hits:.1f} {sps:.0f} steps/s", flush=True)
    log.close()
    torch.save(agent.state_dict(), args.out / "agent.pt")


if __name__ == "__main__":
    main()

#!/usr/bin/python3
"""A PyTorch peer for learning quality: Fujimoto's TD3 (sfujim/TD3 main.py + TD3.py, the repo's defaults) trained on
exactly es-rl's tasks, stepped by `es-env --serve`, with es-train's evaluation protocol. With --critics K and
--es-alpha A it becomes ES-TD3 as es-train runs it (K critics, the per-sample ES target, the actor on the critics'
mean); by default it is plain TD3 (two critics, min target, the actor on Q1). Writes eval.csv like es-train's.

    OPENBLAS_NUM_THREADS=1 /usr/bin/python3 bench/td3_reference.py --env Hopper-v2 --seed 0 --steps 300000 \\
        --es-env build/tools/es-env --out runs/td3-reference-hopper-s0.csv
"""
import argparse
import copy
import csv
import subprocess
import time

import numpy as np
import torch


class ServedEnv:
    """One es-env --serve process: reset() and step() as Gym's, observations as float32 arrays."""

    def __init__(self, binary, env_id, seed):
        self.proc = subprocess.Popen([binary, "--env", env_id, "--seed", str(seed), "--serve"],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1)
        spec = self.proc.stdout.readline().split()
        assert spec[0] == "spec", f"es-env did not start: {spec}"
        self.obs_dim, self.act_dim = int(spec[1]), int(spec[2])
        bounds = np.array(spec[3:], dtype=np.float64)
        self.low, self.high = bounds[:self.act_dim], bounds[self.act_dim:]

    def _ask(self, line):
        self.proc.stdin.write(line + "\n")
        reply = self.proc.stdout.readline()
        if reply.startswith("error:"):
            raise RuntimeError(f"es-env: {reply.strip()}")
        return np.array(reply.split(), dtype=np.float64)

    def reset(self):
        return self._ask("reset").astype(np.float32)

    def step(self, action):
        v = self._ask("step " + " ".join("%.9g" % a for a in action))
        n = self.obs_dim
        return v[:n].astype(np.float32), v[n], bool(v[n + 1]), bool(v[n + 2])

    def close(self):
        self.proc.stdin.close()
        self.proc.wait()


def mlp(n_in, n_out, hidden=256):
    return torch.nn.Sequential(torch.nn.Linear(n_in, hidden), torch.nn.ReLU(), torch.nn.Linear(hidden, hidden),
                               torch.nn.ReLU(), torch.nn.Linear(hidden, n_out))


class Td3:
    """TD3 with K critics; es_alpha > 0 or actor_mean switches on ES-TD3's target and actor loss."""

    def __init__(self, obs_dim, act_dim, max_action, critics, es_alpha, actor_mean, policy_noise=0.2):
        self.actor = torch.nn.Sequential(mlp(obs_dim, act_dim), torch.nn.Tanh())
        self.critics = torch.nn.ModuleList(mlp(obs_dim + act_dim, 1) for _ in range(critics))
        self.actor_t, self.critics_t = copy.deepcopy(self.actor), copy.deepcopy(self.critics)
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=3e-4)
        self.critic_opt = torch.optim.Adam(self.critics.parameters(), lr=3e-4)
        self.max_action, self.es_alpha, self.actor_mean = max_action, es_alpha, actor_mean
        self.policy_noise = policy_noise
        self.updates = 0

    def act(self, obs):
        with torch.no_grad():
            return (self.actor(torch.as_tensor(obs)[None])[0] * self.max_action).numpy()

    def update(self, s, a, r, s2, not_done, normal=None):
        """normal: the N(0, 1) draws behind the target smoothing noise (B x act); None draws them from torch."""
        self.updates += 1
        with torch.no_grad():
            normal = torch.randn_like(a) if normal is None else normal
            noise = (normal * self.policy_noise * self.max_action).clamp(-0.5 * self.max_action, 0.5 * self.max_action)
            a2 = (self.actor_t(s2) * self.max_action + noise).clamp(-self.max_action, self.max_action)
            q2 = torch.cat([q(torch.cat([s2, a2], 1)) for q in self.critics_t], 1)
            next_v = q2.min(1, keepdim=True).values - self.es_alpha * q2.std(1, keepdim=True)
            y = r + not_done * 0.99 * next_v
        sa = torch.cat([s, a], 1)
        loss = sum(torch.nn.functional.mse_loss(q(sa), y) for q in self.critics)
        self.critic_opt.zero_grad()
        loss.backward()
        self.critic_opt.step()
        if self.updates % 2:
            return loss.item(), float("nan")
        sa_pi = torch.cat([s, self.actor(s) * self.max_action], 1)
        q_pi = torch.stack([q(sa_pi) for q in self.critics]).mean(0) if self.actor_mean else self.critics[0](sa_pi)
        self.actor_opt.zero_grad()
        actor_loss = -q_pi.mean()
        actor_loss.backward()
        self.actor_opt.step()
        with torch.no_grad():
            for net, target in ((self.actor, self.actor_t), (self.critics, self.critics_t)):
                for p, pt in zip(net.parameters(), target.parameters()):
                    pt.mul_(0.995).add_(0.005 * p)
        return loss.item(), actor_loss.item()


def evaluate(args, agent):
    env = ServedEnv(args.es_env, args.env, args.seed + 100)
    returns = []
    for _ in range(args.eval_episodes):
        obs, done, total = env.reset(), False, 0.0
        while not done:
            obs, reward, terminated, truncated = env.step(agent.act(obs))
            total += reward
            done = terminated or truncated
        returns.append(total)
    env.close()
    return float(np.mean(returns)), float(np.std(returns))


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="Hopper-v2")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--steps", type=int, default=300000)
    p.add_argument("--start-steps", type=int, default=25000)
    p.add_argument("--eval-every", type=int, default=5000)
    p.add_argument("--eval-episodes", type=int, default=10)
    p.add_argument("--critics", type=int, default=2)
    p.add_argument("--es-alpha", type=float, default=0.0)
    p.add_argument("--actor-mean", action="store_true", help="actor on the critics' mean (ES-TD3) instead of Q1")
    p.add_argument("--es-env", default="build/tools/es-env")
    p.add_argument("--out", required=True, help="eval.csv to write")
    args = p.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)

    env = ServedEnv(args.es_env, args.env, args.seed)
    max_action = float(env.high[0])
    agent = Td3(env.obs_dim, env.act_dim, max_action, args.critics, args.es_alpha, args.actor_mean)
    n = args.steps
    S, S2 = np.zeros((n, env.obs_dim), np.float32), np.zeros((n, env.obs_dim), np.float32)
    A, R, ND = np.zeros((n, env.act_dim), np.float32), np.zeros((n, 1), np.float32), np.zeros((n, 1), np.float32)
    start = time.time()
    with open(args.out, "w", newline="") as f:
        out = csv.writer(f)
        out.writerow(["env_steps", "updates", "wall_s", "return_mean", "return_std"])
        out.writerow([0, 0, 0.0, *evaluate(args, agent)])
        obs = env.reset()
        for t in range(n):
            if t < args.start_steps:
                action = rng.uniform(env.low, env.high)
            else:
                action = (agent.act(obs) + rng.normal(0, 0.1 * max_action, env.act_dim)).clip(env.low, env.high)
            obs2, reward, terminated, truncated = env.step(action)
            # A time-limit cut still bootstraps: only a true termination zeroes not_done.
            S[t], A[t], R[t], S2[t], ND[t] = obs, action, reward, obs2, 0.0 if terminated else 1.0
            obs = env.reset() if terminated or truncated else obs2
            if t >= args.start_steps:
                idx = rng.integers(0, t + 1, 256)
                agent.update(*(torch.as_tensor(x[idx]) for x in (S, A, R, S2, ND)))
            if (t + 1) % args.eval_every == 0:
                mean, std = evaluate(args, agent)
                out.writerow([t + 1, agent.updates, round(time.time() - start, 1), mean, std])
                f.flush()
                print(f"{t + 1} steps: return {mean:.1f} ± {std:.1f} ({time.time() - start:.0f} s)", flush=True)
    env.close()


if __name__ == "__main__":
    main()

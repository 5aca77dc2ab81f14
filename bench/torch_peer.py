#!/usr/bin/python3
"""The PyTorch peer of es-rl's learner: the same update as learner/td3.cc and learner/sac.cc, written the way a
careful PyTorch user would, timed the way bench/learner_bench.cc times the C++ one.

Same networks (256-256 ReLU MLPs, PyTorch's default init), K critics, the ES target
y = r + γ(1−d)[min_k Q'_k − α·std_k Q'_k] with the per-sample sample std (K−1), Adam 3e-4, γ 0.99, τ 0.005.
TD3: target smoothing 0.2 clipped at 0.5, policy delay 2, the actor ascends the mean of the K critics, targets
move on actor steps. SAC: tanh-Gaussian policy (log-std clamped to [−20, 2]), entropy inside the target before
the ES penalty, automatic temperature towards −|A|, critic targets move every update; with a target subset and a
policy delay it is REDQ (bench/update_parity.py checks that case; the timings run plain SAC). The critics' parameters
are frozen (requires_grad off) while the actor's gradient is taken, so autograd computes no critic weight
gradient for it, as the C++ learner does not (torch.autograd.grad alone still computes them: ~40% slower here).

Two ways to hold the K critics, both measured, so the peer gets its better one per configuration:
  loop     K separate nn.Sequential critics (REDQ's and most reference code),
  stacked  one (K, in, out) weight tensor per layer and torch.baddbmm (EDAC's VectorizedLinear).

Prints one JSON object per line: {"case", "variant", "threads", "updates_per_s", "torch"} per case and repeat.
With --gemm, its three products of a 256-wide layer instead (bench/perf.py sets them beside es::nn::Gemm's).
Standard library and torch only.
"""
import argparse
import contextlib
import copy
import json
import math
import sys
import time

import torch
from torch import nn

HIDDEN = 256
BATCH = 256
LR = 3e-4
GAMMA = 0.99
TAU = 0.005
POLICY_NOISE, NOISE_CLIP, POLICY_DELAY = 0.2, 0.5, 2
LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0
TANH_EPS = 1e-6  # the SAC reference's epsilon in log(1 − tanh² + ε), as learner/tanh_gaussian.cc


def mlp(inp, out):
    return nn.Sequential(nn.Linear(inp, HIDDEN), nn.ReLU(), nn.Linear(HIDDEN, HIDDEN), nn.ReLU(),
                         nn.Linear(HIDDEN, out))


class LoopCritics(nn.Module):
    def __init__(self, inp, k):
        super().__init__()
        self.nets = nn.ModuleList(mlp(inp, 1) for _ in range(k))

    def forward(self, sa):  # (B, in) -> (K, B)
        return torch.stack([net(sa).squeeze(-1) for net in self.nets])


class StackedCritics(nn.Module):
    def __init__(self, inp, k):
        super().__init__()
        widths = [inp, HIDDEN, HIDDEN, 1]
        self.weights, self.biases = nn.ParameterList(), nn.ParameterList()
        for i, o in zip(widths[:-1], widths[1:]):
            bound = 1.0 / math.sqrt(i)  # nn.Linear's default init, per critic
            self.weights.append(nn.Parameter(torch.empty(k, i, o).uniform_(-bound, bound)))
            self.biases.append(nn.Parameter(torch.empty(k, 1, o).uniform_(-bound, bound)))
        self.k = k

    def forward(self, sa):  # (B, in) -> (K, B)
        h = sa.expand(self.k, *sa.shape)
        last = len(self.weights) - 1
        for layer, (w, b) in enumerate(zip(self.weights, self.biases)):
            h = torch.baddbmm(b, h, w)
            if layer < last:
                h = torch.relu(h)
        return h.squeeze(-1)


def copy_frozen(module):
    target = copy.deepcopy(module)
    for p in target.parameters():
        p.requires_grad_(False)
    return target


def polyak(target, source):
    with torch.no_grad():
        t, s = list(target.parameters()), list(source.parameters())
        torch._foreach_mul_(t, 1.0 - TAU)
        torch._foreach_add_(t, s, alpha=TAU)


@contextlib.contextmanager
def frozen(params):
    """Critics' parameters left out of the graph built inside: the actor's loss needs no gradient for them."""
    for p in params:
        p.requires_grad_(False)
    try:
        yield
    finally:
        for p in params:
            p.requires_grad_(True)


def step_on(params, optimizer, loss):
    """One optimizer step of params on loss, whose graph reaches no other parameter that needs a gradient."""
    for p, g in zip(params, torch.autograd.grad(loss, params)):
        p.grad = g
    optimizer.step()


def es_value(q_next, es_alpha):
    """min_k Q'_k − α·std_k Q'_k per sample, std with K−1 (torch's default, the paper's)."""
    return q_next.min(0).values - es_alpha * q_next.std(0)


class Td3:
    def __init__(self, obs, act, k, es_alpha, critics_cls):
        self.actor = nn.Sequential(mlp(obs, act), nn.Tanh())
        self.actor_target = copy_frozen(self.actor)
        self.critics = critics_cls(obs + act, k)
        self.critics_target = copy_frozen(self.critics)
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=LR)
        self.critic_opt = torch.optim.Adam(self.critics.parameters(), lr=LR)
        self.actor_params = list(self.actor.parameters())
        self.critic_params = list(self.critics.parameters())
        self.es_alpha = es_alpha
        self.updates = 0

    def update(self, s, a, r, s2, d):
        with torch.no_grad():  # the box is [−1, 1] in every dimension, so half-range scaling is the identity
            noise = (torch.randn_like(a) * POLICY_NOISE).clamp(-NOISE_CLIP, NOISE_CLIP)
            a2 = (self.actor_target(s2) + noise).clamp(-1.0, 1.0)
            q_next = self.critics_target(torch.cat([s2, a2], 1))
            y = r + GAMMA * (1.0 - d) * es_value(q_next, self.es_alpha)
        q = self.critics(torch.cat([s, a], 1))
        # Summed over critics: each critic's gradient is that of its own MSE, as CriticEnsemble::regress.
        critic_loss = ((q - y) ** 2).mean(1).sum()
        self.critic_opt.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_opt.step()
        self.updates += 1
        if self.updates % POLICY_DELAY:
            return
        with frozen(self.critic_params):
            actor_loss = -self.critics(torch.cat([s, self.actor(s)], 1)).mean()
        step_on(self.actor_params, self.actor_opt, actor_loss)
        polyak(self.actor_target, self.actor)
        polyak(self.critics_target, self.critics)


class Sac:
    """policy_delay > 1 updates the actor and α on every policy_delay-th update only (REDQ: its UTD, 20)."""

    def __init__(self, obs, act, k, es_alpha, critics_cls, policy_delay=1):
        self.actor = mlp(obs, 2 * act)
        self.critics = critics_cls(obs + act, k)
        self.critics_target = copy_frozen(self.critics)
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=LR)
        self.critic_opt = torch.optim.Adam(self.critics.parameters(), lr=LR)
        self.log_alpha = torch.zeros(1, requires_grad=True)
        self.alpha_opt = torch.optim.Adam([self.log_alpha], lr=LR)
        self.actor_params = list(self.actor.parameters())
        self.critic_params = list(self.critics.parameters())
        self.target_entropy = -float(act)
        self.act = act
        self.es_alpha = es_alpha
        self.policy_delay = policy_delay
        self.updates = 0

    def sample(self, s, eps=None):
        """a = tanh(μ + σε) and log π(a|s) with the tanh correction (the box is [−1, 1]); ε ~ N(0, 1) unless given."""
        mean, log_std = self.actor(s).split(self.act, 1)
        log_std = log_std.clamp(LOG_STD_MIN, LOG_STD_MAX)
        eps = torch.randn_like(mean) if eps is None else eps
        a = torch.tanh(mean + log_std.exp() * eps)
        log_prob = (-0.5 * eps ** 2 - log_std - 0.5 * math.log(2 * math.pi)
                    - torch.log(1.0 - a ** 2 + TANH_EPS)).sum(1)
        return a, log_prob

    def update(self, s, a, r, s2, d, eps_next=None, eps=None, subset=None):
        """One update; eps_next and eps are the draws for a' ~ π(s') and ã ~ π(s), subset the critics in the
        target (REDQ's M; None: all). Returns the two losses, the actor's NaN on updates that skip it."""
        alpha = self.log_alpha.detach().exp()
        with torch.no_grad():
            a2, log_prob2 = self.sample(s2, eps_next)
            q_next = self.critics_target(torch.cat([s2, a2], 1))
            if subset is not None:
                q_next = q_next[subset]
            y = r + GAMMA * (1.0 - d) * (es_value(q_next, self.es_alpha) - alpha * log_prob2)
        q = self.critics(torch.cat([s, a], 1))
        critic_loss = ((q - y) ** 2).mean(1).sum()
        self.critic_opt.zero_grad(set_to_none=True)
        critic_loss.backward()
        self.critic_opt.step()
        polyak(self.critics_target, self.critics)
        self.updates += 1
        if self.updates % self.policy_delay:
            return critic_loss.detach(), torch.tensor(math.nan)

        a_pi, log_prob = self.sample(s, eps)
        with frozen(self.critic_params):
            q_pi = self.critics(torch.cat([s, a_pi], 1)).mean(0)
        actor_loss = (alpha * log_prob - q_pi).mean()
        step_on(self.actor_params, self.actor_opt, actor_loss)
        alpha_loss = -(self.log_alpha * (log_prob.detach() + self.target_entropy)).mean()
        self.alpha_opt.zero_grad(set_to_none=True)
        alpha_loss.backward()
        self.alpha_opt.step()
        return critic_loss.detach(), actor_loss.detach()


ALGOS = {"td3": Td3, "sac": Sac}
VARIANTS = {"loop": LoopCritics, "stacked": StackedCritics}


def parse_case(text):
    """algo:K:obs:act:es_alpha, the same spelling bench/learner_bench.cc takes."""
    algo, k, obs, act, es_alpha = text.split(":")
    return algo, int(k), int(obs), int(act), float(es_alpha)


def run(agent, batch, n):
    start = time.perf_counter()
    for _ in range(n):
        agent.update(*batch)
    return time.perf_counter() - start


def gemm(seconds, repeats, threads):
    """The peer's own products of a 256-wide layer at batch 256, in its batch × features layout: the forward
    x Wᵀ, the backward d W and the weight gradient dᵀ x, through torch's BLAS (OpenBLAS here). bench/machine_bench
    times es::nn::Gemm on the same shapes."""
    x, w, d = torch.randn(BATCH, HIDDEN), torch.randn(HIDDEN, HIDDEN), torch.randn(BATCH, HIDDEN)
    out = torch.empty(HIDDEN, HIDDEN)
    products = {"forward x W'": lambda: torch.mm(x, w.t(), out=out), "backward d W": lambda: torch.mm(d, w, out=out),
                "weight gradient d' x": lambda: torch.mm(d.t(), x, out=out)}
    for _ in range(repeats):
        for name, product in products.items():
            n = 1
            while True:  # warm-up that sizes the timed run, as learner updates are sized
                start = time.perf_counter()
                for _ in range(n):
                    product()
                elapsed = time.perf_counter() - start
                if elapsed >= 0.2 * seconds:
                    break
                n *= 2
            n = max(2, round(seconds * n / elapsed))
            start = time.perf_counter()
            for _ in range(n):
                product()
            rate = 2.0 * BATCH * HIDDEN * HIDDEN * n / (time.perf_counter() - start) * 1e-9
            print(json.dumps({"probe": "gemm", "product": name, "threads": threads, "gflop_per_s": rate,
                              "torch": torch.__version__}), flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--case", action="append", help="algo:K:obs:act:es_alpha (repeatable)")
    ap.add_argument("--gemm", action="store_true", help="time the peer's products of a 256-wide layer instead")
    ap.add_argument("--variant", action="append", choices=sorted(VARIANTS), help="critic layout (default: both)")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--seconds", type=float, default=1.0, help="timed seconds per case and repeat")
    ap.add_argument("--repeats", type=int, default=1, help="rounds over all cases (interleaved)")
    args = ap.parse_args()
    if not args.case and not args.gemm:
        ap.error("give --case, or --gemm")
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    if args.gemm:
        return gemm(args.seconds, args.repeats, args.threads)

    setups = []
    for text in args.case:
        algo, k, obs, act, es_alpha = parse_case(text)
        for variant in args.variant or sorted(VARIANTS):
            agent = ALGOS[algo](obs, act, k, es_alpha, VARIANTS[variant])
            batch = (torch.randn(BATCH, obs), torch.rand(BATCH, act) * 2 - 1, torch.randn(BATCH),
                     torch.randn(BATCH, obs), (torch.rand(BATCH) < 0.05).float())
            # Warm-up (allocator, first-call costs), which also sizes the timed run to about --seconds.
            n = 1
            elapsed = run(agent, batch, n)
            while elapsed < 0.2 * args.seconds:
                n *= 2
                elapsed = run(agent, batch, n)
            setups.append((text, variant, agent, batch, max(2, round(args.seconds * n / elapsed))))
    for _ in range(args.repeats):
        for text, variant, agent, batch, n in setups:
            rate = n / run(agent, batch, n)
            print(json.dumps({"case": text, "variant": variant, "threads": args.threads, "updates_per_s": rate,
                              "torch": torch.__version__}), flush=True)


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/python3
"""Checks es-rl's TD3 and SAC updates against PyTorch on the same weights, batches and random draws.

build/bench/update_parity writes es-rl's initial weights, N random batches with the N(0, 1) draws each update
consumes, each update's losses and the final weights. This script loads the same initial weights into a PyTorch
implementation, runs the same N updates with the same draws and prints, per update, both losses, and at the end
how far apart every network's weights are, relative to how far the updates moved them. TD3 is checked against
the learning-quality reference (bench/td3_reference.py); SAC and REDQ against the speed peer's update
(bench/torch_peer.py, K separate critics, each update's target subset as es-rl drew it). Float32 rounding differs
between the two (GEMM order), so they agree to ~1e-5 of the movement, not to the bit.

    build/bench/update_parity --algo sac --critics 2 --es-alpha 0.2 --out /tmp/parity.bin && \\
        OPENBLAS_NUM_THREADS=1 /usr/bin/python3 bench/update_parity.py /tmp/parity.bin
"""
import os
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from td3_reference import Td3  # noqa: E402
import torch_peer  # noqa: E402

# Float32 rounding gives ~2e-7 on the losses and ~1e-5 on the weights (up to 1.2e-4 for SAC's actor with K = 5,
# where torch itself lands as far from a float64 run); one term changed in an update (γ 0.995, the population std,
# the tanh epsilon 1e-5, the noise clip 0.4) gives 5e-5 to 5e-3 on the losses and up to 1e-2 on the weights.
LOSS_TOLERANCE = 1e-5    # on max over updates of |loss_es-rl − loss_torch| / max(|loss_torch|, 1)
WEIGHT_TOLERANCE = 1e-3  # on |θ_es-rl − θ_torch| / |θ_torch − θ_start| per network


class Reader:
    def __init__(self, path):
        self.data, self.at = open(path, "rb").read(), 0

    def take(self, dtype, n):
        out = np.frombuffer(self.data, dtype=dtype, count=n, offset=self.at)
        self.at += out.nbytes
        return out


def linears(net):
    return [m for m in net.modules() if isinstance(m, torch.nn.Linear)]


def load_flat(net, flat):
    """es-rl's layout: per layer W (out x in, column-major) then b."""
    at = 0
    for lin in linears(net):
        out_f, in_f = lin.weight.shape
        with torch.no_grad():
            lin.weight.copy_(torch.from_numpy(flat[at:at + out_f * in_f].reshape(in_f, out_f).T.copy()))
            at += out_f * in_f
            lin.bias.copy_(torch.from_numpy(flat[at:at + out_f].copy()))
            at += out_f
    assert at == flat.size, f"{flat.size} parameters, the network has {at}"


def flat(net):
    return np.concatenate([np.concatenate([l.weight.detach().numpy().T.ravel(), l.bias.detach().numpy()])
                           for l in linears(net)])


def count(net):
    return sum(p.numel() for p in net.parameters())


def make_td3(obs, act, k, alpha, actor_critics, policy_noise, policy_delay, low, high):
    assert policy_delay == 2, "the reference's policy delay is 2"
    assert actor_critics in (0, 1, k), "the reference's actor follows Q1 or all critics"
    assert np.allclose(low, -high) and np.allclose(high, high[0]), "the reference handles a symmetric box only"
    agent = Td3(obs, act, float(high[0]), k, alpha, actor_mean=actor_critics != 1, policy_noise=policy_noise)
    nets = [("actor", agent.actor)] + [(f"critic {i}", q) for i, q in enumerate(agent.critics)]
    targets = [(f"target critic {i}", q) for i, q in enumerate(agent.critics_t)]

    def update(s, a, rew, s2, term, normals, subset):
        return agent.update(s, a, rew[:, None], s2, 1.0 - term[:, None], normal=normals[0])

    def sync_targets():
        agent.actor_t.load_state_dict(agent.actor.state_dict())
        agent.critics_t.load_state_dict(agent.critics.state_dict())
    return nets, targets, update, sync_targets, None


def make_sac(obs, act, k, alpha, actor_critics, policy_noise, policy_delay, low, high):
    assert np.allclose(low, -1) and np.allclose(high, 1), "the peer's SAC handles the box [-1, 1] only"
    agent = torch_peer.Sac(obs, act, k, alpha, torch_peer.LoopCritics, policy_delay)
    nets = [("actor", agent.actor)] + [(f"critic {i}", q) for i, q in enumerate(agent.critics.nets)]
    targets = [(f"target critic {i}", q) for i, q in enumerate(agent.critics_target.nets)]

    def update(s, a, rew, s2, term, normals, subset):
        return (float(x) for x in agent.update(s, a, rew, s2, term, eps_next=normals[0], eps=normals[1],
                                               subset=subset))

    def sync_targets():
        agent.critics_target.load_state_dict(agent.critics.state_dict())
    return nets, targets, update, sync_targets, agent.log_alpha


def main():
    r = Reader(sys.argv[1])
    algo, obs, act, k, b, n, _, _, actor_critics, policy_delay, m = (int(v) for v in r.take(np.int32, 11))
    alpha, policy_noise = (float(v) for v in r.take(np.float32, 2))
    low, high = r.take(np.float32, act), r.take(np.float32, act)
    nets, targets, update, sync_targets, log_alpha = (make_td3, make_sac)[algo](
        obs, act, k, alpha, actor_critics, policy_noise, policy_delay, low, high)
    for _, net in nets:
        load_flat(net, r.take(np.float32, count(net)))
    sync_targets()
    start = {name: flat(net) for name, net in nets + targets}
    start_log_alpha = None if log_alpha is None else float(log_alpha.detach()[0])
    draws = 1 + algo
    batches = []
    for _ in range(n):
        s, a, rew, s2, term = (r.take(np.float32, rows * b).reshape(b, rows) for rows in (obs, act, 1, obs, 1))
        normals = [torch.from_numpy(r.take(np.float32, act * b).reshape(b, act).copy()) for _ in range(draws)]
        subset = torch.from_numpy(r.take(np.int32, m).astype(np.int64)) if m else None
        batch = [torch.from_numpy(x.copy()) for x in (s, a, rew[:, 0], s2, term[:, 0])]
        batches.append((batch, normals, subset))
    ours = r.take(np.float32, 2 * n).reshape(n, 2)
    print("update  critic_loss es-rl / torch      actor_loss es-rl / torch")
    loss_diff = 0.0
    for u, (batch, normals, subset) in enumerate(batches):
        theirs = np.array(list(update(*batch, normals, subset)))
        print(f"{u + 1:6d}  {ours[u, 0]:12.6g} {theirs[0]:12.6g}    {ours[u, 1]:12.6g} {theirs[1]:12.6g}")
        both = ~np.isnan(theirs)
        assert (np.isnan(ours[u]) == ~both).all(), "the two skip the actor on different updates"
        loss_diff = max(loss_diff, (np.abs(ours[u] - theirs)[both] / np.maximum(np.abs(theirs[both]), 1.0)).max())
    print(f"losses           max |Δ| / max(|loss|, 1) = {loss_diff:.2e}")
    # How far the two disagree, relative to how far the updates moved the weights: float32 rounding moves a few
    # weights apart (an Adam step on a near-zero gradient, a ReLU on its kink), a wrong term all of them.
    worst = 0.0
    for name, net in nets + targets:
        mine, theirs = r.take(np.float32, count(net)), flat(net)
        moved = np.linalg.norm(theirs - start[name])
        diff = np.linalg.norm(mine - theirs) / max(moved, 1e-30)
        worst = max(worst, diff)
        print(f"{name:16s} |Δ| / |moved| = {diff:.2e}  (|moved| {moved:.2e}, max |Δ| {np.abs(theirs - mine).max():.2e})")
    if log_alpha is not None:
        mine, theirs = float(r.take(np.float32, 1)[0]), float(log_alpha.detach()[0])
        diff = abs(mine - theirs) / max(abs(theirs - start_log_alpha), 1e-30)
        worst = max(worst, diff)
        print(f"{'log alpha':16s} |Δ| / |moved| = {diff:.2e}  ({mine:.7g} / {theirs:.7g})")
    assert r.at == len(r.data), "trailing bytes: the file layout differs from update_parity's"
    ok = loss_diff < LOSS_TOLERANCE and worst < WEIGHT_TOLERANCE
    print("PASS" if ok else "FAIL", f"losses {loss_diff:.2e} (tolerance {LOSS_TOLERANCE:g}), weights {worst:.2e} "
          f"(tolerance {WEIGHT_TOLERANCE:g})")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/python3
"""Checks es-rl's TD3 update against the PyTorch reference (bench/td3_reference.py) on the same weights and batches.

build/bench/td3_parity writes es-rl's initial weights, N random batches, each update's losses and the final weights;
this script loads the same initial weights into the reference's Td3 (its actor on the same critics), runs
the same N updates and prints, per update, both losses, and at the end the largest relative difference of every
network's weights. Float32 rounding differs between the two (GEMM order), so agreement is to ~1e-4, not to the bit.

    build/bench/td3_parity --critics 2 --es-alpha 0 --out /tmp/parity.bin && \\
        OPENBLAS_NUM_THREADS=1 /usr/bin/python3 bench/td3_parity.py /tmp/parity.bin
"""
import os
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from td3_reference import Td3  # noqa: E402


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


def main():
    r = Reader(sys.argv[1])
    obs, act, k, b, n, _, _, actor_critics = (int(v) for v in r.take(np.int32, 8))
    assert actor_critics in (0, 1, k), "the reference's actor follows Q1 or all critics"
    alpha = float(r.take(np.float32, 1)[0])
    low, high = r.take(np.float32, act), r.take(np.float32, act)
    assert np.allclose(low, -high) and np.allclose(high, high[0]), "the reference handles a symmetric box only"
    agent = Td3(obs, act, float(high[0]), k, alpha, actor_mean=actor_critics != 1, policy_noise=0.0)
    load_flat(agent.actor, r.take(np.float32, count(agent.actor)))
    agent.actor_t.load_state_dict(agent.actor.state_dict())
    for q, qt in zip(agent.critics, agent.critics_t):
        load_flat(q, r.take(np.float32, count(q)))
        qt.load_state_dict(q.state_dict())
    batches = []
    for _ in range(n):
        s, a, rew, s2, term = (r.take(np.float32, rows * b).reshape(b, rows) for rows in (obs, act, 1, obs, 1))
        batches.append([torch.from_numpy(x.copy()) for x in (s, a, rew, s2, 1.0 - term)])
    ours = r.take(np.float32, 2 * n).reshape(n, 2)
    print("update  critic_loss es-rl / torch      actor_loss es-rl / torch")
    for u, batch in enumerate(batches):
        c_loss, a_loss = agent.update(*batch)
        print(f"{u + 1:6d}  {ours[u, 0]:12.6g} {c_loss:12.6g}    {ours[u, 1]:12.6g} {a_loss:12.6g}")
    worst = 0.0
    nets = [("actor", agent.actor)] + [(f"critic {i}", q) for i, q in enumerate(agent.critics)] + \
           [(f"target critic {i}", q) for i, q in enumerate(agent.critics_t)]
    for name, net in nets:
        mine, theirs = r.take(np.float32, count(net)), flat(net)
        diff = np.abs(mine - theirs).max() / max(np.abs(theirs).max(), 1e-12)
        moved = np.abs(theirs - mine).max()
        worst = max(worst, diff)
        print(f"{name:16s} max |Δ| / max |θ| = {diff:.2e}  (max |Δ| {moved:.2e})")
    assert r.at == len(r.data), "trailing bytes: the file layout differs from td3_parity's"
    print("PASS" if worst < 1e-4 else "FAIL", f"worst relative weight difference {worst:.2e}")
    return 0 if worst < 1e-4 else 1


if __name__ == "__main__":
    sys.exit(main())

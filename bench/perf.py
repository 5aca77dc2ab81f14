#!/usr/bin/python3
"""es-rl's performance benchmark: every figure of issue 5 in one run, side by side, as a table and a JSON file.
Run it through bench/perf.sh, which builds the binaries first. Standard library only.

Sections (each figure is a median of several repeats, or of several windows of one long run):
  learner   updates/s and GFLOP/s of the C++ agents (bench/learner_bench) and of the PyTorch peer
            (bench/torch_peer.py, Debian's python3-torch, best of 1/2 threads and two critic layouts), alternated
            round by round so a change in the machine's load hits both alike; the ratio C++ / peer-best; and the
            hardware limit in the same rounds (bench/machine_bench): the FMA peak on 1 and 2 cores, our GEMM's
            rate alone, beside the peer's torch.mm on the same shapes
  es        ES overhead: the ES target's own work timed alone (the std over K and the penalty, beyond the plain
            minimum over K) as a share of the update, the verdict; and TD3 at α = 0.2 vs α = 0, same K (short runs
            alternating in one process, paired), as the issue words it; α = 0 computes the same std (logged for
            the paper's Figure 1), so that pair's true difference is nil and it measures the machine's noise
  actor     ActorLoop env steps/s (bench/actor_bench), into a no-op sink and sending through es-actor's ReplaySink
            to a real es-replay, in the same rounds as raw MuJoCo rollouts of the same model (random controls, and
            the actor's own recorded ones); with 1 and 4 envs per actor (es-actor --envs); acting with a freshly
            initialized policy and with a trained one (bench/policies/, from es-train runs), whose controls make
            other physics; its ratios are medians of each round's own ratio
  replay    es-replay over loopback: ingest with 1/2/4 connections, and with its journal on (as es-launch runs
            it), learner sampling, p50/p99 latency of a 256-batch, bytes per stored transition
  e2e       deploy/es-launch with 1 and 2 actors: env steps/s, updates/s, weight lag, policy age (fleet.csv)
  train     single-process es-train on Hopper: wall time per 10k steps after the start phase (train.csv)
  offline   es-train --dataset: ES-TD3+BC gradient steps on a Hopper dataset (es-collect), projected to 1M, against
            the ~160 min per 1M TD3+BC gradient steps on a GPU of the ES paper's Table 3; and the run time of the
            baselines CQL(TD3+BC) and MCQ, at their defaults, projected the same way (no target: no peer)
"""
import argparse
import contextlib
import csv
import datetime
import itertools
import json
import os
import platform
import random
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BUILD = os.environ.get("ES_BUILD_DIR", os.path.join(ROOT, "build"))
PEER_PYTHON = "/usr/bin/python3"  # Debian's, which has python3-torch (a pyenv python3 on PATH may not)

# Per profile: seconds per timed run and rounds of repeats. quick (≤ 3 min) is for checking the harness; full
# (≤ 15 min, the bound, checked in the table) is the measurement.
PROFILE_MAX_S = {"full": 900, "quick": 180}
PROFILES = {
    "full": {"learner_s": 0.6, "rounds": 5, "peer2_rounds": 3, "es_s": 0.1, "es_pairs": 12, "actor_s": 0.6,
             "replay_s": 1.0, "e2e_s": 60, "train_steps": 35000, "offline_steps": 20000,
             "baseline_steps": {"cql": 300, "mcq": 100}},
    "quick": {"learner_s": 0.25, "rounds": 2, "peer2_rounds": 1, "es_s": 0.1, "es_pairs": 8, "actor_s": 0.3,
              "replay_s": 0.4, "e2e_s": 10, "train_steps": 27000, "offline_steps": 6000,
              "baseline_steps": {"cql": 200, "mcq": 40}},
}
DIMS = {"Hopper": (11, 3), "Humanoid": (376, 17)}
BASELINE_NAMES = {"cql": "CQL(TD3+BC)", "mcq": "MCQ"}
LEARNER_CONFIGS = [("td3", 2), ("td3", 5), ("td3", 10), ("sac", 2)]
ES_KS = (2, 10)
ENVS = ["Hopper-v2", "HalfCheetah-v2", "Ant-v2", "Humanoid-v2"]
ACTOR_ENVS = (1, 4)  # es-actor --envs: one env, and four acting in one batched forward pass
POLICIES = ("fresh", "trained")
PHYSICS_LOAD = ("contacts", "constraints", "solver_iterations")  # bench/actor_bench's means per mj_step  # bench/actor_bench's two policies: freshly initialized, and bench/policies/<env>.bin
TRAIN_START_STEPS = 25000

# Issue 5's targets.
LEARNER_TARGET = {("Hopper", 2): 2.0, ("Hopper", 10): 2.0, ("Humanoid", 2): 1.5, ("Humanoid", 5): 1.5,
                  ("Humanoid", 10): 1.5}
ES_OVERHEAD_MAX = 0.01
ACTOR_MIN_RATIO = 0.9
REPLAY_MIN_RATE = 1e6
REPLAY_P99_MAX_MS = 1.0
TRAIN_1M_MAX_MIN = 45.0
PAPER_TD3BC_1M_MIN = 160.0  # the ES paper's Table 3: TD3+BC, 1M gradient steps, on a GPU


def log(msg):
    print(f"[perf {time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


def median(values):
    return statistics.median(values) if values else float("nan")


def bin_path(rel):
    return os.path.join(BUILD, rel)


def run_json(cmd, env=None, timeout=600):
    """Runs a bench binary to completion; returns its JSON lines. A failure raises with the end of stderr."""
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=timeout)
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {p.returncode}:\n{p.stderr[-2000:]}")
    return [json.loads(line) for line in p.stdout.splitlines() if line.startswith("{")]


@contextlib.contextmanager
def spawned(cmd, log_path):
    """A background process for the duration of a with block, stopped by SIGTERM (then SIGKILL) at its end."""
    with open(log_path, "w") as out:
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        yield proc
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(60)  # es-launch stops its processes in turn; es-replay may write a snapshot
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def free_ports(n):
    """n consecutive loopback ports free right now, below the kernel's ephemeral range (where any outgoing
    connection, even one retrying these very ports, could take one before the server binds it)."""
    with open("/proc/sys/net/ipv4/ip_local_port_range") as f:
        low = int(f.read().split()[0])
    rng = random.Random()
    for _ in range(100):
        base = rng.randrange(20000, low - n)
        socks = [socket.socket() for _ in range(n)]
        try:
            for i, s in enumerate(socks):
                s.bind(("127.0.0.1", base + i))
            return [base + i for i in range(n)]
        except OSError:
            continue
        finally:
            for s in socks:
                s.close()
    raise RuntimeError(f"no {n} free ports in 20000-{low}")


def rss_bytes(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    raise RuntimeError(f"no VmRSS for pid {pid}")


def machine_info():
    cpu, flags = "unknown", ""
    with open("/proc/cpuinfo") as f:
        for line in f:
            key, _, value = line.partition(":")
            if key.strip() == "model name" and cpu == "unknown":
                cpu = value.strip()
            elif key.strip() == "flags" and not flags:
                flags = value
    git = ["git", "-C", ROOT]
    commit = subprocess.run(git + ["rev-parse", "HEAD"], capture_output=True, text=True).stdout.strip()
    dirty = subprocess.run(git + ["status", "--porcelain", "--untracked-files=no"], capture_output=True,
                           text=True).stdout.strip() != ""
    return {"cpu_model": cpu, "cores": os.cpu_count(), "avx512f": "avx512f" in flags.split(),
            "kernel": platform.release(), "commit": commit, "dirty": dirty,
            "date": datetime.datetime.now().isoformat(timespec="seconds"), "load_start": os.getloadavg()[0]}


def cpu_busy_and_steal():
    """Jiffies the CPUs ran (user, nice, system, irq, softirq) and were stolen, summed over CPUs (/proc/stat)."""
    with open("/proc/stat") as f:
        v = [int(x) for x in f.readline().split()[1:9]]
    user, nice, system, _idle, _iowait, irq, softirq, steal = v
    return user + nice + system + irq + softirq, steal


def steal_share(before, after):
    """Of the CPU time asked for between two readings, the share the hypervisor gave to others: on a shared VM
    the cause of a slow section, which the load average does not show."""
    busy, steal = after[0] - before[0], after[1] - before[1]
    return steal / max(busy + steal, 1)


# ---------------------------------------------------------------------------------------------------- learner

def learner_case(algo, k, dims, es_alpha=0.2):
    obs, act = DIMS[dims]
    return f"{algo}:{k}:{obs}:{act}:{es_alpha:g}"


def peer_env(threads):
    """The PyTorch peer's environment. One thread means one everywhere: torch's pool, OpenMP and OpenBLAS's own.
    OPENBLAS_CORETYPE is unset so OpenBLAS picks its AVX-512 kernels on this CPU (the environment may pin an AVX2
    core)."""
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_CORETYPE"}
    env.update(OMP_NUM_THREADS=str(threads), OPENBLAS_NUM_THREADS=str(threads))
    return env


def learner(p):
    cases = [learner_case(a, k, d) for d in DIMS for a, k in LEARNER_CONFIGS]
    cpp = [bin_path("bench/learner_bench")]
    peer = [PEER_PYTHON, os.path.join(ROOT, "bench/torch_peer.py"), "--seconds", str(p["learner_s"])]
    peer += [a for c in cases for a in ("--case", c)]
    # 2 C++ threads only when asking for them starts a second thread in the agent (learner_bench counts them).
    probe = run_json(cpp + ["--threads", "2", "--seconds", "0.01", "--case", cases[0]])
    cpp_threads = [1, 2] if probe[0]["threads_effective"] > 1 else [1]
    # ES overhead is a difference of a percent or so, below the load noise of a shared machine between runs
    # seconds apart, so α = 0.2 and α = 0 alternate in short runs of one process and are compared pair by pair.
    es_pairs = [(learner_case("td3", k, "Hopper"), learner_case("td3", k, "Hopper", 0.0)) for k in ES_KS]
    es_cmd = cpp + ["--seconds", str(p["es_s"]), "--repeats", str(p["es_pairs"])]
    es_cmd += [a for pair in es_pairs for c in pair for a in ("--case", c)]

    samples, es_samples, limits = [], [], []  # every JSON line; the learner table's tagged with who produced it
    for r in range(p["rounds"]):
        log(f"learner round {r + 1}/{p['rounds']}")
        # The machine's FMA peak and our GEMM's rate, in every round, so they share the learner's clock phases.
        limits += run_json([bin_path("bench/machine_bench"), "--threads", str(max(cpp_threads)), "--seconds", "0.2"])
        limits += [dict(l, impl="torch") for l in
                   run_json([PEER_PYTHON, os.path.join(ROOT, "bench/torch_peer.py"), "--gemm", "--seconds", "0.2"],
                            env=peer_env(1))]
        for t in cpp_threads:
            cmd = cpp + ["--threads", str(t), "--seconds", str(p["learner_s"])]
            samples += [dict(s, impl="cpp") for s in run_json(cmd + [a for c in cases for a in ("--case", c)])]
        # Two peer threads are far slower here (each round costs tens of seconds), so fewer rounds of them.
        for t in (1, 2) if r < p["peer2_rounds"] else (1,):
            samples += [dict(s, impl="torch") for s in run_json(peer + ["--threads", str(t)], env=peer_env(t))]
        es_samples += run_json(es_cmd)
    es_target = run_json(cpp + ["--seconds", "0.2", "--repeats", str(p["rounds"])] +
                         [a for k in ES_KS for a in ("--es-target", str(k))])

    def rates(lines, case, **match):
        return [s["updates_per_s"] for s in lines if s["case"] == case and all(s[k] == v for k, v in match.items())]

    peak = {t: median([l["gflop_per_s"] for l in limits if l["probe"] == "fma_peak" and l["threads"] == t])
            for t in cpp_threads}
    def gemm_rates(impl):  # product name -> median GFLOP/s, in the order the probe prints them
        mine = [l for l in limits if l["probe"] == "gemm" and l.get("impl", "cpp") == impl]
        return {name: median([l["gflop_per_s"] for l in mine if l["product"] == name])
                for name in dict.fromkeys(l["product"] for l in mine)}
    gemm, peer_gemm = gemm_rates("cpp"), gemm_rates("torch")
    configs = []
    for dims in DIMS:
        for algo, k in LEARNER_CONFIGS:
            case = learner_case(algo, k, dims)
            gflop = next(s["gflop_per_update"] for s in samples if s["case"] == case and s["impl"] == "cpp")
            # By the threads the agent really got: an algorithm the knob does not reach stays at 1.
            cpp_by_threads = {t: median(r) for t in cpp_threads
                              if (r := rates(samples, case, impl="cpp", threads_effective=t))}
            peer_settings = {f"{t} thread{'s' * (t > 1)}, {v}": median(rates(samples, case, impl="torch", threads=t,
                                                                             variant=v))
                             for t in (1, 2) for v in ("loop", "stacked")}
            best = max(peer_settings, key=peer_settings.get)
            cpp_best = max(cpp_by_threads.values())
            best_threads = max(cpp_by_threads, key=cpp_by_threads.get)
            configs.append({
                "algo": algo, "critics": k, "dims": dims, "case": case, "gflop_per_update": gflop,
                "cpp_updates_per_s": {str(t): v for t, v in cpp_by_threads.items()},
                "cpp_gflop_per_s": cpp_best * gflop, "cpp_best_threads": best_threads,
                "cpp_share_of_fma_peak": cpp_best * gflop / peak[best_threads],
                "peer_updates_per_s": peer_settings, "peer_best_setting": best,
                "peer_best_gflop_per_s": peer_settings[best] * gflop,
                "ratio": cpp_best / peer_settings[best], "target_ratio": LEARNER_TARGET.get((dims, k)),
            })

    es = []
    for k, (with_es, without) in zip(ES_KS, es_pairs):
        a, b = rates(es_samples, with_es), rates(es_samples, without)
        ratios = [y / x for x, y in zip(a, b)]  # update time at α = 0.2 over that at α = 0
        quartiles = statistics.quantiles(ratios, n=4)
        mine = [t for t in es_target if t["es_target_critics"] == k]
        es_us, min_us = median([t["es_us"] for t in mine]), median([t["min_us"] for t in mine])
        es.append({"algo": "td3", "critics": k, "dims": "Hopper", "es_target_us": es_us, "min_target_us": min_us,
                   # The ES target's work beyond the plain minimum, once per update, over the update's time.
                   "target_overhead": (es_us - min_us) * 1e-6 * median(a),
                   "pairs": len(ratios), "time_ratio": median(ratios),
                   "overhead": median(ratios) - 1, "updates_per_s_alpha0": median(b),
                   "updates_per_s_alpha02": median(a),
                   # Half the interquartile range of the pair ratios: how finely this run could tell.
                   "resolution": (quartiles[2] - quartiles[0]) / 2})
    threads_note = ("" if all("2" in c["cpp_updates_per_s"] for c in configs) else
                    "'=1': asked for 2 threads, the agent started no second one (no threading knob reaches it in "
                    "this build), so 2-thread C++ = 1-thread")
    return {"configs": configs, "es_overhead": es, "cpp_threads": cpp_threads, "threads_note": threads_note,
            "fma_peak_gflop_per_s": {str(t): v for t, v in peak.items()}, "gemm_gflop_per_s_1_thread": gemm,
            "peer_gemm_gflop_per_s_1_thread": peer_gemm,
            "torch": next((s.get("torch") for s in samples if s["impl"] == "torch"), None)}


# ------------------------------------------------------------------------------------------------------ actor

def replay_cmd(env, actor_port, learner_port, capacity):
    """es-replay with a rate limiter that never holds either side: 1 sample per insert, a 1e12 error buffer."""
    return [bin_path("replay/es-replay"), "--env", env, "--actor-bind", f"tcp://127.0.0.1:{actor_port}",
            "--learner-bind", f"tcp://127.0.0.1:{learner_port}", "--min-size", "1", "--samples-per-insert", "1",
            "--spi-tolerance", "1e12", "--capacity", str(capacity), "--snapshot-every-s", "0"]


def actor(p, tmp):
    out = []
    for env, envs in itertools.product(ENVS, ACTOR_ENVS):
        log(f"actor: ActorLoop with {envs} env(s), and sending to es-replay, vs raw rollouts, {env}")
        actor_port, learner_port = free_ports(2)
        with spawned(replay_cmd(env, actor_port, learner_port, 1_000_000),
                     os.path.join(tmp, f"replay-{env}-{envs}.log")):
            lines = run_json([bin_path("bench/actor_bench"), "--env", env, "--envs", str(envs), "--seconds",
                              str(p["actor_s"]), "--repeats", str(p["rounds"]), "--replay",
                              f"tcp://127.0.0.1:{actor_port}", "--policy",
                              os.path.join(ROOT, "bench", "policies", f"{env}.bin")])
        for policy in POLICIES:
            mine = [l for l in lines if l["policy"] == policy]
            rate = {mode: median([l["steps_per_s"] for l in mine if l["mode"] == mode])
                    for mode in ("raw", "raw_actor_trajectories", "actor_noop", "actor_sent")}
            out.append({"env": env, "envs": envs, "policy": policy, "raw_steps_per_s": rate["raw"],
                        "raw_actor_trajectories_steps_per_s": rate["raw_actor_trajectories"],
                        "actor_noop_steps_per_s": rate["actor_noop"], "actor_sent_steps_per_s": rate["actor_sent"],
                        # Medians of the ratios within each round (bench/actor_bench pairs them in time).
                        "noop_ratio_same_controls": median([l["over_same"] for l in mine
                                                            if l["mode"] == "actor_noop"]),
                        "sent_ratio": median([l["over_raw"] for l in mine if l["mode"] == "actor_sent"]),
                        "sent_ratio_same_controls": median([l["over_same"] for l in mine
                                                            if l["mode"] == "actor_sent"]),
                        "raw_episode_steps": next(l["steps"] for l in mine if l["mode"] == "episode_steps"),
                        # What each raw mode's speed follows, per mj_step: medians over rounds.
                        **{f"{mode}_{load}": median([l[load] for l in mine if l["mode"] == mode])
                           for mode in ("raw", "raw_actor_trajectories") for load in PHYSICS_LOAD}})
    return out


# ----------------------------------------------------------------------------------------------------- replay

def replay(p, tmp):
    env, (obs, act) = "Hopper-v2", DIMS["Hopper"]
    capacity = 2_000_000
    actor_port, learner_port = free_ports(2)
    bench = bin_path("bench/replay_bench")
    ingest, sample, memory_points, journaled = [], [], [], []
    with spawned(replay_cmd(env, actor_port, learner_port, capacity), os.path.join(tmp, "replay.log")) as proc:
        def size_and_rss():
            size = run_json([bench, "sample", "--replay", f"tcp://127.0.0.1:{learner_port}", "--env", env,
                             "--seconds", "0", "--batch-size", "1", "--latency-requests", "1"])[0]["replay_size"]
            return size, rss_bytes(proc.pid)
        def ingest_run(n, per_message, seconds, port=actor_port):
            return run_json([bench, "ingest", "--replay", f"tcp://127.0.0.1:{port}", "--actors", str(n),
                             "--transitions-per-message", str(per_message), "--env", env, "--seconds", str(seconds)])
        # A first fill well below the capacity (one timed ingest alone can fill it), so the slope spans two levels.
        ingest_run(1, 16, 0.05)
        memory_points.append(size_and_rss())
        for r in range(p["rounds"]):
            log(f"replay round {r + 1}/{p['rounds']}")
            for per_message in (16, 256):
                for n in (1, 2, 4):
                    ingest += ingest_run(n, per_message, p["replay_s"])
            sample += run_json([bench, "sample", "--replay", f"tcp://127.0.0.1:{learner_port}", "--env", env,
                                "--seconds", str(p["replay_s"])])
            # As es-launch runs it: a snapshot path, so every stored batch is journaled before its ack. A replay of
            # its own per round, its journal on this disk and deleted after, so that the rounds' journals do not
            # pile up into the kernel's dirty-page limit (a disk's bandwidth, not the replay's work).
            journal_dir = os.path.join(tmp, f"journal-{r}")
            os.makedirs(journal_dir)
            j_actor, j_learner = free_ports(2)
            with spawned(replay_cmd(env, j_actor, j_learner, capacity) +
                         ["--snapshot-path", os.path.join(journal_dir, "replay.snap")],
                         os.path.join(tmp, f"replay-journal-{r}.log")):
                for per_message in (16, 256):
                    journaled += ingest_run(1, per_message, p["replay_s"], port=j_actor)
            shutil.rmtree(journal_dir)
        memory_points.append(size_and_rss())
    (size0, rss0), (size1, rss1) = memory_points
    rows = [{"actors": n, "transitions_per_message": m,
             "transitions_per_s": median([x["transitions_per_s"] for x in ingest
                                          if x["actors"] == n and x["transitions_per_message"] == m])}
            for m in (16, 256) for n in (1, 2, 4)]
    journal_rows = [{"actors": 1, "transitions_per_message": m,
                     "transitions_per_s": median([x["transitions_per_s"] for x in journaled
                                                  if x["transitions_per_message"] == m])}
                    for m in (16, 256)]
    return {
        "env": env, "ingest": rows, "ingest_journaled": journal_rows,
        "sample_transitions_per_s": median([x["transitions_per_s"] for x in sample]),
        "sample_batches_per_request": sample[0].get("batches_per_request", 1),
        "p50_ms": median([x["p50_ms"] for x in sample]), "p99_ms": median([x["p99_ms"] for x in sample]),
        # The ring buffer's layout: obs, next_obs, action, reward, terminated, truncated, all float32.
        "bytes_per_transition_layout": 4 * (2 * obs + act + 3),
        # The slope of es-replay's resident memory between two fill levels, so its fixed costs cancel.
        "bytes_per_transition_rss": (rss1 - rss0) / (size1 - size0) if size1 > size0 else float("nan"),
        "memory_fill": [size0, size1],
    }


# -------------------------------------------------------------------------------------------------------- e2e

def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def acting_values(rows, column):
    return [float(r[column]) for r in rows if r[column].lower() != "nan"]


def e2e(p, tmp):
    out = []
    for actors in (1, 2):
        log(f"e2e: es-launch, {actors} actor(s), {p['e2e_s']} s of training")
        run_dir = os.path.join(tmp, f"launch-{actors}")
        fleet = os.path.join(run_dir, "fleet.csv")
        cmd = [os.path.join(ROOT, "deploy/es-launch"), "--actors", str(actors), "--run-dir", run_dir, "--bin", BUILD,
               "--learner-args", "--fleet-every 2", "--", "--env", "Hopper-v2", "--algo", "td3",
               "--steps", "100000000", "--eval-every", "100000000", "--eval-episodes", "1",
               "--checkpoint-every", "0", "--seed", "0"]
        with spawned(cmd, os.path.join(tmp, f"launch-{actors}.log")) as proc:
            deadline = time.time() + 180
            while not any(float(r["updates"]) > 0 for r in (read_csv(fleet) if os.path.exists(fleet) else [])):
                if proc.poll() is not None or time.time() > deadline:
                    raise RuntimeError(f"es-launch with {actors} actor(s) did not start training")
                time.sleep(0.5)
            time.sleep(p["e2e_s"])
        # Windows while training; the first (it straddles the start) and the last (the shutdown) are left out.
        rows = [r for r in read_csv(fleet) if float(r["updates"]) > 0][1:-1]
        out.append({"actors": actors, "windows": len(rows),
                    "env_steps_per_s": median([float(r["transitions_in_per_s"]) for r in rows]),
                    "updates_per_s": median([float(r["updates_per_s"]) for r in rows]),
                    # Each row's mean over its interval, sampled at every update; NaN while no actor acts with
                    # learned weights.
                    "weight_lag_mean": median(acting_values(rows, "weight_lag_mean")),
                    "policy_age_mean": median(acting_values(rows, "policy_age_mean")),
                    "learner_wait_s": median([float(r["learner_wait_s"]) for r in rows])})
    return out


# ------------------------------------------------------------------------------------------------------ train

def train(p, tmp):
    log(f"es-train: Hopper, {p['train_steps']} steps ({TRAIN_START_STEPS} random)")
    run_dir = os.path.join(tmp, "train")
    cmd = [bin_path("learner/es-train"), "--env", "Hopper-v2", "--algo", "td3", "--steps", str(p["train_steps"]),
           "--start-steps", str(TRAIN_START_STEPS), "--eval-every", "1000000", "--eval-episodes", "1",
           "--log-every", "1000", "--checkpoint-every", "0", "--seed", "0", "--run-dir", run_dir]
    with open(os.path.join(tmp, "train.log"), "w") as out:
        subprocess.run(cmd, stdout=out, stderr=subprocess.STDOUT, check=True, timeout=900)
    rows = read_csv(os.path.join(run_dir, "train.csv"))
    # From the end of the first logged window on, so the first updates' start-up costs stay out.
    first, last = rows[0], rows[-1]
    steps = float(last["env_steps"]) - float(first["env_steps"])
    per_10k = (float(last["wall_s"]) - float(first["wall_s"])) / steps * 1e4
    return {"steps_timed": steps, "wall_s_per_10k": per_10k, "projected_1m_min": per_10k * 100 / 60,
            "median_update_ms": median([float(r["update_ms"]) for r in rows])}


def offline(p, tmp):
    log(f"offline: es-collect 50k Hopper rows, es-train --dataset (ES-TD3+BC) for {p['offline_steps']} gradient steps, "
        f"then {', '.join(f'{a} for {n}' for a, n in p['baseline_steps'].items())}")
    dataset = os.path.join(tmp, "hopper-random.hdf5")
    subprocess.run([bin_path("tools/es-collect"), "--random-policy", "--env", "Hopper-v2", "--steps", "50000",
                    "--out", dataset], check=True, capture_output=True, timeout=300)

    def rate(algo, steps, log_every):
        run_dir = os.path.join(tmp, "offline-" + algo)
        cmd = [bin_path("learner/es-train"), "--env", "Hopper-v2", "--algo", algo, "--dataset", dataset,
               "--steps", str(steps), "--eval-every", "1000000", "--log-every", str(log_every),
               "--checkpoint-every", "0", "--seed", "0", "--run-dir", run_dir]
        with open(run_dir + ".log", "w") as out:
            subprocess.run(cmd, stdout=out, stderr=subprocess.STDOUT, check=True, timeout=900)
        rows = read_csv(os.path.join(run_dir, "train.csv"))
        first, last = rows[0], rows[-1]  # from the end of the first window on, as in train
        timed = float(last["updates"]) - float(first["updates"])
        per_s = timed / (float(last["wall_s"]) - float(first["wall_s"]))
        return {"gradient_steps_timed": timed, "gradient_steps_per_s": per_s, "projected_1m_min": 1e6 / per_s / 60,
                "median_update_ms": median([float(r["update_ms"]) for r in rows])}

    out = rate("td3bc", p["offline_steps"], 1000)
    out["baselines"] = {algo: rate(algo, steps, steps // 4) for algo, steps in p["baseline_steps"].items()}
    return out


# ------------------------------------------------------------------------------------------------------ table

def verdict(ok):
    return "PASS" if ok else "MISS"


def report(info, profile, res):
    """Prints the table; returns the checks (figure, value, target, verdict) for the JSON file."""
    checks = []
    lines = [f"es-rl performance, profile {profile}: commit {info['commit'][:12]}{' (dirty)' * info['dirty']}, "
             f"{info['cpu_model']}, {info['cores']} cores{', AVX-512' * info['avx512f']}, "
             f"load {info['load_start']:.1f} -> {info['load_end']:.1f}, {info['date']}",
             "  steal, the CPU time asked for that the hypervisor gave to others: " +
             ", ".join(f"{name} {100 * share:.0f} %" for name, share in info["steal"].items())]

    def check(name, value_text, target_text, ok):
        checks.append({"figure": name, "value": value_text, "target": target_text, "verdict": verdict(ok)})
        return f"{target_text:>8} {verdict(ok)}"

    if "learner" in res:
        L = res["learner"]
        lines += ["", f"Learner: batch 256, 256-256 nets; updates/s (GFLOP/s); peer = PyTorch {L['torch']} at its "
                  "best setting", *([f"  note: {L['threads_note']}"] if L["threads_note"] else [])]
        lines.append(f"  {'config':<22}{'GFLOP/upd':>10}{'C++ 1 thr':>10}{'2 thr':>7}{'GFLOP/s':>9}{'peak':>6}"
                     f"{'peer upd/s':>12}{'GFLOP/s':>9}  {'peer setting':<20}{'ratio':>7}")
        for c in L["configs"]:
            name = f"{c['algo']} K={c['critics']} {c['dims']}"
            cpp = c["cpp_updates_per_s"]
            two = f"{cpp['2']:.1f}" if "2" in cpp else "=1"
            row = (f"  {name:<22}{c['gflop_per_update']:>10.3f}{cpp['1']:>10.1f}{two:>7}"
                   f"{c['cpp_gflop_per_s']:>9.1f}{100 * c['cpp_share_of_fma_peak']:>5.0f}%"
                   f"{c['peer_updates_per_s'][c['peer_best_setting']]:>12.1f}"
                   f"{c['peer_best_gflop_per_s']:>9.1f}  {c['peer_best_setting']:<20}{c['ratio']:>6.2f}x")
            if c["target_ratio"]:
                row += "  " + check(f"learner {name} C++/peer", f"{c['ratio']:.2f}x", f">={c['target_ratio']:g}x",
                                    c["ratio"] >= c["target_ratio"])
            lines.append(row)
        peak = L["fma_peak_gflop_per_s"]
        lines += ["  peak: the C++ GFLOP/s over the FMA peak measured in the same rounds (bench/machine_bench) at the "
                  "threads that gave them: " + ", ".join(f"{v:.0f} GFLOP/s on {t} core{'s' * (t != '1')}"
                                                         for t, v in peak.items()),
                  "  a 256-wide layer's products at batch 256 alone, on 1 thread, GFLOP/s (share of the 1-core peak):",
                  "    es::nn::Gemm (with its fused tails): " +
                  ", ".join(f"{name} {v:.0f} ({100 * v / peak['1']:.0f} %)"
                            for name, v in L["gemm_gflop_per_s_1_thread"].items()),
                  "    the peer's torch.mm (its BLAS, no tails):  " +
                  ", ".join(f"{name} {v:.0f} ({100 * v / peak['1']:.0f} %)"
                            for name, v in L["peer_gemm_gflop_per_s_1_thread"].items()),
                  "    es::nn::Gemm / torch.mm, product by product: " +
                  ", ".join(f"{mine / theirs:.2f}x" for mine, theirs in
                            zip(L["gemm_gflop_per_s_1_thread"].values(), L["peer_gemm_gflop_per_s_1_thread"].values()))]
        lines += ["", "ES overhead: TD3 Hopper, batch 256. The ES target's own work (std over K and the penalty, "
                  "beyond the plain min over K) timed alone, as a share of the update; and the update at alpha 0.2 "
                  "over alpha 0 (median of adjacent pairs), where alpha 0 computes the same std for logging, so it "
                  "shows noise"]
        for e in L["es_overhead"]:
            lines.append(f"  K={e['critics']:<3} ES target {e['es_target_us']:.2f} us, min only "
                         f"{e['min_target_us']:.2f} us: {100 * e['target_overhead']:+.3f} % of a "
                         f"{1e3 / e['updates_per_s_alpha02']:.2f} ms update  " +
                         check(f"ES overhead K={e['critics']}", f"{100 * e['target_overhead']:+.3f} %", "<=1 %",
                               e["target_overhead"] <= ES_OVERHEAD_MAX))
            lines.append(f"        update at alpha 0.2 vs 0: {e['updates_per_s_alpha02']:.1f} vs "
                         f"{e['updates_per_s_alpha0']:.1f} upd/s, {100 * e['overhead']:+.2f} % "
                         f"(+-{100 * e['resolution']:.1f} %)")
    if "actor" in res:
        lines += ["", "Actor env steps/s vs raw MuJoCo (frame skip, obs copy): 'raw' with uniform random controls, "
                  "resetting at the actor's mean episode length; 'raw same' stepping again exactly the steps the actor "
                  "took in the round, from their recorded states with their controls (the physics the actor cannot "
                  "avoid, checked bit for bit); the actor acting with a freshly initialized policy, or a trained one "
                  "(bench/policies/); ActorLoop into a sink that drops the batches, then sending them (es-actor's "
                  "defaults: 16 per batch, packed 64 per message). Rates are medians over rounds; ratios are medians "
                  "of each round's own ratio, a window over that round's raw and over its own replay timed right after",
                  f"  {'env':<16}{'envs':>5}{'policy':>8}{'episode':>8}{'raw':>9}{'raw same':>10}{'ActorLoop':>11}"
                  f"{'/same':>6}{'sending to es-replay':>22}{'/raw':>7}{'/same':>7}"]
        for a in res["actor"]:
            lines.append(f"  {a['env']:<16}{a['envs']:>5}{a['policy']:>8}{a['raw_episode_steps']:>8}"
                         f"{a['raw_steps_per_s']:>9.0f}"
                         f"{a['raw_actor_trajectories_steps_per_s']:>10.0f}"
                         f"{a['actor_noop_steps_per_s']:>11.0f}"
                         f"{100 * a['noop_ratio_same_controls']:>5.0f}%"
                         f"{a['actor_sent_steps_per_s']:>22.0f}"
                         f"{100 * a['sent_ratio']:>6.0f}%{100 * a['sent_ratio_same_controls']:>6.0f}%  " +
                         check(f"actor {a['env']}, {a['envs']} env(s), {a['policy']} policy (sending included) / raw",
                               f"{100 * a['sent_ratio']:.0f} %",
                               ">=90 %", a["sent_ratio"] >= ACTOR_MIN_RATIO))
        lines += ["  the physics' load that the raw speeds follow, per mj_step, with random controls ('raw') and the "
                  "actor's ('same'): contacts, constraint rows (contacts, limits), constraint solver iterations",
                  f"  {'env':<16}{'envs':>5}{'policy':>8}{'contacts raw / same':>22}{'constraints':>15}"
                  f"{'iterations':>15}"]
        for a in res["actor"]:
            lines.append((f"  {a['env']:<16}{a['envs']:>5}{a['policy']:>8}" +
                          "".join(f"{a['raw_' + load]:>{w - 8}.2f} / {a['raw_actor_trajectories_' + load]:<5.2f}"
                                  for load, w in zip(PHYSICS_LOAD, (22, 15, 15)))).rstrip())
    if "replay" in res:
        R = res["replay"]
        lines += ["", f"Replay server over loopback TCP ({R['env']})"]
        for i in R["ingest"]:
            name = f"ingest, {i['actors']} connection(s) x {i['transitions_per_message']}/msg"
            lines.append(f"  {name:<40}{i['transitions_per_s'] / 1e6:>8.2f} M/s  " +
                         check(f"replay {name}", f"{i['transitions_per_s'] / 1e6:.2f} M/s", ">=1 M/s",
                               i["transitions_per_s"] >= REPLAY_MIN_RATE))
        plain = {(i["actors"], i["transitions_per_message"]): i["transitions_per_s"] for i in R["ingest"]}
        for i in R.get("ingest_journaled", []):
            name = f"ingest journaled, 1 conn. x {i['transitions_per_message']}/msg"
            ratio = i["transitions_per_s"] / plain[(1, i["transitions_per_message"])]
            lines.append(f"  {name:<40}{i['transitions_per_s'] / 1e6:>8.2f} M/s  " +
                         check(f"replay {name}", f"{i['transitions_per_s'] / 1e6:.2f} M/s", ">=1 M/s",
                               i["transitions_per_s"] >= REPLAY_MIN_RATE) + f"  ({ratio:.2f}x unjournaled)")
        sampled = f"sampled by a learner, {R.get('sample_batches_per_request', 1)} x 256 per reply"
        lines.append(f"  {sampled:<40}{R['sample_transitions_per_s'] / 1e6:>8.2f} M/s  " +
                     check("replay sampled", f"{R['sample_transitions_per_s'] / 1e6:.2f} M/s", ">=1 M/s",
                           R["sample_transitions_per_s"] >= REPLAY_MIN_RATE))
        lines.append(f"  {'256-batch latency p50 / p99':<40}{R['p50_ms']:>6.3f} / {R['p99_ms']:.3f} ms  " +
                     check("replay p99 latency", f"{R['p99_ms']:.3f} ms", "<1 ms", R["p99_ms"] < REPLAY_P99_MAX_MS))
        lines.append(f"  {'bytes per stored transition':<40}{R['bytes_per_transition_layout']:>8} (layout), "
                     f"{R['bytes_per_transition_rss']:.1f} (RSS slope)")
    if "e2e" in res:
        lines += ["", "End to end: deploy/es-launch, Hopper-v2 TD3 (medians over fleet.csv windows of each "
                  "window's mean, in updates: weight lag, the published version minus the acting one; policy age, "
                  "updates since the acting weights)",
                  f"  {'actors':<8}{'env steps/s':>12}{'updates/s':>11}{'weight lag':>12}{'policy age':>12}"
                  f"{'learner wait':>14}"]
        for e in res["e2e"]:
            lines.append(f"  {e['actors']:<8}{e['env_steps_per_s']:>12.1f}{e['updates_per_s']:>11.1f}"
                         f"{e['weight_lag_mean']:>12.1f}{e['policy_age_mean']:>12.1f}"
                         f"{e['learner_wait_s']:>13.2f}s  ({e['windows']} windows)")
    if "train" in res:
        T = res["train"]
        lines += ["", "Single-process es-train, Hopper-v2 TD3 after the start phase",
                  f"  {T['wall_s_per_10k']:.1f} s per 10k steps (median update {T['median_update_ms']:.2f} ms) -> "
                  f"1M steps in {T['projected_1m_min']:.1f} min  " +
                  check("es-train 1M steps", f"{T['projected_1m_min']:.1f} min", "<=45 min",
                        T["projected_1m_min"] <= TRAIN_1M_MAX_MIN)]
    if "offline" in res:
        O = res["offline"]
        lines += ["", "Offline es-train --dataset, Hopper-v2 ES-TD3+BC (K=2), 2 learner threads",
                  f"  {O['gradient_steps_per_s']:.0f} gradient steps/s (median update "
                  f"{O['median_update_ms']:.2f} ms) -> "
                  f"1M in {O['projected_1m_min']:.1f} min, {PAPER_TD3BC_1M_MIN / O['projected_1m_min']:.1f}x the "
                  f"paper's {PAPER_TD3BC_1M_MIN:.0f} min on a GPU  " +
                  check("offline TD3+BC 1M gradient steps", f"{O['projected_1m_min']:.1f} min",
                        f"<={PAPER_TD3BC_1M_MIN:.0f} min", O["projected_1m_min"] <= PAPER_TD3BC_1M_MIN)]
        for algo, B in O.get("baselines", {}).items():
            lines.append(f"  baseline {BASELINE_NAMES[algo]:<12} {B['gradient_steps_per_s']:7.1f} gradient steps/s "
                         f"(median update {B['median_update_ms']:.1f} ms) -> 1M in "
                         f"{B['projected_1m_min'] / 60:.1f} h, at its defaults")
    print("\n".join(lines), flush=True)
    return checks


SECTIONS = {"learner": lambda p, tmp: learner(p), "actor": actor, "replay": replay, "e2e": e2e, "train": train,
            "offline": offline}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="short runs (≤ 3 min): a check of the harness")
    ap.add_argument("--out", default=None, help="JSON file (default runs/perf-<date>-<time>.json)")
    ap.add_argument("--only", default=",".join(SECTIONS), help=f"comma-separated subset of {','.join(SECTIONS)}")
    args = ap.parse_args()
    profile = "quick" if args.quick else "full"
    sections = args.only.split(",")
    unknown = [s for s in sections if s not in SECTIONS]
    if unknown:
        ap.error(f"unknown section(s) {','.join(unknown)}")
    out = args.out or os.path.join(ROOT, "runs", f"perf-{time.strftime('%Y%m%d-%H%M%S')}.json")
    info = machine_info()
    start = time.time()
    tmp = tempfile.mkdtemp(prefix="es_perf.")
    res, info["steal"] = {}, {}
    first = cpu_busy_and_steal()
    try:
        for name in sections:
            before = cpu_busy_and_steal()
            res[name] = SECTIONS[name](PROFILES[profile], tmp)
            info["steal"][name] = steal_share(before, cpu_busy_and_steal())
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    info["steal"]["whole run"] = steal_share(first, cpu_busy_and_steal())
    info["load_end"] = os.getloadavg()[0]
    info["wall_s"] = time.time() - start
    checks = report(info, profile, res)
    if set(sections) == set(SECTIONS):  # the bound on the one command
        limit = PROFILE_MAX_S[profile]
        checks.append({"figure": "whole run", "value": f"{info['wall_s']:.0f} s", "target": f"<={limit} s",
                       "verdict": verdict(info["wall_s"] <= limit)})
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    with open(out, "w") as f:
        json.dump({"machine": info, "profile": profile, "settings": PROFILES[profile], "results": res,
                   "checks": checks}, f, indent=1)
    print(f"\n{sum(c['verdict'] == 'PASS' for c in checks)}/{len(checks)} targets met; "
          f"{info['wall_s']:.0f} s; JSON in {out}")


if __name__ == "__main__":
    main()

#!/usr/bin/python3
"""es-rl's soak benchmark: deploy/es-launch run for a while, watched for what a run of weeks would accumulate.

Every --sample-every-s it reads, for each process es-launch started (es-replay, es-learner, each es-actor): its
resident memory, open file descriptors and threads; the run directory's bytes and the journal's segments; and,
from the replay's status lines, its size at each sample. At the end it stops the run (SIGTERM) and checks
that it stopped cleanly (the learner checkpointed, the replay wrote its final snapshot). It prints, per process,
the growth after the warm-up (the first quarter) as a least-squares slope per hour; for the replay, its memory per
stored transition (the slope of its memory over its size), which its buffer's layout bounds. Standard library
only; run it on an otherwise idle machine. A restarted process (another pid under one role) is reported, and its
series restarts.

  python3 bench/soak.py [--minutes 20] [--actors 2] [--env Hopper-v2] [--out FILE.json]
"""
import argparse
import datetime
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import perf  # noqa: E402  (its paths, process and CSV helpers)

ROLES = ("es-replay", "es-learner", "es-actor")
# Bounds for the verdicts: growth an unbounded leak would pass in a day, and the replay's memory per transition
# against its buffer's layout (4 bytes per float; allocator and page rounding on top).
MAX_GROWTH_MB_PER_H = 5.0
REPLAY_BYTES_OVER_LAYOUT = 1.25


def children(pid):
    """The processes whose parent is pid, as {pid: command name}."""
    out = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                stat = f.read()
        except OSError:
            continue
        name = stat[stat.index("(") + 1:stat.rindex(")")]
        if int(stat[stat.rindex(")") + 2:].split()[1]) == pid:
            out[int(entry)] = name
    return out


def role_key(pid, name):
    """es-replay, es-learner, or es-actor #<its --actor-id>: a restarted actor keeps its key."""
    if name != "es-actor":
        return name
    try:
        with open(f"/proc/{pid}/cmdline") as f:
            argv = f.read().split("\0")
        return f"es-actor #{argv[argv.index('--actor-id') + 1]}"
    except (OSError, ValueError, IndexError):
        return None


def process_sample(pid):
    """Resident MB, open descriptors and threads of a live process; None once it is gone."""
    try:
        threads = next(int(line.split()[1]) for line in open(f"/proc/{pid}/status") if line.startswith("Threads:"))
        return {"rss_mb": perf.rss_bytes(pid) / 2**20, "fds": len(os.listdir(f"/proc/{pid}/fd")),
                "threads": threads}
    except (OSError, RuntimeError, StopIteration):
        return None


def dir_bytes(path):
    total = 0
    for root, _, files in os.walk(path):
        for name in files:
            try:
                total += os.path.getsize(os.path.join(root, name))
            except OSError:
                pass  # a snapshot's temporary file renamed meanwhile
    return total


def replay_sizes(run_dir):
    """(epoch seconds, stored transitions) from each of the replay's status lines."""
    out = []
    try:
        with open(os.path.join(run_dir, "logs", "replay.log")) as f:
            for line in f:
                m = re.match(r"\[(\d{4}-\d\d-\d\d \d\d:\d\d:\d\d\.\d+)\].*\] size (\d+)/", line)
                if m:
                    at = datetime.datetime.strptime(m.group(1), "%Y-%m-%d %H:%M:%S.%f").timestamp()  # local time
                    out.append((at, int(m.group(2))))
    except OSError:
        pass
    return out


def size_at(sizes, at):
    """The replay's size at epoch second `at`, interpolated between its status lines; None outside them."""
    for (t0, n0), (t1, n1) in zip(sizes, sizes[1:]):
        if t0 <= at <= t1:
            return n0 + (n1 - n0) * (at - t0) / (t1 - t0) if t1 > t0 else n0
    return None


def slope(xs, ys):
    """The least-squares slope of ys over xs; NaN with fewer than 3 points."""
    n = len(xs)
    if n < 3:
        return float("nan")
    mx, my = sum(xs) / n, sum(ys) / n
    var = sum((x - mx) ** 2 for x in xs)
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / var if var > 0 else float("nan")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--minutes", type=float, default=20.0, help="how long the run goes before it is stopped")
    ap.add_argument("--actors", type=int, default=2)
    ap.add_argument("--env", default="Hopper-v2")
    ap.add_argument("--sample-every-s", type=float, default=15.0)
    ap.add_argument("--snapshot-every-s", type=int, default=60, help="es-replay's, so that the run rotates its "
                    "journal and snapshots many times")
    ap.add_argument("--run-dir", default=None, help="keep the run here (default: a temporary directory, removed)")
    ap.add_argument("--out", default=None, help="JSON file (default runs/soak-<date>-<time>.json)")
    args = ap.parse_args()
    if args.minutes <= 0 or args.sample_every_s <= 0 or args.actors < 0:
        ap.error("--minutes and --sample-every-s must be positive, --actors at least 0")
    out = args.out or os.path.join(perf.ROOT, "runs", f"soak-{time.strftime('%Y%m%d-%H%M%S')}.json")
    tmp = None if args.run_dir else tempfile.mkdtemp(prefix="es_soak.")
    run_dir = args.run_dir or os.path.join(tmp, "run")
    cmd = [os.path.join(perf.ROOT, "deploy/es-launch"), "--actors", str(args.actors), "--run-dir", run_dir,
           "--bin", perf.BUILD, "--replay-args", f"--snapshot-every-s {args.snapshot_every_s}", "--",
           "--env", args.env, "--algo", "td3", "--steps", "1000000000", "--checkpoint-every", "20000", "--seed", "0"]
    info = perf.machine_info()
    perf.log(f"soak: es-launch with {args.actors} actor(s), {args.env}, for {args.minutes:g} min in {run_dir}")
    with open(os.path.join(tmp, "launch.log") if tmp else run_dir + ".launch.log", "w") as launch_log:
        proc = subprocess.Popen(cmd, stdout=launch_log, stderr=subprocess.STDOUT, start_new_session=True)
    start = time.time()
    series = {}   # role key: {"pid", "points": [(t, sample)]}
    restarts = []
    samples = []  # the run's: t, replay size and RSS, run dir MB, journal segments
    try:
        while time.time() - start < 60 * args.minutes and proc.poll() is None:
            time.sleep(args.sample_every_s)
            t = time.time() - start
            for pid, name in children(proc.pid).items():
                key = role_key(pid, name) if name in ROLES else None
                sample = process_sample(pid) if key else None
                if sample is None:
                    continue
                s = series.setdefault(key, {"pid": pid, "points": []})
                if s["pid"] != pid:
                    restarts.append({"role": key, "at_s": t, "old_pid": s["pid"], "new_pid": pid})
                    s["pid"], s["points"] = pid, []
                s["points"].append((t, sample))
            journal = [n for n in os.listdir(run_dir) if ".journal." in n] if os.path.isdir(run_dir) else []
            replay = series.get("es-replay", {}).get("points", [])
            samples.append({"t": t, "epoch_s": time.time(),
                            "replay_rss_mb": replay[-1][1]["rss_mb"] if replay and replay[-1][0] == t else None,
                            "run_dir_mb": dir_bytes(run_dir) / 2**20, "journal_segments": len(journal)})
    finally:
        # SIGTERM, not Ctrl-C's SIGINT: a shell started by a background job (nohup, cron, &) has SIGINT ignored from
        # its start, and bash cannot trap a signal it inherited ignored. es-launch takes both as a stop.
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
        try:
            status = proc.wait(180)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)  # its processes too: es-launch leads their process group
            status = "killed after 180 s"
    wall = time.time() - start
    logs = {}
    for name in ("learner", "replay"):
        try:
            with open(os.path.join(run_dir, "logs", f"{name}.log")) as f:
                logs[name] = f.read().splitlines()
        except OSError:
            logs[name] = []
    # The replay's buffer layout, from the dimensions it says it serves: obs, next_obs, action, reward and the two
    # flags, all float32.
    dims = next((re.search(r"\(obs (\d+), act (\d+)\)", line) for line in logs["replay"] if "serving" in line), None)
    layout = 4 * (2 * int(dims.group(1)) + int(dims.group(2)) + 3) if dims else float("nan")
    stopping = max((i for i, line in enumerate(logs["replay"]) if line.endswith("] stopping")), default=None)
    clean = {"es-launch status 130 (interrupted)": status == 130,
             "learner checkpointed at the stop": any("interrupted at" in line for line in logs["learner"][-20:]),
             "replay wrote its final snapshot": stopping is not None and
             any("snapshot of" in line for line in logs["replay"][stopping:])}

    checks = []
    lines = [f"es-rl soak: commit {info['commit'][:12]}{' (dirty)' * info['dirty']}, {info['cpu_model']}, "
             f"{info['cores']} cores, {args.env}, {args.actors} actor(s), {wall / 60:.1f} min, "
             f"{len(samples)} samples; after the first quarter (warm-up), least-squares slopes per hour",
             f"  {'process':<14} {'RSS MB':>14} {'growth MB/h':>12} {'fds':>9} {'threads':>9}"]
    warm = 60 * args.minutes / 4
    results = {}
    for key in sorted(series):
        points = [(t, s) for t, s in series[key]["points"] if t >= warm]
        if not points:
            continue
        rss = [(t, s["rss_mb"]) for t, s in points]
        fds = [s["fds"] for _, s in points]
        threads = [s["threads"] for _, s in points]
        growth = 3600 * slope([t for t, _ in rss], [mb for _, mb in rss])  # MB per hour
        results[key] = {"rss_mb_first": rss[0][1], "rss_mb_last": rss[-1][1], "growth_mb_per_h": growth,
                        "fds": [min(fds), max(fds)], "threads": [min(threads), max(threads)]}
        verdict = ""
        if key != "es-replay":  # the replay's memory grows with its buffer, judged per transition below
            ok = growth <= MAX_GROWTH_MB_PER_H and min(fds) == max(fds) and min(threads) == max(threads)
            checks.append({"figure": f"{key} steady", "value": f"{growth:+.1f} MB/h, fds {min(fds)}-{max(fds)}",
                           "target": f"<={MAX_GROWTH_MB_PER_H:g} MB/h, fds and threads fixed",
                           "verdict": perf.verdict(ok)})
            verdict = f"<={MAX_GROWTH_MB_PER_H:g} MB/h, fixed fds {perf.verdict(ok)}"
        lines.append(f"  {key:<14} {rss[0][1]:6.1f} -> {rss[-1][1]:5.1f} {growth:+12.1f} "
                     f"{min(fds):4d}-{max(fds):<4d} {min(threads):4d}-{max(threads):<4d} {verdict}")
    sizes = replay_sizes(run_dir)  # its status lines come every 30 s: each sample's size is interpolated
    for sample in samples:
        sample["replay_size"] = size_at(sizes, sample["epoch_s"])
    sized = [x for x in samples if x["t"] >= warm and x["replay_size"] is not None and x["replay_rss_mb"] is not None]
    per_transition = slope([x["replay_size"] for x in sized], [x["replay_rss_mb"] * 2**20 for x in sized])
    ok = per_transition <= REPLAY_BYTES_OVER_LAYOUT * layout
    checks.append({"figure": "es-replay bytes per stored transition", "value": f"{per_transition:.1f}",
                   "target": f"<={REPLAY_BYTES_OVER_LAYOUT:g}x layout {layout}", "verdict": perf.verdict(ok)})
    lines.append(f"  es-replay memory per stored transition (its RSS over its size): {per_transition:.1f} bytes, "
                 f"layout {layout}  <={REPLAY_BYTES_OVER_LAYOUT:g}x {perf.verdict(ok)}")
    first, last = samples[0] if samples else None, samples[-1] if samples else None
    if first and last:
        hours = max(last["t"] - first["t"], 1) / 3600
        lines.append(f"  run directory {first['run_dir_mb']:.1f} -> {last['run_dir_mb']:.1f} MB "
                     f"({(last['run_dir_mb'] - first['run_dir_mb']) / hours:.0f} MB/h, the replay's snapshot and "
                     f"journal with its buffer); journal segments at most "
                     f"{max(x['journal_segments'] for x in samples)}")
    lines.append(f"  restarts: {len(restarts)}" + "".join(f"; {r['role']} at {r['at_s']:.0f} s" for r in restarts))
    for name, ok in clean.items():
        checks.append({"figure": name, "value": str(ok), "target": "True", "verdict": perf.verdict(ok)})
    lines.append("  stop: " + ", ".join(f"{name} {perf.verdict(ok)}" for name, ok in clean.items()))
    print("\n".join(lines), flush=True)
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    with open(out, "w") as f:
        json.dump({"machine": info, "settings": vars(args), "wall_s": wall, "processes": results,
                   "samples": samples, "restarts": restarts, "launch_status": status, "checks": checks}, f, indent=1)
    print(f"\n{sum(c['verdict'] == 'PASS' for c in checks)}/{len(checks)} checks passed; JSON in {out}")
    if tmp:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()

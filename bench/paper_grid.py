#!/usr/bin/env python3
"""The paper's online grid (its Table 1) or, with --datasets, its offline one (D4RL): every cell of it as an
es-train run, here or spread over machines, and the tables and Figure 1 from the cells that have finished.

A cell is one env, one algorithm at one ES α, one seed: TD3 and SAC at each α of --alphas (α = 0 is the plain
algorithm, the baseline of its rows) and REDQ (no ES penalty). Its run directory is OUT/ENV/ALGO-esα/seedS
(REDQ: OUT/ENV/redq/seedS), and es-train's terminal output goes to seedS.out beside it.

    bench/paper_grid.py status                 # per cell: done, running, started (a checkpoint), failed, to do
    bench/paper_grid.py list                   # the shell command of each cell to run, one a line
    bench/paper_grid.py run --jobs 2           # runs those here, --jobs at a time; stop it and run it again to go on
    bench/paper_grid.py table --metric final   # per env: TD3's rows against TD3, SAC's and REDQ's against SAC

Every command takes the same grid options (--envs, --algos, --alphas, --seeds, --steps, --out, ...). `list` spreads
the grid over machines that share OUT (`bench/paper_grid.py list | xargs -d '\\n' -P 8 -I{} sh -c {}`, or a
cluster job a line): each line starts its cell, or resumes it from its checkpoint. A cell whose run directory
another process holds (its lock) is running and left alone. A cell that died before its first checkpoint has
nothing to resume; it is moved aside to seedS.failed-N and started again.

Offline (--datasets DIR): a cell is one dataset (DIR/NAME.hdf5, D4RL's file names: hopper-medium-v2, ...; its task
is the name's first word), TD3+BC or SAC+BC at one ES α, or CQL(TD3+BC) or MCQ (OUT/NAME/cql/seedS, a row of the
TD3+BC table; OUT/NAME/mcq/seedS, of the SAC+BC one), one seed, in OUT/NAME/ALGO-esα/seedS (OUT defaults to runs/table2); --steps and --eval-every count gradient
steps, and the tables give D4RL's normalized score (TD3+BC's paper reports --metric last-10). Standard library only.
"""
import argparse
import fcntl
import os
import shlex
import signal
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import paper_table  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ENVS = ["HalfCheetah-v2", "Hopper-v2", "Walker2d-v2", "Ant-v2", "Humanoid-v2", "HumanoidStandup-v2"]
ONLINE_ALGOS, OFFLINE_ALGOS = ("td3", "sac", "redq"), ("td3bc", "sacbc", "cql", "mcq")
BASELINES = ("redq", "cql", "mcq")  # the compared algorithms: one cell per seed at their own settings, no ES α sweep
D4RL_TASKS = {"hopper": "Hopper-v2", "halfcheetah": "HalfCheetah-v2", "walker2d": "Walker2d-v2", "ant": "Ant-v2"}
FAMILY_NAMES = {"td3": "TD3", "sac": "SAC", "td3bc": "TD3+BC", "sacbc": "SAC+BC"}
BASELINE_OF = {"sac": ("redq", "REDQ"), "td3bc": ("cql", "CQL(TD3+BC)"), "sacbc": ("mcq", "MCQ")}  # family: the baseline in its table


def dataset_task(name):
    """The env a D4RL dataset name (hopper-medium-v2) was recorded in."""
    task = D4RL_TASKS.get(name.split("-")[0].lower())
    if task is None:
        sys.exit(f"paper_grid: cannot tell the task of dataset '{name}': name it after one of "
                 f"{', '.join(D4RL_TASKS)} (hopper-medium-v2, ...)")
    return task


class Cell:
    def __init__(self, args, env, algo, alpha, seed):
        # Offline, `env` is the dataset's name and the task follows from it.
        self.env, self.algo, self.alpha, self.seed = env, algo, alpha, seed
        self.task = dataset_task(env) if args.datasets else env
        self.group = algo if algo in BASELINES else f"{algo}-es{alpha:g}"
        self.dir = os.path.join(args.out, env, self.group, f"seed{seed}")
        self.args = args

    def last_eval_step(self):
        """The env step (offline: the gradient step) of the last evaluation."""
        path = os.path.join(self.dir, "eval.csv")
        if not os.path.exists(path):
            return None
        rows = paper_table.read_csv(path)
        return int(rows[-1]["updates" if self.args.datasets else "env_steps"]) if rows else None

    def running(self):
        """Whether a process holds the run directory's lock (es-train's RunDir takes it with flock)."""
        try:
            with open(os.path.join(self.dir, "lock")) as f:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)  # released as f closes
        except FileNotFoundError:
            return False
        except BlockingIOError:
            return True
        return False

    def state(self):
        """done | running | started (resumes from its checkpoint) | failed (a run without a checkpoint) | todo."""
        last = self.last_eval_step()
        if last is not None and last >= self.args.steps:
            return "done"
        if self.running():
            return "running"
        if os.path.exists(os.path.join(self.dir, "checkpoints", "latest.ckpt")):
            return "started"
        return "todo" if last is None else "failed"

    def command(self, state):
        """es-train's argv for this cell in `state` (its state(); a failed one is started afresh)."""
        a = self.args
        common = ["--steps", str(a.steps), "--threads", str(a.threads)]
        if state == "started":  # the rest of the configuration is the run's config.toml
            return [a.es_train, "--resume", self.dir] + common
        cmd = [a.es_train, "--env", self.task, "--algo", self.algo, "--seed", str(self.seed),
               "--eval-every", str(a.eval_every), "--run-dir", self.dir] + common
        if a.datasets:
            cmd += ["--dataset", os.path.join(a.datasets, self.env + ".hdf5")]
        cmd += shlex.split(a.extra)
        if self.algo not in BASELINES:
            cmd += ["--es-alpha", f"{self.alpha:g}"] + shlex.split(a.es_extra)
        return cmd

    def set_failed_aside(self):
        n = 1
        while os.path.exists(f"{self.dir}.failed-{n}"):
            n += 1
        os.rename(self.dir, f"{self.dir}.failed-{n}")
        return f"{self.dir}.failed-{n}"

    def shell_line(self, state):
        out = shlex.quote(self.dir + ".out")
        run = f"mkdir -p {shlex.quote(os.path.dirname(self.dir))} && {shlex.join(self.command(state))} >>{out} 2>&1"
        if state != "failed":
            return run
        # The same aside-naming as set_failed_aside, in the shell, so a line can run on any machine.
        d = shlex.quote(self.dir)
        return f"n=1; while [ -e {d}.failed-$n ]; do n=$((n + 1)); done; mv {d} {d}.failed-$n && {run}"


def parse_list(text, kind, name):
    try:
        return [kind(v) for v in text.split(",") if v]
    except ValueError:
        sys.exit(f"paper_grid: --{name} wants a comma-separated list, got '{text}'")


def parse_seeds(text):
    if "-" in text and "," not in text:
        lo, _, hi = text.partition("-")
        if lo.isdigit() and hi.isdigit() and int(lo) <= int(hi):
            return list(range(int(lo), int(hi) + 1))
        sys.exit(f"paper_grid: --seeds wants A-B or a comma-separated list, got '{text}'")
    return parse_list(text, int, "seeds")


def cells(args):
    out = []
    for env in args.envs:
        for algo in args.algos:
            for alpha in ([0.0] if algo in BASELINES else args.alphas):
                out += [Cell(args, env, algo, alpha, s) for s in args.seeds]
    return out


def status(args):
    counts, done_steps, grid = {}, 0, cells(args)
    for c in grid:
        s = c.state()
        counts[s] = counts.get(s, 0) + 1
        last = c.last_eval_step()
        done_steps += 0 if last is None else min(last, args.steps)
        print(f"{s:8s} {c.dir}" + ("" if last is None else f"  (last evaluation at {last})"))
    print(", ".join(f"{n} {s}" for s, n in sorted(counts.items())) + f" of {len(grid)} cells; "
          f"{100 * done_steps / (len(grid) * args.steps):.1f} % of their env steps evaluated")


def list_commands(args):
    for c in cells(args):
        state = c.state()
        if state not in ("done", "running"):
            print(c.shell_line(state))


def run(args):
    pending = [c for c in cells(args) if c.state() not in ("done", "running")]
    print(f"{len(pending)} cells to run, {args.jobs} at a time", flush=True)
    running, failures, stopping = [], [], False

    def stop(signum, _):
        nonlocal stopping
        stopping = True
        for _, p, _ in running:  # es-train checkpoints on SIGINT and SIGTERM, so a later run resumes the cell
            p.send_signal(signal.SIGINT)
    signal.signal(signal.SIGINT, stop)
    signal.signal(signal.SIGTERM, stop)
    while (pending and not stopping) or running:
        while pending and not stopping and len(running) < args.jobs:
            c = pending.pop(0)
            state = c.state()  # again: time has passed since the list was made
            if state == "failed":
                print(f"{c.dir}: no checkpoint to resume, moved aside to {c.set_failed_aside()}", flush=True)
            os.makedirs(os.path.dirname(c.dir), exist_ok=True)
            with open(c.dir + ".out", "ab") as log:
                # A session of its own: a Ctrl-C reaches es-train once, through stop(), not twice.
                p = subprocess.Popen(c.command(state), stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
            running.append((c, p, time.monotonic()))
            print(f"started  {c.dir}", flush=True)
        time.sleep(0.2)
        for entry in list(running):
            c, p, start = entry
            if p.poll() is None:
                continue
            running.remove(entry)
            took = (time.monotonic() - start) / 60
            if p.returncode == 0:
                print(f"finished {c.dir} in {took:.1f} min", flush=True)
            elif p.returncode == 130 and stopping:
                print(f"stopped  {c.dir} (resumes on the next run)", flush=True)
            else:
                failures.append(c)
                print(f"FAILED   {c.dir} (exit {p.returncode}; see {c.dir}.out)", flush=True)
    if failures:
        print(f"{len(failures)} cells failed")
    return 1 if failures or stopping else 0


def families(args, env):
    """[(family, [(group name, its cells)])]: TD3 at each α; SAC at each α, then REDQ (offline: TD3+BC at each α, then
    CQL(TD3+BC); SAC+BC at each α, then MCQ). A family's first group is its baseline (α = 0, the plain algorithm, when
    --alphas holds 0)."""
    here = [c for c in cells(args) if c.env == env]

    def group(name, algo, alpha):
        return name, [c for c in here if c.algo == algo and c.alpha == alpha]

    out = []
    for family in (("td3bc", "sacbc") if args.datasets else ("td3", "sac")):
        name = FAMILY_NAMES[family]
        groups = []
        if family in args.algos:
            groups = [group(name + ("" if a == 0 else f" + ES α={a:g}"), family, a) for a in args.alphas]
        baseline, baseline_name = BASELINE_OF.get(family, (None, None))
        if baseline in args.algos:
            groups.append(group(baseline_name, baseline, 0.0))
        if groups:
            out.append((name, groups))
    return out


def has_train_rows(run):
    path = os.path.join(run, "train.csv")
    return os.path.exists(path) and len(paper_table.read_csv(path)) > 0


def table(args):
    at = args.at if args.at is not None else args.steps
    for env in args.envs:
        for family, groups in families(args, env):
            finished = [(name, [c.dir for c in group if (c.last_eval_step() or -1) >= at]) for name, group in groups]
            finished = [(name, dirs) for name, dirs in finished if dirs]
            print(f"\n## {env}, {family} family\n")
            if not finished:
                print(f"no cell has reached step {at}")
                continue
            paper_table.table(finished, finished[0][0], args.metric, at, "normalized" if args.datasets else "return")
            if args.figure and all(has_train_rows(d) for _, dirs in finished for d in dirs):
                paper_table.figure(finished, args.eval_every, at, os.path.join(args.figure, f"{env}-{family}"))
            elif args.figure:
                print("\nno Figure 1: some of these runs have no train.csv rows (no update yet)")
    return 0


def main():
    grid = argparse.ArgumentParser(add_help=False)
    grid.add_argument("--datasets", metavar="DIR", help="the offline grid on the D4RL files (NAME.hdf5) in DIR")
    grid.add_argument("--out", help="the grid's root directory (default runs/table1, offline runs/table2)")
    grid.add_argument("--envs", help="comma-separated env ids (default: the six); offline, dataset names "
                      "(default: every DIR/*.hdf5)")
    grid.add_argument("--algos", help="of td3, sac, redq (the default); offline, of td3bc, sacbc, cql, mcq (the default)")
    grid.add_argument("--alphas", default="0,0.1,0.2,0.5,1", help="ES α for TD3 and SAC; 0 is the plain algorithm")
    grid.add_argument("--seeds", default="0-4", help="A-B or a comma-separated list (default 0-4, the paper's 5)")
    grid.add_argument("--steps", type=int, default=1_000_000, help="env steps per cell (offline: gradient steps)")
    grid.add_argument("--eval-every", type=int, default=5000, help="env steps between evaluations (the paper's)")
    grid.add_argument("--threads", type=int, default=1, help="es-train --threads per cell")
    grid.add_argument("--extra", default="", help="more es-train flags for each new cell, baselines included: "
                      "--extra='--eval-episodes 5'")
    grid.add_argument("--es-extra", default="", help="more es-train flags for the ES family's new cells only (not "
                      "REDQ, CQL or MCQ, which keep their own settings): --es-extra='--critics 5'")
    grid.add_argument("--es-train", default=os.path.join(ROOT, "build", "learner", "es-train"))
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)
    sub.add_parser("status", parents=[grid], help="each cell's state")
    sub.add_parser("list", parents=[grid], help="the commands of the cells not done")
    p = sub.add_parser("run", parents=[grid], help="run the cells not done here")
    p.add_argument("--jobs", type=int, default=2, help="cells at a time (default 2, one per core)")
    p = sub.add_parser("table", parents=[grid], help="the tables (and Figure 1) of the finished cells")
    p.add_argument("--metric", default="final", help="final, best or last-K (see paper_table.py)")
    p.add_argument("--at", type=int, help="the step to read every cell at (default --steps)")
    p.add_argument("--figure", metavar="DIR", help="write Figure 1 per env and family into DIR")
    args = ap.parse_args()
    if args.datasets:
        args.datasets = os.path.abspath(args.datasets)
        if not os.path.isdir(args.datasets):
            sys.exit(f"paper_grid: --datasets {args.datasets} is not a directory")
        found = sorted(f[:-len(".hdf5")] for f in os.listdir(args.datasets) if f.endswith(".hdf5"))
        args.envs = args.envs or ",".join(found)
        if not args.envs:
            sys.exit(f"paper_grid: no .hdf5 dataset in {args.datasets}")
    args.out = args.out or os.path.join(ROOT, "runs", "table2" if args.datasets else "table1")
    args.out, args.es_train = os.path.abspath(args.out), os.path.abspath(args.es_train)  # list's lines run anywhere
    args.envs = parse_list(args.envs or ",".join(ENVS), str, "envs")
    known = OFFLINE_ALGOS if args.datasets else ONLINE_ALGOS
    args.algos = parse_list(args.algos or ",".join(known), str, "algos")
    args.alphas = parse_list(args.alphas, float, "alphas")
    args.seeds = parse_seeds(args.seeds)
    unknown = [a for a in args.algos if a not in known]
    if unknown:
        sys.exit(f"paper_grid: unknown --algos {', '.join(unknown)} ({', '.join(known)}"
                 f"{'' if args.datasets else '; td3bc, sacbc, cql and mcq need --datasets'})")
    for name in args.envs if args.datasets else []:
        dataset_task(name)
        if not os.path.exists(os.path.join(args.datasets, name + ".hdf5")):
            sys.exit(f"paper_grid: no dataset {name}.hdf5 in {args.datasets}")
    if args.steps <= 0 or args.eval_every <= 0 or args.steps % args.eval_every:
        sys.exit(f"paper_grid: --steps ({args.steps}) must be a positive multiple of --eval-every "
                 f"({args.eval_every}), so a finished cell's last evaluation is at --steps")
    if args.command in ("list", "run") and not os.access(args.es_train, os.X_OK):
        sys.exit(f"paper_grid: {args.es_train} is not built (bash deploy/build.sh)")
    if args.command == "run" and args.jobs < 1:
        sys.exit("paper_grid: --jobs must be at least 1")
    if args.command == "table" and args.figure:
        os.makedirs(args.figure, exist_ok=True)
    return {"status": status, "list": list_commands, "run": run, "table": table}[args.command](args) or 0


if __name__ == "__main__":
    sys.exit(main())

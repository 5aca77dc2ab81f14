#!/usr/bin/env python3
"""Summarizes es-rl run directories: the learning curve (eval.csv), best and final returns, and the median
update rate (train.csv). Standard library only, so it runs on any python3."""
import argparse
import csv
import os
import statistics
import sys


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("runs", nargs="+", help="run directories")
    ap.add_argument("--threshold", type=float, default=None, help="count runs whose best eval reaches this")
    ap.add_argument("--every", type=int, default=25000, help="print the curve at this step spacing")
    args = ap.parse_args()
    bests = []
    for run in args.runs:
        evals = read_csv(os.path.join(run, "eval.csv"))
        train = read_csv(os.path.join(run, "train.csv")) if os.path.exists(os.path.join(run, "train.csv")) else []
        if not evals:
            print(f"{run}: no evaluations", file=sys.stderr)
            continue
        print(f"\n== {run}")
        print("   env_steps   return_mean   return_std")
        for row in evals:
            if int(row["env_steps"]) % args.every == 0:
                print(f"   {int(row['env_steps']):9d}   {float(row['return_mean']):11.1f}   {float(row['return_std']):10.1f}")
        best = max(evals, key=lambda r: float(r["return_mean"]))
        bests.append(float(best["return_mean"]))
        ups = [float(r["updates_per_s"]) for r in train if r["updates_per_s"] not in ("", "nan")]
        line = (f"   best {float(best['return_mean']):.1f} at {best['env_steps']} steps; "
                f"final {float(evals[-1]['return_mean']):.1f} at {evals[-1]['env_steps']}")
        if ups:
            med = statistics.median(ups)
            line += f"; median {med:.0f} updates/s with env stepping"
        ums = [float(r["update_ms"]) for r in train if r.get("update_ms") not in (None, "", "nan")]
        if ums:
            line += f"; mean update time {statistics.mean(ums):.2f} ms (median window {statistics.median(ums):.2f})"
        wall = float(evals[-1]["wall_s"])
        line += f"; wall {wall / 60:.1f} min"
        print(line)
    if bests:
        print(f"\nbest returns: {', '.join(f'{b:.1f}' for b in bests)}; median {statistics.median(bests):.1f}")
        if args.threshold is not None:
            n = sum(b >= args.threshold for b in bests)
            print(f"{n} of {len(bests)} runs reach a best evaluation return >= {args.threshold:g}")


if __name__ == "__main__":
    main()

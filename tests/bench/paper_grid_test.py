#!/usr/bin/env python3
"""bench/paper_grid.py on a small grid of real es-train runs (Hopper-v2, tiny networks, 1000-2000 steps): it runs
the cells, resumes them further, restarts one that died before its first checkpoint, leaves a running one alone,
prints the tables, and refuses a grid whose last evaluation would not fall on --steps; and the offline grid on a
dataset es-collect records.
Usage: paper_grid_test.py ES_TRAIN"""
import fcntl
import os
import subprocess
import sys
import tempfile
import unittest

GRID = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "bench", "paper_grid.py")
ES_TRAIN = sys.argv.pop(1) if len(sys.argv) > 1 else "build/learner/es-train"
TINY = "--hidden 32,32 --batch-size 64 --start-steps 500 --eval-episodes 1 --checkpoint-every 1000"


def last_eval_step(run):
    with open(os.path.join(run, "eval.csv")) as f:
        return int(f.read().strip().splitlines()[-1].split(",")[0])


class PaperGrid(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.out = os.path.join(cls.tmp.name, "grid")

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def grid(self, command, *more, steps=1000, seeds="0-1", alphas="0,0.2", check=True):
        argv = [sys.executable, GRID, command, "--out", self.out, "--envs", "Hopper-v2", "--algos", "td3",
                "--alphas", alphas, "--seeds", seeds, "--steps", str(steps), "--eval-every", "1000",
                "--es-train", ES_TRAIN, f"--extra={TINY}", *more]
        p = subprocess.run(argv, capture_output=True, text=True, timeout=600)
        if check:
            self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
        return p

    def cell(self, alpha, seed):
        return os.path.join(self.out, "Hopper-v2", f"td3-es{alpha}", f"seed{seed}")

    def test_grid(self):
        self.assertIn("4 todo of 4 cells; 0.0 % of their env steps evaluated", self.grid("status").stdout)
        self.assertEqual(len(self.grid("list").stdout.splitlines()), 4)

        out = self.grid("run", "--jobs", "2").stdout
        self.assertEqual(out.count("finished "), 4, out)
        self.assertIn("4 done of 4 cells", self.grid("status").stdout)
        self.assertEqual(self.grid("list").stdout, "", "nothing left to run")
        self.assertEqual(last_eval_step(self.cell("0.2", 1)), 1000)

        # Further: each cell resumes from its checkpoint rather than starting again.
        self.assertIn("4 started of 4 cells; 50.0 %", self.grid("status", steps=2000).stdout)
        self.assertIn("--resume", self.grid("list", steps=2000).stdout)
        self.grid("run", steps=2000)
        for alpha in ("0", "0.2"):
            for seed in (0, 1):
                run = self.cell(alpha, seed)
                self.assertEqual(last_eval_step(run), 2000)
                with open(os.path.join(run, "log.txt")) as f:
                    self.assertIn("resumed from", f.read())

        table = self.grid("table", steps=2000, check=True).stdout
        self.assertIn("## Hopper-v2, TD3 family", table)
        self.assertIn("| TD3 | 2 |", table)
        self.assertIn("| TD3 + ES α=0.2 | 2 |", table)

        # A cell that died before its first checkpoint (an eval.csv, no checkpoint) is moved aside and run afresh.
        dead = self.cell("0", 2)
        os.makedirs(dead)
        with open(os.path.join(dead, "eval.csv"), "w") as f:
            f.write("env_steps,updates,wall_s,return_mean,return_std,length_mean\n0,0,0,1,0,10\n")
        status = self.grid("status", seeds="2", alphas="0", steps=2000).stdout
        self.assertIn(f"failed   {dead}", status)
        self.assertIn("mv ", self.grid("list", seeds="2", alphas="0", steps=2000).stdout)
        out = self.grid("run", seeds="2", alphas="0", steps=2000).stdout
        self.assertIn(f"moved aside to {dead}.failed-1", out)
        self.assertTrue(os.path.exists(os.path.join(dead + ".failed-1", "eval.csv")), "the dead run is kept")
        self.assertEqual(last_eval_step(dead), 2000)

        # A cell another process holds (es-train's run lock) is running: not listed, not started again.
        held = self.cell("0.2", 2)
        os.makedirs(held)
        with open(os.path.join(held, "lock"), "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
            self.assertIn(f"running  {held}", self.grid("status", seeds="2", alphas="0.2").stdout)
            self.assertEqual(self.grid("list", seeds="2", alphas="0.2").stdout, "")
        self.assertIn(f"todo     {held}", self.grid("status", seeds="2", alphas="0.2").stdout)

    def test_offline_grid(self):
        # A D4RL-named dataset es-collect records; the grid trains TD3+BC on it at two ES α and CQL(TD3+BC), and
        # tables the scores.
        datasets = os.path.join(self.tmp.name, "d4rl")
        os.makedirs(datasets)
        collect = os.path.join(os.path.dirname(os.path.dirname(ES_TRAIN)), "tools", "es-collect")
        subprocess.run([collect, "--random-policy", "--env", "Hopper-v2", "--steps", "3000",
                        "--out", os.path.join(datasets, "hopper-random-v2.hdf5")], check=True, capture_output=True)
        out = os.path.join(self.tmp.name, "table2")

        def grid(command, *more, check=True):
            argv = [sys.executable, GRID, command, "--datasets", datasets, "--out", out, "--algos", "td3bc,cql",
                    "--alphas", "0,0.2", "--seeds", "0", "--steps", "1000", "--eval-every", "500",
                    "--es-train", ES_TRAIN, "--extra=--hidden 32,32 --batch-size 64 --eval-episodes 1", *more]
            p = subprocess.run(argv, capture_output=True, text=True, timeout=600)
            if check:
                self.assertEqual(p.returncode, 0, p.stdout + p.stderr)
            return p

        self.assertIn("3 todo of 3 cells", grid("status").stdout)
        lines = grid("list").stdout.splitlines()
        self.assertTrue(all("--dataset " + os.path.join(datasets, "hopper-random-v2.hdf5") in line for line in lines))
        cql_line = [line for line in lines if "--algo cql" in line]
        self.assertEqual(len(cql_line), 1)
        self.assertIn(os.path.join(out, "hopper-random-v2", "cql", "seed0"), cql_line[0])
        self.assertNotIn("--es-alpha", cql_line[0], "CQL(TD3+BC) runs at its own settings")
        self.assertTrue(all("--hidden 32,32" in line for line in lines), "--extra reaches every cell")
        lines = grid("list", "--es-extra=--critics 3").stdout.splitlines()
        self.assertEqual(["--critics 3" in line for line in lines], ["--algo cql" not in line for line in lines],
                         "--es-extra reaches the ES family's cells only")
        self.assertEqual(grid("run").stdout.count("finished "), 3)
        self.assertIn("3 done of 3 cells", grid("status").stdout)
        cell = os.path.join(out, "hopper-random-v2", "td3bc-es0.2", "seed0")
        with open(os.path.join(cell, "eval.csv")) as f:
            rows = f.read().strip().splitlines()
        self.assertEqual([r.split(",")[1] for r in rows[1:]], ["0", "500", "1000"], "evaluations by gradient step")
        table = grid("table", "--metric", "last-2").stdout
        self.assertIn("## hopper-random-v2, TD3+BC family", table)
        self.assertIn("last-2 D4RL normalized score by step 1000", table)
        self.assertIn("| TD3+BC + ES α=0.2 | 1 |", table)
        self.assertIn("| CQL(TD3+BC) | 1 |", table)
        p = grid("status", "--envs", "pen-human-v1", check=False)
        self.assertIn("cannot tell the task of dataset 'pen-human-v1'", p.stderr)
        p = grid("status", "--algos", "redq", check=False)
        self.assertIn("unknown --algos redq (td3bc, sacbc, cql, mcq)", p.stderr)

    def test_refuses_steps_off_the_evaluation_grid(self):
        p = self.grid("status", steps=1500, check=False)
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("must be a positive multiple of --eval-every", p.stderr)
        p = self.grid("status", "--algos", "ppo", check=False)
        self.assertIn("unknown --algos ppo", p.stderr)


if __name__ == "__main__":
    unittest.main()

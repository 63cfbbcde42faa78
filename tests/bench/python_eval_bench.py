#!/usr/bin/env python3
"""gonio.Database.eval through Python against the C++ loop underneath and against one CLI call
per pair (issue 12): evaluations per second of each and their ratios, on the same pairs of a
20-bin paint database; exits 1 when Python is less than 50 times the CLI's rate. Run by hand
(never by ctest):

    cmake --build BUILD --target gonio gonio_python
    PYTHONPATH=BUILD/client/python GONIO_BIN_DIR=BUILD/bin /usr/bin/python3 \\
        tests/bench/python_eval_bench.py [--pairs N]
"""

import argparse
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

import gonio


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--pairs", type=int, default=1_000_000)
    ap.add_argument("--cli-calls", type=int, default=20)
    args = ap.parse_args()
    cli = os.path.join(os.environ.get("GONIO_BIN_DIR", "build/bin"), "gonio")

    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "paint.db")
        gonio.run("paint-rough-3", theta=[0, 30, 60], rays=2000, out=path)
        db = gonio.open(path)
        rng = np.random.default_rng(1)
        n = args.pairs
        wi = np.stack([rng.uniform(0, 60, n), rng.uniform(0, 360, n)], axis=1)
        wo = np.stack([np.degrees(np.arccos(rng.uniform(-1, 1, n))), rng.uniform(0, 360, n)],
                      axis=1)
        db.eval(wi[:1000], wo[:1000])  # warm up the thread pool

        # Best of three of each, wall clock and CPU time (all threads): on a shared machine the
        # wall figures move with the load, the CPU figures show what a call costs.
        python_s = python_cpu = serial_s = serial_cpu = float("inf")
        for _ in range(3):
            wall, cpu = time.perf_counter(), time.process_time()
            f = db.eval(wi, wo)
            python_s = min(python_s, time.perf_counter() - wall)
            python_cpu = min(python_cpu, time.process_time() - cpu)
            cpu = time.process_time()
            serial_s = min(serial_s, db._time_serial_eval(wi, wo))
            serial_cpu = min(serial_cpu, time.process_time() - cpu)

        cli_s = 0.0
        for i in range(args.cli_calls):
            start = time.perf_counter()
            subprocess.run([cli, "eval", path, "--in", f"{wi[i, 0]!r},{wi[i, 1]!r}", "--out",
                            f"{wo[i, 0]!r},{wo[i, 1]!r}", "--json"], check=True,
                           capture_output=True)
            cli_s += time.perf_counter() - start

    py_rate = n / python_s
    cpp_rate = n / serial_s
    cli_rate = args.cli_calls / cli_s
    print(f"{n} pairs x {f.shape[1]} bins on {os.cpu_count()} cores "
          f"(load average {os.getloadavg()[0]:.1f})")
    print(f"  db.eval through Python (all cores): {py_rate:12.4g} evaluations/s, "
          f"{n / python_cpu:10.4g} per CPU second")
    print(f"  C++ BrdfQuery::Evaluate, one thread: {cpp_rate:12.4g} evaluations/s, "
          f"{n / serial_cpu:10.4g} per CPU second")
    print(f"  gonio eval CLI, one call per pair:   {cli_rate:12.4g} evaluations/s")
    print(f"ratio Python / C++ one thread: {py_rate / cpp_rate:.2f} wall, "
          f"{serial_cpu / python_cpu:.2f} per CPU second")
    print(f"ratio Python / CLI per pair:   {py_rate / cli_rate:.0f} (goal >= 50: "
          f"{'met' if py_rate / cli_rate >= 50 else 'NOT met'})")
    # The printed goal is enforced (issue 10 item 9): exit 1 below it.
    return 0 if py_rate / cli_rate >= 50 else 1


if __name__ == "__main__":
    sys.exit(main())

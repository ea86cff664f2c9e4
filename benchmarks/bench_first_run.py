"""First run of an installed pneumo: import, load and run a scenario in a fresh process.

Measures the README's path (``pip install .``, which compiles the kernel ahead of
time), not the source tree: the probe runs in an empty folder with PYTHONPATH
unset, so it imports the installed package.  Median and spread of N processes.

    python benchmarks/bench_first_run.py [--python PATH] [--runs N] [--scenario S1]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

PROBE = """
import json, sys, time
t0 = time.perf_counter()
import pneumo
from pneumo.solvers import fast
sim = pneumo.load(sys.argv[1])
t1 = time.perf_counter()
sim.run()
t2 = time.perf_counter()
print(json.dumps({"total": t2 - t0, "run": t2 - t1, "kind": fast.kernel_kind(),
                  "numba": "numba" in sys.modules}))
"""


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--python", default=sys.executable,
                        help="interpreter of the environment pneumo is installed in")
    parser.add_argument("--runs", type=int, default=5, help="fresh processes (default 5)")
    parser.add_argument("--scenario", default="S1", help="built-in scenario (default S1)")
    args = parser.parse_args()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    results = []
    with tempfile.TemporaryDirectory() as empty:
        for _ in range(args.runs):
            proc = subprocess.run([args.python, "-c", PROBE, args.scenario], cwd=empty,
                                  env=env, capture_output=True, text=True, timeout=600)
            if proc.returncode != 0:
                print(proc.stderr.strip().splitlines()[-1], file=sys.stderr)
                return 1
            results.append(json.loads(proc.stdout))
    totals = [r["total"] for r in results]
    print(f"first run of an installed pneumo, {args.scenario}, {args.runs} fresh processes "
          f"({args.python}):")
    print(f"  kernel: {results[0]['kind']}; numba imported: {results[0]['numba']}")
    print(f"  import + load + first run: median {statistics.median(totals):.3f} s "
          f"(min {min(totals):.3f}, max {max(totals):.3f}); target <= 5 s: "
          f"{'met' if statistics.median(totals) <= 5.0 else 'MISSED'}")
    print(f"  of which the run: median {statistics.median(r['run'] for r in results):.4f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())

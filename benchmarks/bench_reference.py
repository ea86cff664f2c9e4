"""Speed of the reference scenarios S1-S9: warm runs, first runs, import time.

This is a benchmark, not a test: it measures and prints, and judges nothing
but the targets of the simulator-core issue:

* warm: the median over S1-S9 of the median ``Simulation.run()`` time is at
  most 2.5 ms (after one untimed run in the same process);
* first run: ``pneumo.load(name)`` plus the first ``.run()`` in a fresh Python
  process takes at most 5 s, with the on-disk kernel cache warm and cold (an
  empty ``PNEUMO_CACHE_DIR``: the kernel is compiled by numba);
* ``import pneumo`` takes under 0.5 s.

Run from the repository's root (the ``src`` folder beside ``benchmarks`` is
used when it holds pneumo, so the working tree is what is measured)::

    python benchmarks/bench_reference.py
    python benchmarks/bench_reference.py --runs 50 --json bench.json
    python benchmarks/bench_reference.py --skip-cold

Every time is wall-clock time from :func:`time.perf_counter`.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
SRC = ROOT / "src"
SCENARIOS = [f"S{i}" for i in range(1, 10)]

TARGET_WARM_MS = 2.5
TARGET_FIRST_S = 5.0
TARGET_IMPORT_S = 0.5

IMPORT_REPEATS = 5
REFERENCE_RUNS = 3

# run in a fresh interpreter: time the import, the load and the first run
_FIRST_RUN_CHILD = """
import json, sys, time
t0 = time.perf_counter()
import pneumo
t1 = time.perf_counter()
sim = pneumo.load(sys.argv[1])
t2 = time.perf_counter()
result = sim.run()
t3 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "load_s": t2 - t1, "run_s": t3 - t2,
                  "first_run_s": t3 - t1, "steps": result.info.get("accepted")}))
"""

_IMPORT_CHILD = """
import time
t0 = time.perf_counter()
import pneumo
t1 = time.perf_counter()
print(repr(t1 - t0))
"""


def _use_working_tree() -> dict[str, str]:
    """Make this process and its children import pneumo from ``ROOT/src`` if it is there."""
    env = dict(os.environ)
    if (SRC / "pneumo" / "__init__.py").is_file():
        if str(SRC) not in sys.path:
            sys.path.insert(0, str(SRC))
        old = env.get("PYTHONPATH")
        env["PYTHONPATH"] = str(SRC) + (os.pathsep + old if old else "")
    return env


def _child(code: str, args: list[str], env: dict[str, str]) -> tuple[str, float]:
    """Run ``python -c code args`` in a fresh interpreter; its stdout and wall time [s]."""
    started = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", code, *args], env=env, capture_output=True,
                          text=True, check=False)
    wall = time.perf_counter() - started
    if proc.returncode != 0:
        raise SystemExit(f"bench_reference: child process failed ({proc.returncode}):\n"
                         f"{proc.stderr.strip()}")
    return proc.stdout.strip(), wall


def _kernel_cached(env: dict[str, str]) -> bool:
    """Whether the on-disk kernel cache that a child with ``env`` would use holds a kernel."""
    from pneumo.solvers.fast import cache_dir

    saved = os.environ.get("PNEUMO_CACHE_DIR")
    try:
        if env.get("PNEUMO_CACHE_DIR"):
            os.environ["PNEUMO_CACHE_DIR"] = env["PNEUMO_CACHE_DIR"]
        else:
            os.environ.pop("PNEUMO_CACHE_DIR", None)
        folder = cache_dir()  # named after a hash of the kernel sources as they are now
    finally:
        if saved is None:
            os.environ.pop("PNEUMO_CACHE_DIR", None)
        else:
            os.environ["PNEUMO_CACHE_DIR"] = saved
    return folder.is_dir() and any(folder.rglob("*.nbi"))


def first_run(name: str, env: dict[str, str]) -> dict[str, Any]:
    """Import, load and first run of ``name`` in a fresh process [s]."""
    cached = _kernel_cached(env)
    out, wall = _child(_FIRST_RUN_CHILD, [name], env)
    data: dict[str, Any] = json.loads(out.splitlines()[-1])
    data["process_wall_s"] = wall
    data["kernel_cache_found"] = cached
    return data


def import_times(env: dict[str, str], repeats: int) -> dict[str, Any]:
    """``import pneumo`` time: fresh-interpreter difference and in-process perf_counter [s]."""
    bare, with_import, inside = [], [], []
    for _ in range(repeats):  # interleaved, so that drift hits both alike
        bare.append(_child("pass", [], env)[1])
        with_import.append(_child("import pneumo", [], env)[1])
        inside.append(float(_child(_IMPORT_CHILD, [], env)[0]))
    return {
        "python_pass_median_s": statistics.median(bare),
        "python_import_median_s": statistics.median(with_import),
        "subprocess_difference_s": statistics.median(with_import) - statistics.median(bare),
        "in_process_median_s": statistics.median(inside),
        "in_process_all_s": inside,
    }


def warm_runs(name: str, runs: int, reference_runs: int) -> dict[str, Any]:
    """Warm ``.run()`` times of one loaded scenario, fast and reference [s]."""
    import pneumo

    sim = pneumo.load(name)
    result = sim.run()  # untimed: compiles or loads the kernel, warms caches
    times, solver_times = [], []
    for _ in range(runs):
        started = time.perf_counter()
        result = sim.run()
        times.append(time.perf_counter() - started)
        solver_times.append(float(result.info["elapsed_s"]))
    ref_times = []
    for _ in range(reference_runs):
        started = time.perf_counter()
        sim.run(solver="reference")
        ref_times.append(time.perf_counter() - started)
    return {
        "warm_median_s": statistics.median(times),
        "warm_min_s": min(times),
        "warm_all_s": times,
        "solver_only_median_s": statistics.median(solver_times),
        "reference_median_s": statistics.median(ref_times),
        "reference_all_s": ref_times,
        "speedup": statistics.median(ref_times) / statistics.median(times),
        "steps": int(result.info.get("accepted", 0)),
        "rejected": int(result.info.get("rejected", 0)),
        "records": int(result.t.size),
    }


def _load() -> str:
    """The 1-minute load average (other processes competing for the CPUs), or '?'."""
    try:
        return f"{os.getloadavg()[0]:.2f}"
    except OSError:
        return "?"


def _verdict(ok: bool) -> str:
    return "met" if ok else "MISSED"


def _machine() -> dict[str, Any]:
    info: dict[str, Any] = {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
    }
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    info["processor"] = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    for module in ("numpy", "scipy", "numba"):
        try:
            info[module] = __import__(module).__version__
        except ImportError:
            info[module] = None
    return info


def _table(header: list[str], rows: list[list[str]]) -> None:
    """Print a Markdown table, the first column left-aligned and the rest right-aligned."""
    print("| " + " | ".join(header) + " |")
    print("| --- |" + " ---: |" * (len(header) - 1))
    for row in rows:
        print("| " + " | ".join(row) + " |")


def main(argv: list[str] | None = None) -> int:
    """Measure, print the Markdown table and the summary, optionally write JSON."""
    parser = argparse.ArgumentParser(
        prog="bench_reference.py",
        description="Speed benchmark of the reference scenarios S1-S9 (not a test): warm "
        "run times, first run in a fresh process with the kernel cache warm and cold, and "
        "the import time of pneumo.",
    )
    parser.add_argument("--runs", type=int, default=20, metavar="N",
                        help="timed warm runs per scenario (default 20, at least 1)")
    parser.add_argument("--json", metavar="PATH", help="also write every number as JSON")
    parser.add_argument("--skip-cold", action="store_true",
                        help="skip the cold-cache first run (a numba compile, ~15-20 s)")
    args = parser.parse_args(argv)
    if args.runs < 1:
        parser.error("--runs must be at least 1")

    env = _use_working_tree()
    machine = _machine()
    load_start = _load()
    print(f"# pneumo reference benchmark: {machine['cpu_count']} CPUs, {machine['processor']}, "
          f"Python {machine['python']}, numba {machine['numba']}; load average at start "
          f"{load_start}", flush=True)

    # make sure the on-disk kernel cache is warm before measuring first runs against it
    first_run("S1", env)
    first: dict[str, dict[str, Any]] = {}
    for name in SCENARIOS:
        first[name] = first_run(name, env)
        note = "" if first[name]["kernel_cache_found"] else (
            "  WARNING: no cached kernel for the current sources (edited meanwhile?): "
            "this run compiled")
        print(f"  first run {name} (warm cache): {first[name]['first_run_s']:.3f} s{note}",
              flush=True)

    cold: dict[str, Any] | None = None
    if not args.skip_cold:
        folder = tempfile.mkdtemp(prefix="pneumo-cold-cache-")
        try:
            cold = first_run("S1", {**env, "PNEUMO_CACHE_DIR": folder})
        finally:
            shutil.rmtree(folder, ignore_errors=True)
        print(f"  first run S1 (cold cache): {cold['first_run_s']:.3f} s", flush=True)

    imports = import_times(env, IMPORT_REPEATS)

    warm: dict[str, dict[str, Any]] = {}
    for name in SCENARIOS:
        warm[name] = warm_runs(name, args.runs, REFERENCE_RUNS)
        print(f"  warm {name}: {warm[name]['warm_median_s'] * 1e3:.3f} ms", flush=True)

    print()
    print(f"Warm `.run()`: median and min of {args.runs} runs after one untimed run; reference "
          f"(scipy Radau): median of {REFERENCE_RUNS}.")
    print()
    _table(["scenario", "warm median [ms]", "warm min [ms]", "reference median [ms]",
            "speed-up", "steps"],
           [[name, f"{w['warm_median_s'] * 1e3:.3f}", f"{w['warm_min_s'] * 1e3:.3f}",
             f"{w['reference_median_s'] * 1e3:.1f}", f"{w['speedup']:.0f}x", str(w["steps"])]
            for name, w in ((n, warm[n]) for n in SCENARIOS)])
    print()
    print("First run in a fresh process (`pneumo.load(name)` + first `.run()`), kernel cache "
          "warm:")
    print()
    _table(["scenario", "load + first run [s]", "of which run [s]", "import [s]",
            "process wall [s]"],
           [[name, f"{f['first_run_s']:.3f}", f"{f['run_s']:.3f}", f"{f['import_s']:.3f}",
             f"{f['process_wall_s']:.3f}"] for name, f in ((n, first[n]) for n in SCENARIOS)])
    print()

    median_warm = statistics.median(w["warm_median_s"] for w in warm.values())
    worst_first = max(f["first_run_s"] for f in first.values())
    worst_name = max(first, key=lambda n: first[n]["first_run_s"])
    import_s = imports["subprocess_difference_s"]
    import_in = imports["in_process_median_s"]
    print(f"median over S1-S9 of the warm medians: {median_warm * 1e3:.3f} ms "
          f"(target <= {TARGET_WARM_MS} ms: {_verdict(median_warm * 1e3 <= TARGET_WARM_MS)})")
    print(f"first run, warm cache: S1 {first['S1']['first_run_s']:.3f} s, slowest "
          f"{worst_name} {worst_first:.3f} s (target <= {TARGET_FIRST_S:g} s: "
          f"{_verdict(worst_first <= TARGET_FIRST_S)})")
    if cold is not None:
        cold_ok = cold["first_run_s"] <= TARGET_FIRST_S
        print(f"first run, cold cache (S1, numba compile): {cold['first_run_s']:.3f} s "
              f"(target <= {TARGET_FIRST_S:g} s: {_verdict(cold_ok)})")
    else:
        print("first run, cold cache: skipped (--skip-cold)")
    print(f"import pneumo: {import_s:.3f} s (median of {IMPORT_REPEATS}: `python -c \"import "
          f"pneumo\"` minus `python -c \"pass\"`), {import_in:.3f} s in-process "
          f"(target < {TARGET_IMPORT_S} s: {_verdict(max(import_s, import_in) < TARGET_IMPORT_S)})")

    print(f"load average: {load_start} at the start, {_load()} at the end (on "
          f"{machine['cpu_count']} CPUs; the end value includes this benchmark's own process, "
          "about 1; more than that means other processes competed and inflated the times)")

    if args.json:
        data = {
            "machine": machine,
            "load_average_start": load_start,
            "load_average_end": _load(),
            "runs": args.runs,
            "reference_runs": REFERENCE_RUNS,
            "warm": warm,
            "first_run_warm_cache": first,
            "first_run_cold_cache": cold,
            "import": imports,
            "summary": {
                "median_of_warm_medians_s": median_warm,
                "first_run_warm_cache_max_s": worst_first,
                "first_run_cold_cache_s": None if cold is None else cold["first_run_s"],
                "import_s": import_s,
                "import_in_process_s": import_in,
            },
            "targets": {"warm_median_ms": TARGET_WARM_MS, "first_run_s": TARGET_FIRST_S,
                        "import_s": TARGET_IMPORT_S},
        }
        Path(args.json).write_text(json.dumps(data, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""The fuzz of the examples and the built-in scenarios: every value of every file, mutated.

Two families of mutation:

* every numeric leaf (a number such as ``20`` or ``0.05``, or a quantity such as
  ``"80 mm"``, at any depth: arrays of set-points and schedules included) becomes
  in turn zero, its negation, 1e9, 1e-320 (a subnormal), nan, inf, a word, or is
  removed (:data:`HOW`);
* every entry of every table and array, numeric or not (a component's ``type``,
  a connection, a whole table) is replaced by a list holding it, by a table
  holding it, by a string, or is deleted (:data:`NODE_HOW`).

The mutated scenario is loaded and run in this process; the outcome is one of

``refused``
    an :class:`~pneumo.errors.InputError`: one line naming the key;
``finite``
    a run whose every figure of merit is finite or None;
``solver``
    a :class:`~pneumo.errors.SolverError` (the solver said when and why; this
    includes a run that used its whole step budget);
``bad``
    anything else: a traceback, a message of several lines, a non-finite figure.

``python tests/fuzzing.py`` runs every mutation in worker processes (``--workers``,
default 2); a run of more than ``--timeout`` (default 60 s) of processor time, or
killed after three times that on the wall clock, is counted ``slow``; it prints the
counts
(docs/reliability.md lists them); the test suite runs a fixed sample
(tests/test_fuzz.py).  Each run is bounded by ``simulation.max_steps`` =
:data:`STEPS` so that one mutation costs at most a fraction of a second.
"""

from __future__ import annotations

import argparse
import copy
import math
import multiprocessing
import sys
import time
from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").rglob("*.toml"))
PRESETS = sorted((ROOT / "src" / "pneumo" / "presets").glob("*.toml"))
FILES = EXAMPLES + PRESETS
#: the step budget of each fuzzed run (the examples need at most about 30 000)
STEPS = 100_000
#: mutations of a numeric leaf
HOW = ("zero", "negated", "1e9", "tiny", "nan", "inf", "text", "removed")
#: mutations of any entry of a table or an array
NODE_HOW = ("list", "table", "string", "deleted")
#: a subnormal double: lengths and volumes made of it underflow to zero
TINY = 1e-320

Path_ = tuple[str | int, ...]


def _number_of(value: Any) -> tuple[float, str] | None:
    """``(number, unit text)`` of a numeric leaf, else None.

    >>> _number_of(20), _number_of("80 mm"), _number_of("valve"), _number_of(True)
    ((20.0, ''), (80.0, ' mm'), None, None)
    """
    if isinstance(value, bool):
        return None
    if isinstance(value, int | float):
        return float(value), ""
    if isinstance(value, str):
        head, sep, tail = value.strip().partition(" ")
        try:
            return float(head), sep + tail
        except ValueError:
            return None
    return None


def nodes(doc: Any, path: Path_ = ()) -> Iterator[Path_]:
    """The paths of every entry of every table and array of ``doc``, parents first."""
    children = doc.items() if isinstance(doc, dict) else enumerate(doc) \
        if isinstance(doc, list) else ()
    for key, value in children:
        yield (*path, key)
        yield from nodes(value, (*path, key))


def leaves(doc: Any, path: Path_ = ()) -> Iterator[Path_]:
    """The paths of every numeric leaf of ``doc``."""
    for p in nodes(doc, path):
        if _number_of(_at(doc, p[len(path):])) is not None:
            yield p


def _at(doc: Any, path: Path_) -> Any:
    for part in path:
        doc = doc[part]
    return doc


def _string(value: Any) -> str:
    """The string a value is replaced by: a number's text (``20`` -> ``"20"``), else a word."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        return repr(value)
    return "x" if value != "x" else "y"


def mutated(doc: dict[str, Any], path: Path_, how: str) -> dict[str, Any]:
    """A copy of ``doc`` with the entry at ``path`` mutated ``how`` (:data:`HOW`, :data:`NODE_HOW`;
    ``"none"`` leaves it as it is)."""
    out = copy.deepcopy(doc)
    if how == "none":
        return out
    node: Any = _at(out, path[:-1])
    last = path[-1]
    value = node[last]
    if how in ("removed", "deleted"):
        del node[last]
        return out
    if how in NODE_HOW:
        node[last] = {"list": lambda: [value], "table": lambda: {"value": value},
                      "string": lambda: _string(value)}[how]()
        return out
    number, unit = _number_of(value) or (0.0, "")
    if how == "text":
        node[last] = "text"
        return out
    new = {"zero": 0.0, "negated": -number, "1e9": 1e9, "tiny": TINY, "nan": math.nan,
           "inf": math.inf}[how]
    if isinstance(value, str):
        node[last] = f"{new!r}{unit}"
    elif isinstance(value, int) and how in ("zero", "negated", "1e9"):
        node[last] = int(new)
    else:
        node[last] = new
    return out


def _fuzzed(path: Path_) -> bool:
    """Whether ``path`` is mutated: not ``simulation.max_steps``, which bounds each run."""
    return path[:2] != ("simulation", "max_steps") and path != ("simulation",)


def _mutations(raw: dict[str, Any], merged: dict[str, Any]) -> list[tuple[Path_, str]]:
    """The (path, kind) mutations of one file: its own entries, as they are in ``merged``
    (the file laid over the scenario it extends)."""
    out = []
    for path in nodes(raw):
        if not _fuzzed(path):
            continue
        try:
            value = _at(merged, path)
        except (KeyError, IndexError, TypeError):
            continue  # 'extends' itself, consumed by the merge
        if _number_of(value) is not None:
            out += [(path, how) for how in HOW]
            kinds: tuple[str, ...] = ("list", "table", "string")  # 'removed' deletes it
        else:
            kinds = NODE_HOW if not isinstance(value, dict) else ("list", "string", "deleted")
        out += [(path, how) for how in kinds]
    return out


def cases(files: list[Path] | None = None) -> list[tuple[Path, Path_, str]]:
    """Every (file, entry, mutation) of the fuzz, in a fixed order."""
    import tomllib

    sys.path.insert(0, str(ROOT / "src"))
    from pneumo.io.scenario import read_with_base

    out = []
    for file in FILES if files is None else files:
        raw = tomllib.loads(file.read_text())
        out += [(file, path, how) for path, how in _mutations(raw, read_with_base(file))]
    return out


def outcome(file: Path, path: Path_, how: str) -> tuple[str, str]:
    """Load and run one mutation: its outcome (see the module) and a detail."""
    from pneumo.errors import InputError, SolverError
    from pneumo.io.scenario import apply_overrides, build_scenario, read_with_base
    from pneumo.simulation import Simulation

    try:
        doc = mutated(read_with_base(file), path, how)
        doc, keys = apply_overrides(doc, [f"simulation.max_steps={STEPS}"])
        sim = Simulation(build_scenario(doc, str(file), keys))
        metrics = sim.run().metrics()
    except InputError as exc:
        text = str(exc)
        if "\n" in text or not text:
            return "bad", f"a refusal of several lines: {text!r}"
        return "refused", text
    except SolverError as exc:
        return "solver", str(exc).split(" (state:")[0]
    except Exception as exc:
        return "bad", f"{type(exc).__name__}: {exc}"
    bad = [k for k, v in metrics.items() if isinstance(v, float) and not math.isfinite(v)
           and k != "settling_s"]
    if bad:
        return "bad", f"non-finite figures: {', '.join(bad)}"
    return "finite", ""


def sample(everything: list[tuple[Path, Path_, str]], per_group: int, seed: int = 23
           ) -> list[tuple[Path, Path_, str]]:
    """At most ``per_group`` cases of every (file, mutation kind), drawn with ``seed``: every
    file and every kind represented, the same cases every time."""
    import random

    groups: dict[tuple[Path, str], list[tuple[Path, Path_, str]]] = {}
    for case in everything:
        groups.setdefault((case[0], case[2]), []).append(case)
    rng = random.Random(seed)
    picked = []
    for key in sorted(groups, key=lambda k: (str(k[0]), k[1])):
        group = groups[key]
        picked += group if len(group) <= per_group else rng.sample(group, per_group)
    return picked


def _label(file: Path, path: Path_, how: str) -> str:
    return f"{file.relative_to(ROOT)} {'.'.join(str(p) for p in path)} {how}"


def run(sample: list[tuple[Path, Path_, str]]) -> tuple[Counter[str], list[str]]:
    """The outcome counts of ``sample`` (in this process) and a line for every ``bad`` one."""
    counts: Counter[str] = Counter()
    bad = []
    for file, path, how in sample:
        kind, detail = outcome(file, path, how)
        counts[kind] += 1
        if kind == "bad":
            bad.append(f"{_label(file, path, how)}: {detail}")
    return counts, bad


#: files whose runs load every compiled kernel (open loop, compiled closed loop)
WARM_UP = ("src/pneumo/presets/paper.toml", "examples/control/position_pid.toml",
           "examples/control/force_regulated.toml")


def _warm_up() -> None:  # pragma: no cover - a worker of the full fuzz
    """Run a few files as they are, so that loading (or compiling) the kernels is not
    counted in a run's time."""
    for name in WARM_UP:
        outcome(ROOT / name, (), "none")


def _serve(conn: Any) -> None:  # pragma: no cover - a worker of the full fuzz
    """A worker: warm up, say so, then run each case received on ``conn`` and send back
    (outcome, detail, seconds)."""
    sys.path.insert(0, str(ROOT / "src"))
    _warm_up()
    conn.send("ready")
    while True:
        try:
            case = conn.recv()
        except EOFError:  # the fuzz is gone
            return
        if case is None:
            return
        started, cpu = time.perf_counter(), time.process_time()
        kind, detail = outcome(*case)
        conn.send((kind, detail, time.perf_counter() - started, time.process_time() - cpu))


class _Worker:  # pragma: no cover - a worker of the full fuzz
    def __init__(self, ctx: Any):
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(target=_serve, args=(child,), daemon=True)
        self.process.start()
        child.close()
        self.ready = False
        self.case: tuple[Path, Path_, str] | None = None
        self.started = 0.0

    def give(self, case: tuple[Path, Path_, str]) -> None:
        self.case, self.started = case, time.perf_counter()
        self.conn.send(case)

    def kill(self) -> None:
        self.process.kill()
        self.process.join()


def run_parallel(everything: list[tuple[Path, Path_, str]], workers: int, timeout: float,
                 progress: bool = True, kill_after: float | None = None
                 ) -> tuple[Counter[str], list[str], tuple[float, float]]:
    """Every case in ``workers`` processes: a run of more than ``timeout`` s of processor
    time, or killed after ``kill_after`` s of wall-clock time (default ``3 * timeout``: a
    loaded machine stretches the wall clock), is ``slow``.

    Returns the counts, a line for each ``bad`` or ``slow`` case, and the longest run
    [s] (wall clock, processor).  A worker warms up (:data:`WARM_UP`) before its first
    case, untimed.
    """
    kill = 3 * timeout if kill_after is None else kill_after
    from multiprocessing.connection import wait

    ctx = multiprocessing.get_context("spawn")
    # the first worker compiles the kernels into numba's cache (when they are not there);
    # the others start once it is ready and load them from there
    pool = [_Worker(ctx)]
    wait([pool[0].conn])
    todo = list(reversed(everything))
    counts: Counter[str] = Counter()
    lines: list[str] = []
    longest = (0.0, 0.0)
    done = 0
    pool += [_Worker(ctx) for _ in range(workers - 1)]
    while done < len(everything):
        busy = [w for w in pool if w.case is not None]
        now = time.perf_counter()
        left = min((w.started + kill - now for w in busy), default=None)
        ready = wait([w.conn for w in pool if w.case is not None or not w.ready],
                     timeout=None if left is None else max(0.0, left))
        for i, w in enumerate(pool):
            if not w.ready:
                if w.conn in ready:
                    try:
                        w.ready = w.conn.recv() == "ready"
                    except EOFError:  # died warming up: start another
                        w.kill()
                        pool[i] = _Worker(ctx)
                        continue
                    if todo:
                        w.give(todo.pop())
                continue
            if w.case is None:
                continue
            case = w.case
            if w.conn in ready:
                try:
                    kind, detail, seconds, cpu = w.conn.recv()
                except EOFError:  # the worker died (a crash in compiled code)
                    kind, detail, seconds, cpu = "bad", "the worker process died", 0.0, 0.0
                    w.kill()
                    pool[i] = w = _Worker(ctx)
                if cpu > timeout:
                    kind, detail = "slow", f"{cpu:.0f} s of processor time ({kind})"
            elif time.perf_counter() - w.started >= kill:
                kind, detail, seconds, cpu = "slow", f"killed after {kill:g} s", kill, kill
                w.kill()
                pool[i] = w = _Worker(ctx)
            else:
                continue
            w.case = None
            done += 1
            longest = (max(longest[0], seconds), max(longest[1], cpu))
            counts[kind] += 1
            if kind in ("bad", "slow"):
                lines.append(f"{_label(*case)}: {detail}")
                if progress:
                    print(f"  {kind}: {lines[-1]}", file=sys.stderr, flush=True)
            if progress and done % 500 == 0:
                print(f"fuzz: {done}/{len(everything)}", file=sys.stderr, flush=True)
            if todo and w.ready:
                w.give(todo.pop())
    for w in pool:
        if w.ready:
            w.conn.send(None)
        w.process.join(timeout=5)
        if w.process.is_alive():
            w.kill()
    return counts, lines, longest


def main(argv: list[str] | None = None) -> int:  # pragma: no cover - the full fuzz
    """``python tests/fuzzing.py``: every mutation, the counts for docs/reliability.md."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--timeout", type=float, default=60.0,
                        help="processor time over which a run is slow [s] (default 60)")
    parser.add_argument("--kill-after", type=float, default=None,
                        help="wall-clock time after which a run is killed and counted slow "
                        "[s] (default 3 x --timeout)")
    parser.add_argument("--kinds", help="comma-separated mutation kinds (default: all)")
    parser.add_argument("--per-group", type=int, metavar="N",
                        help="at most N cases of each file and kind, drawn with a fixed seed "
                        "(default: every case)")
    args = parser.parse_args(argv)
    everything = cases()
    if args.kinds:
        wanted = set(args.kinds.split(","))
        everything = [c for c in everything if c[2] in wanted]
    if args.per_group:
        everything = sample(everything, args.per_group)
    started = time.perf_counter()
    counts, lines, longest = run_parallel(everything, args.workers, args.timeout,
                                          kill_after=args.kill_after)
    print(f"{len(everything)} mutations of {len({c[0] for c in everything})} files in "
          f"{time.perf_counter() - started:.0f} s ({args.workers} workers), longest run "
          f"{longest[0]:.1f} s ({longest[1]:.1f} s of processor time): " + ", ".join(
              f"{counts[k]} {k}" for k in ("refused", "finite", "solver", "bad", "slow")))
    by_kind = Counter(c[2] for c in everything)
    print("  by kind: " + ", ".join(f"{k} {n}" for k, n in by_kind.items()))
    for line in lines:
        print("  " + line)
    return 1 if counts["bad"] or counts["slow"] else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

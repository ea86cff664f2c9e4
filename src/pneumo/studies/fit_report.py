"""What ``pneumo fit`` writes: the summary, ``fit.json``, the fitted scenario, the plot."""

from __future__ import annotations

import json
import math
import shlex
from pathlib import Path
from typing import Any

from pneumo.io.output import write_atomic
from pneumo.studies.fit import Fit


def _finite(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def report_data(f: Fit) -> dict[str, Any]:
    """``fit.json``: every number in SI, an interval that cannot be computed null."""
    keys = [p.key for p in f.parameters]
    params = {}
    for p in f.parameters:
        low, high = f.ci95[p.key]
        params[p.key] = {"value": f.values[p.key], "ci95_low": _finite(low),
                         "ci95_high": _finite(high), "unit": _unit_of(f, p.key),
                         "start": p.start_si, "range": [p.lo_si, p.hi_si]}
    return {
        "parameters": params,
        "correlation": {"keys": keys,
                        "matrix": [[_finite(c) for c in row] for row in f.correlation]},
        "experiments": [{"file": str(e.file), "sha256": e.log.sha256, "sets": e.sets,
                         "rms": f.rms[k], "noise": e.sigma,
                         "samples": {n: int(y.size) for n, (_, y) in e.log.signals.items()},
                         "delay_s": f.delays[k]}
                        for k, e in enumerate(f.experiments)],
        "warnings": f.warnings,
        "notes": f.notes,
        "converged": f.converged,
        "message": f.message,
        "evaluations": f.evaluations,
        "failed_evaluations": f.failed_evaluations,
        "samples": f.n_samples,
        "effective_samples": f.n_effective,
        "elapsed_s": f.elapsed_s,
    }


def _unit_of(f: Fit, key: str) -> str:
    """The SI unit of a fitted key, from the unit its ``--vary`` range was written in."""
    from pneumo.units import DIMENSIONS, UnitError, parse_quantity, si_unit

    unit = next(p for p in f.parameters if p.key == key).variable.unit
    if not unit:
        return "-"
    for dim in DIMENSIONS:
        try:
            parse_quantity(f"1 {unit}", dim, p_ambient=1e5)
        except (UnitError, ValueError):
            continue
        return si_unit(dim)
    return "-"


def write_json(f: Fit, path: str) -> None:
    text = json.dumps(report_data(f), indent=1, allow_nan=False) + "\n"
    if path == "-":
        print(text, end="")
        return
    write_atomic(path, lambda fh: fh.write(text.encode()))


def summary(f: Fit) -> str:
    """The lines ``pneumo fit`` prints."""
    lines = [f"fit: {len(f.parameters)} parameters to {len(f.experiments)} experiments, "
             f"{f.n_samples} samples ({f.n_effective:.0f} effective), {f.evaluations} "
             f"evaluations in {f.elapsed_s:.1f} s: "
             + ("converged" if f.converged else f"NOT converged ({f.message})")]
    width = max(len(p.key) for p in f.parameters)
    for p in f.parameters:
        low, high = f.ci95[p.key]
        v = p.variable
        shown = v.display(f.values[p.key])
        if low is None or high is None:
            interval = "interval: not computed"
        else:
            interval = (f"95 %: {v.display(low):.5g} to {v.display(high):.5g}")
        lines.append(f"  {p.key:<{width}}  {shown:.5g} {v.unit}".rstrip() + f"  ({interval}; "
                     f"start {v.display(p.start_si):.5g})")
    for k, e in enumerate(f.experiments):
        parts = ", ".join(f"{n} {_shown(f, n, x)}" for n, x in f.rms[k].items())
        delay = f"; delay {f.delays[k] * 1e3:.3g} ms" if f.delays[k] else ""
        lines.append(f"  {e.file.name}: RMS residual {parts}{delay}")
    lines += [f"  note: {w}" for w in f.notes]
    lines += [f"  warning: {w}" for w in f.warnings]
    return "\n".join(lines)


def _shown(f: Fit, name: str, x: float) -> str:
    unit = f.units.get(name, "")
    if unit == "m":
        return f"{x * 1e3:.3g} mm"
    if unit == "Pa":
        return f"{x / 1e5:.3g} bar"
    return f"{x:.3g} {unit}".rstrip()


def write_scenario(f: Fit, base: str, command: list[str], path: str) -> None:
    """The base scenario with the fitted values, a comment block saying how (atomically)."""
    from pneumo.io.scenario import read_document
    from pneumo.simulation import resolve
    from pneumo.studies.runner import set_values
    from pneumo.studies.tomlout import dumps

    doc = read_document(resolve(base))
    fitted, _ = set_values(doc, f.document_values)
    lines = ["fitted by", "  " + " ".join(shlex.quote(a) for a in command), "logs:"]
    lines += [f"  {e.file.name}: sha256 {e.log.sha256}" for e in f.experiments]
    lines.append("values (95 % intervals):")
    for p in f.parameters:
        low, high = f.ci95[p.key]
        ci = ("not computed" if low is None or high is None else
              f"{p.variable.display(low):.5g} to {p.variable.display(high):.5g}")
        lines.append(f"  {p.key} = {p.variable.display(f.values[p.key]):.6g} "
                     f"{p.variable.unit} ({ci})")
    lines += [f"note: {w}" for w in f.notes] + [f"warning: {w}" for w in f.warnings]
    text = dumps(fitted, "\n".join(lines))
    write_atomic(path, lambda fh: fh.write(text.encode()))


def write_plot(f: Fit, path: str) -> None:
    """One figure: a panel per experiment and signal, measured against fitted, and the
    residuals beneath, in the units engineers read (mm, bar abs)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(dict.fromkeys(n for e in f.experiments for n in e.log.signals))
    rows = len(f.experiments)
    fig, axes = plt.subplots(2 * rows, len(names), figsize=(4.6 * len(names), 4.4 * rows),
                             squeeze=False, gridspec_kw={"height_ratios": [3, 1] * rows})
    for k, e in enumerate(f.experiments):
        for col, name in enumerate(names):
            top, bottom = axes[2 * k][col], axes[2 * k + 1][col]
            if name not in f.curves[k]:
                top.set_axis_off()
                bottom.set_axis_off()
                continue
            t, y, model = f.curves[k][name]
            unit = f.units.get(name, "")
            scale, label, diff = ((1e3, "mm", "mm") if unit == "m" else
                                  (1e-5, "bar abs", "bar") if unit == "Pa" else
                                  (1.0, unit, unit))
            top.plot(t, y * scale, ".", ms=1.5, color="0.55", label="measured")
            top.plot(t, model * scale, "-", lw=1.3, color="C0", label="fitted")
            top.set_title(f"{e.file.name}: {name}", fontsize=9)
            top.set_ylabel(f"{name} [{label}]")
            top.grid(True, alpha=0.3)
            top.legend(fontsize=8)
            bottom.plot(t, (y - model) * scale, ".", ms=1.0, color="C3")
            bottom.axhline(0.0, color="0.3", lw=0.6)
            bottom.set_ylabel(f"residual [{diff}]")
            bottom.set_xlabel("time [s]")
            bottom.grid(True, alpha=0.3)
    fig.tight_layout()
    suffix = Path(path).suffix.lstrip(".").lower() or "png"
    write_atomic(path, lambda fh: fig.savefig(fh, format=suffix, dpi=110))
    plt.close(fig)

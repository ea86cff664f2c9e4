"""``pneumo report``: one self-contained HTML file to hand to a colleague.

The circuit (its components and connections), every parameter in the units
people read, the figures of the run (PNG inside the file), the run's summary
and the table of checks of :mod:`pneumo.sizing.checks`.  ``--pdf`` prints the
same page to PDF with headless Chromium.  The report reads a result and a
validated scenario and never reaches back into the model.
"""

from __future__ import annotations

import base64
import datetime
import html
import io
import shutil
import subprocess
import tempfile
import types
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Union, get_args, get_origin

from pydantic import BaseModel

from pneumo import __version__
from pneumo.errors import InputError
from pneumo.io.output import write_atomic
from pneumo.io.scenario import Scenario
from pneumo.params.quantities import QuantityValidator
from pneumo.results.metric_info import METRICS
from pneumo.sizing.checks import Check, sizing_checks
from pneumo.sizing.notes import run_notes
from pneumo.sizing.thermal import other_model, thermal_model
from pneumo.units import format_quantity

#: display unit of each dimension in the parameter tables
DISPLAY = {"length": "mm", "pressure": "bar", "pressure_difference": "bar", "volume": "cm^3",
           "time": "ms", "conductance": "dm^3/(s bar)", "area": "mm^2", "mass": "kg",
           "force": "N", "velocity": "m/s", "viscous": "N s/m", "stiffness": "N/mm",
           "temperature": "degC", "standard_flow": "l/min", "energy": "J",
           "heat_conductance": "W/K"}

_CSS = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 60em; color: #222; }
h1 { font-size: 1.6em; } h2 { font-size: 1.2em; margin-top: 1.6em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.5em 0; }
td, th { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: left; vertical-align: top; }
th { background: #f3f3f3; }
td.status { font-weight: bold; text-transform: uppercase; }
tr.pass td.status { color: #17692b; background: #e5f5e8; }
tr.warn td.status { color: #8a4b00; background: #fff1d6; }
tr.info td.status { color: #555; }
img { max-width: 100%; } .muted { color: #666; } code { font-size: 0.95em; }
figure.schematic svg { max-width: 100%; height: auto; }
@media print { body { margin: 0; max-width: none; } h2 { break-after: avoid; }
  figure { break-inside: avoid; } }
"""

#: the paper sizes a report prints on, as CSS ``@page`` sizes
PAPER = {"a4": "A4", "letter": "letter"}
#: territories of the locale that print on US letter (ISO 3166; the rest of the world
#: prints A4)
LETTER_TERRITORIES = ("US", "CA", "MX", "PH", "CL", "CO", "VE", "PR")


def default_paper(environ: Mapping[str, str] | None = None) -> str:
    """``letter`` where the locale (``LC_PAPER``, ``LC_ALL``, ``LANG``) is one that
    prints on US letter, ``a4`` elsewhere and when no locale says.

    >>> default_paper({"LANG": "en_US.UTF-8"}), default_paper({"LANG": "de_DE.UTF-8"})
    ('letter', 'a4')
    >>> default_paper({})
    'a4'
    """
    import os

    env = os.environ if environ is None else environ
    for key in ("LC_ALL", "LC_PAPER", "LANG"):
        value = env.get(key, "")
        if value and value not in ("C", "POSIX") and not value.startswith("C."):
            territory = value.split(".")[0].partition("_")[2].upper()
            return "letter" if territory in LETTER_TERRITORIES else "a4"
    return "a4"


def _unwrap(annotation: Any) -> list[Any]:
    """The Annotated metadata of a field's type (inside Optional, too)."""
    if get_origin(annotation) in (Union, types.UnionType):
        for arg in get_args(annotation):
            if arg is not type(None):
                return _unwrap(arg)
    return list(getattr(annotation, "__metadata__", ()))


def _value(model: type[BaseModel], name: str, value: Any) -> str:
    info = model.model_fields.get(name)
    meta = list(info.metadata) + _unwrap(info.annotation) if info is not None else []
    quantity = next((m for m in meta if isinstance(m, QuantityValidator)), None)
    if quantity is not None and isinstance(value, int | float) and not isinstance(value, bool):
        dim = quantity.dimension
        unit = DISPLAY.get(dim)
        if dim == "ratio" or unit is None:
            return f"{value:.6g}"
        text = format_quantity(value, dim, unit, digits=5)
        return text + " abs" if dim == "pressure" else text
    return str(value)


def parameter_rows(params: BaseModel, prefix: str = "") -> list[tuple[str, str]]:
    """``(key, value in display units)`` of every parameter set or defaulted (not None)."""
    rows: list[tuple[str, str]] = []
    model = type(params)
    for name in model.model_fields:
        value = getattr(params, name)
        key = f"{prefix}{name}"
        if value is None or name == "type":
            continue
        if isinstance(value, BaseModel):
            rows += parameter_rows(value, f"{key}.")
        elif isinstance(value, dict):
            for sub, item in value.items():
                if isinstance(item, BaseModel):
                    rows += parameter_rows(item, f"{key}.{sub}.")
                else:
                    rows.append((f"{key}.{sub}", str(item)))
        else:
            rows.append((key, _value(model, name, value)))
    return rows


def _png(fig: Any) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return base64.b64encode(buf.getvalue()).decode("ascii")


def _table(head: Sequence[str], rows: Sequence[Sequence[str]], cls: str = "") -> str:
    out = [f'<table class="{cls}"><tr>' + "".join(f"<th>{html.escape(h)}</th>" for h in head)
           + "</tr>"]
    out += ["<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>" for row in rows]
    return "\n".join(out) + "</table>"


def _checks_table(checks: Sequence[Check]) -> str:
    out = ['<table class="checks"><tr><th>check</th><th>value</th><th>held against</th>'
           "<th>result</th></tr>"]
    for c in checks:
        out.append(f'<tr class="{c.status}" data-check="{c.id}"><td>{html.escape(c.name)}</td>'
                   f"<td>{html.escape(c.value)}</td><td>{html.escape(c.criterion)}</td>"
                   f'<td class="status">{c.status}</td></tr>')
    return "\n".join(out) + "</table>"


def _metrics_rows(metrics: Mapping[str, Any]) -> list[tuple[str, str, str]]:
    rows = []
    for key, info in METRICS.items():
        value = metrics.get(key)
        if value is None:
            continue
        shown = value * info.factor
        rows.append((info.text, key, f"{shown:.4g} {info.unit}".strip()))
    return rows


def render(scenario: Scenario, result: Any, metrics: Mapping[str, Any],
           cycles_per_minute: float, targets: Mapping[str, float] | None = None,
           figures: Mapping[str, Any] | None = None,
           other: Mapping[str, Any] | None = None, paper: str = "a4") -> str:
    """The report as one HTML document (the circuit diagram as SVG, figures embedded as
    PNG), printing on ``paper`` (``a4`` or ``letter``); ``other`` is the metrics of the
    run in the other thermal model (see :func:`sizing_checks`)."""
    from pneumo.schematic import layout, to_svg

    checks = sizing_checks(scenario, metrics, cycles_per_minute, targets, other)
    name = html.escape(scenario.info.name or Path(scenario.source).stem)
    warned = [c for c in checks if c.status == "warn"]
    verdict = (f"{len(warned)} check(s) warn: " + ", ".join(c.name for c in warned)
               if warned else "every check passes")
    parts = [
        "<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
        f"<title>Sizing report: {name}</title><style>{_CSS}"
        f"@page {{ size: {PAPER[paper]}; margin: 15mm; }}</style></head><body>",
        f"<h1>Sizing report: {name}</h1>",
        f"<p>{html.escape(scenario.info.description)}</p>",
        f'<p class="muted">Scenario <code>{html.escape(scenario.source)}</code>; pneumo '
        f"{html.escape(__version__)}; {datetime.date.today().isoformat()}; solver "
        f"{html.escape(str(result.info.get('solver', '')))}, "
        f"{scenario.simulation.t_end:g} s simulated; thermal model: "
        f"{html.escape(thermal_model(scenario)[1])}"
        + (f", compared with a run in the {other_model(thermal_model(scenario)[0])} model"
           if other is not None else "") + ".</p>",
        f'<p id="verdict"><strong>{html.escape(verdict)}.</strong></p>',
        '<h2 id="checks">Checks</h2>', _checks_table(checks),
        f'<p class="muted">Cycle rate for the air figures: {cycles_per_minute:g} cycles per '
        "minute. Theoretical force: gauge supply pressure times piston area; load: external "
        "force plus Coulomb and mechanism friction; equations and sources in pneumo's "
        "docs/physics.md, sections 1.9 and 9.4.</p>",
    ]
    notes = run_notes(scenario, metrics)
    if notes:
        parts.append('<h2 id="notes">Notes on the run</h2><ul>'
                     + "".join(f"<li>{html.escape(n)}</li>" for n in notes) + "</ul>")
    parts.append('<h2 id="circuit">Circuit</h2>')
    parts.append('<figure class="schematic">' + to_svg(layout(scenario), standalone=False)
                 + "<figcaption>The circuit in ISO 1219-1 symbols, valves in their starting "
                 "positions.</figcaption></figure>")
    parts.append(_table(["component", "type"], [(n, c.type_name)
                                                 for n, c in scenario.components.items()]))
    parts.append("<p>Connections (ports joined at one node):</p><ul>" + "".join(
        f"<li><code>{html.escape(' — '.join(group))}</code></li>"
        for group in scenario.connections) + "</ul>")
    parts.append('<h2 id="parameters">Parameters</h2>')
    for n, comp in scenario.components.items():
        rows = parameter_rows(comp.params)
        parts.append(f"<h3>{html.escape(n)} <span class='muted'>({comp.type_name})</span></h3>")
        parts.append(_table(["parameter", "value"], rows) if rows else "<p>none</p>")
    parts.append(f"<p>Ambient: {format_quantity(scenario.ambient.p, 'pressure', 'bar')} abs, "
                 f"{scenario.ambient.T - 273.15:.4g} °C.</p>")
    parts.append('<h2 id="results">Results of the run</h2>')
    parts.append(_table(["figure", "metric", "value"], _metrics_rows(metrics), "metrics"))
    if figures:
        parts.append('<h2 id="figures">Figures</h2>')
        for key, fig in figures.items():
            parts.append(f'<figure><img alt="{html.escape(key)}" src="data:image/png;base64,'
                         f'{_png(fig)}"><figcaption>{html.escape(key)}</figcaption></figure>')
    parts.append("</body></html>")
    return "\n".join(parts)


def chromium() -> str | None:
    """The headless Chromium executable, or None."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        found = shutil.which(name)
        if found:
            return found
    return None


#: what to install when Chromium is missing or cannot print
_CHROMIUM = ("install the Debian package 'chromium' (headless Chromium prints the PDF), or "
             "leave out --pdf")


def pdf_bytes(text: str, folder: str | Path = ".") -> bytes:
    """The HTML ``text`` printed to PDF by headless Chromium (in a temporary folder in
    ``folder``); a Chromium missing or unable to print is an :class:`InputError` naming
    ``--pdf`` and what to install."""
    exe = chromium()
    if exe is None:
        raise InputError("--pdf", None, f"headless Chromium is needed for a PDF: {_CHROMIUM}")
    with tempfile.TemporaryDirectory(dir=folder, prefix=".pneumo-pdf-") as name:
        tmp = Path(name).resolve()
        page = tmp / "report.html"
        page.write_text(text, encoding="utf-8")
        out = tmp / "report.pdf"
        try:
            proc = subprocess.run(
                [exe, "--headless", "--no-sandbox", "--disable-gpu", "--no-pdf-header-footer",
                 f"--user-data-dir={tmp}/profile", f"--print-to-pdf={out}", page.as_uri()],
                capture_output=True, text=True, timeout=120, check=False)
        except subprocess.TimeoutExpired:
            raise InputError("--pdf", None, f"{exe} did not print the PDF within 120 s; "
                             f"{_CHROMIUM}") from None
        except OSError as exc:
            raise InputError("--pdf", None, f"{exe} could not be started ({exc.strerror}); "
                             f"{_CHROMIUM}") from None
        if proc.returncode != 0 or not out.is_file() or out.stat().st_size == 0:
            tail = (proc.stderr.strip().splitlines() or ["no message"])[-1][:200]
            raise InputError("--pdf", None, f"{exe} could not print the PDF (exit code "
                             f"{proc.returncode}: {tail}); {_CHROMIUM}")
        return out.read_bytes()


def write_pdf(html_path: str | Path, pdf_path: str | Path) -> None:
    """Print ``html_path`` to ``pdf_path`` with headless Chromium, atomically."""
    pdf_path = Path(pdf_path)
    folder = pdf_path.parent if str(pdf_path.parent) else Path(".")
    data = pdf_bytes(Path(html_path).read_text(encoding="utf-8"), folder)
    write_atomic(pdf_path, lambda fh: fh.write(data))


def write_report(path: str | Path, text: str) -> None:
    """Write the HTML ``text`` to ``path`` atomically."""
    data = text.encode("utf-8")
    write_atomic(path, lambda fh: fh.write(data))


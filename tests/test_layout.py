"""The plant layout is declared once: the docs, the builder and the kernel follow it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import pneumo
from pneumo.circuit.layout import NODE, PISTON, POPPET, TABLES, layout_markdown

DOC = Path(__file__).resolve().parents[1] / "docs" / "architecture.md"


def test_architecture_page_shows_the_declared_layout() -> None:
    text = DOC.read_text()
    assert layout_markdown() in text, "regenerate the layout section of docs/architecture.md"


def test_every_field_has_a_unit_and_a_meaning() -> None:
    for table in TABLES:
        for field in table.fields:
            assert field.unit and field.doc, (table.name, field.name)


def test_columns_follow_the_declaration() -> None:
    assert NODE.f.p == 0 and NODE.f.T_wall == NODE.n_float - 1
    assert PISTON.i.node_a == 0
    sim = pneumo.load("paper")
    net = sim.network
    assert net.node_f.shape[1] == NODE.n_float
    assert net.cyl_f.shape[1] == PISTON.n_float
    # the regulator's poppet has its own table, with its lift limit by name
    assert net.poppet_names == ("regulator.poppet",)
    # paper's 4 mm seat: the lift limit defaults to the full lift d/4
    assert net.poppet_f[0, POPPET.f.lift_max] == pytest.approx(1e-3)


def test_packing_refuses_a_missing_or_unknown_field() -> None:
    row = np.zeros(PISTON.n_int, dtype=np.int64)
    with pytest.raises(ValueError, match="missing"):
        PISTON.pack_int(row, node_a=0, node_b=1, state=0)
    with pytest.raises(ValueError, match="unknown"):
        PISTON.pack_int(row, node_a=0, node_b=1, state=0, aux=4, kind=0)


def test_state_names_carry_units() -> None:
    net = pneumo.load("S1").network
    units = dict(zip(net.state_names, net.state_units, strict=True))
    assert units["cylinder.x"] == "m"
    assert units["cylinder.A.m"] == "kg"
    assert units["supply.m_delivered"] == "kg"
    assert all(units.values())


def test_the_kernel_builds_with_numpy_and_numba_alone(pneumo_env: dict[str, str]) -> None:
    """pip's build environment has setuptools, numpy and numba only (pyproject.toml): the
    ahead-of-time build must import the kernel, its layout and the solvers without
    pydantic, scipy or pandas."""
    import subprocess
    import sys

    code = ("import sys\n"
            "for m in ('pydantic', 'scipy', 'pandas', 'matplotlib'): sys.modules[m] = None\n"
            "import pneumo.solvers.aot, pneumo.solvers.fast, pneumo.solvers.kernel\n"
            "from pneumo.solvers.fast import kernel_digest\n"
            "print(kernel_digest()[:8])\n")
    proc = subprocess.run([sys.executable, "-c", code], env=pneumo_env, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr

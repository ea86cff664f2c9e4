"""The layers of docs/architecture.md are import-linter's contract in pyproject.toml: every
part of the package takes its place in it, and the page names it as its check."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "pneumo"


def _layers() -> list[list[str]]:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    assert config["root_package"] == "pneumo"
    [contract] = [c for c in config["contracts"] if c["type"] == "layers"]
    return [[m.strip() for m in re.split(r"[|:]", layer)] for layer in contract["layers"]]


def test_every_part_of_the_package_is_in_one_layer() -> None:
    """A new module or subpackage takes its place in the contract (else its imports go
    unchecked)."""
    parts = {f"pneumo.{p.stem}" for p in PACKAGE.glob("*.py")
             if p.stem not in ("__init__", "__main__")}
    parts |= {f"pneumo.{p.name}" for p in PACKAGE.iterdir()
              if p.is_dir() and any(p.glob("*.py"))}
    listed = [m for layer in _layers() for m in layer]
    assert len(listed) == len(set(listed))
    assert sorted(parts - set(listed)) == []
    assert sorted(set(listed) - parts) == []


def test_the_architecture_page_names_the_contract_as_its_check() -> None:
    page = (ROOT / "docs" / "architecture.md").read_text()
    assert "import-linter" in page and "lint-imports" in page
    assert "`layers` contract" in page
    ci = (ROOT / ".ci" / "run").read_text()
    assert ci.index("lint-imports") < ci.index("python -m pytest")
    assert "ruff check src tests" in ci and "mypy" in ci


def test_every_compiled_entry_is_in_the_registry() -> None:
    """The ahead-of-time build compiles the registry's entries, and the callers find them
    there by name: every name a caller compiles is one, with the same function."""
    from pneumo.kernel_entries import ENTRIES

    called = {}
    for path in PACKAGE.rglob("*.py"):
        for name, function in re.findall(r'compiled\("(\w+)", ([\w.]+)', path.read_text()):
            called[name] = function.rsplit(".", 1)[-1]
    assert called and set(called) == set(ENTRIES)
    assert all(ENTRIES[name].function.__name__ == f for name, f in called.items())
    assert "pneumo.control" not in (PACKAGE / "solvers" / "fast.py").read_text()

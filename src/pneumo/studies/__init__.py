"""Design studies: sweeps over a design space, sensitivity indices and optimisation.

The modules each do one job:

* :mod:`~pneumo.studies.space` reads ``--vary`` options and builds designs
  (full grid, Latin hypercube, random);
* :mod:`~pneumo.studies.runner` runs designs on a per-worker cached scenario,
  turning every failure into an error row;
* :mod:`~pneumo.studies.executors` maps the runs over one process, local
  processes, a Dask cluster or any map-like callable;
* :mod:`~pneumo.studies.store` journals finished rows and writes the table;
* :mod:`~pneumo.studies.sweep` ties them together (:func:`sweep`);
* :mod:`~pneumo.studies.progress`, :mod:`~pneumo.studies.plotting`,
  :mod:`~pneumo.studies.sensitivity`, :mod:`~pneumo.studies.optimize`.

Nothing here is imported by ``import pneumo``; ``pneumo.sweep`` loads it on
first use.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__all__ = ["sweep"]

if TYPE_CHECKING:
    from pneumo.studies.sweep import sweep


def __getattr__(name: str) -> Any:
    if name == "sweep":
        from pneumo.studies.sweep import sweep

        return sweep
    raise AttributeError(f"module 'pneumo.studies' has no attribute {name!r}")

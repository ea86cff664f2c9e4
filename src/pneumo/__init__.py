"""pneumo: model, simulate and control pneumatic drives.

The top-level names are loaded lazily so that ``import pneumo`` stays fast;
numerical libraries are imported only when a simulation is built.

>>> import pneumo
>>> sorted(pneumo.presets())[:3]
['S1', 'S2', 'S3']
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

__all__ = ["Result", "Simulation", "__version__", "load", "load_preset", "presets", "sweep"]

if TYPE_CHECKING:
    from pneumo.results.result import Result
    from pneumo.simulation import Simulation, load, load_preset, presets
    from pneumo.studies.sweep import sweep


def __getattr__(name: str) -> Any:
    if name in ("Simulation", "load", "load_preset", "presets"):
        from pneumo import simulation

        return getattr(simulation, name)
    if name == "sweep":
        from pneumo.studies.sweep import sweep

        return sweep
    if name == "Result":
        from pneumo.results.result import Result

        return Result
    raise AttributeError(f"module 'pneumo' has no attribute {name!r}")

"""The scenarios the web page offers: the built-in ones and every scenario file in given folders.

Each gets an id that the page sends back (``paper``, ``seed/paper_buffer``);
the server only ever opens files listed here, so a request cannot name an
arbitrary path.  A file that is not a valid scenario (a study file, say) is
left out, and so is one whose controller file lies outside the folder it was
found in (see :mod:`pneumo.teaching.admission`): the server runs no code but
its own and that of the folders it was given.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from pneumo.errors import InputError


@dataclass(frozen=True)
class Entry:
    """One scenario of the page.

    Attributes
    ----------
    id : str
        What the page sends: a preset name or ``folder/relative/path`` without ``.toml``.
    group : str
        ``built-in`` or the folder it was found in.
    path : Path
        The scenario file.
    description : str
        Its ``[scenario] description``.
    controller : str or None
        The ``control.controller`` its file writes when that names a controller file
        of its own (inside the folder it was found in): the one controller besides
        the built-ins that a request for this scenario may choose.
    """

    id: str
    group: str
    path: Path
    description: str
    controller: str | None = None


def _describe(path: Path, root: Path) -> tuple[str, str | None] | None:
    """The description of a valid scenario file and the controller file of its own it
    names; None when it is not one, or when that file lies outside ``root``."""
    from pneumo.io.scenario import load_scenario, read_with_base
    from pneumo.teaching.admission import own_controller

    try:
        offered, own = own_controller(read_with_base(path), path, [root])
        if not offered:  # checked before the scenario is loaded: loading imports the file
            return None
        scenario = load_scenario(path)
    except InputError:
        return None
    if not any(c.type_name.startswith("cylinder") for c in scenario.components.values()):
        return None
    return scenario.info.description, own


def _digest(path: Path) -> bytes:
    """The SHA-256 of a file's bytes (empty for a file that cannot be read)."""
    import hashlib

    try:
        return hashlib.sha256(path.read_bytes()).digest()
    except OSError:
        return b""


def catalogue(folders: Iterable[str | Path] = ()) -> dict[str, Entry]:
    """Built-in scenarios first, then the scenario files found (recursively) in ``folders``.

    Only scenarios with a cylinder are listed: the page animates one.  A file that is
    a built-in scenario (a link to it, as in examples/reference, or a copy of it) is
    listed once, as the built-in one: files are told apart by their bytes, not their
    paths, since an installed package's presets live elsewhere than the links of a
    source tree's examples point to.

    Examples
    --------
    >>> entries = catalogue()
    >>> entries["paper"].group
    'built-in'
    """
    from pneumo.simulation import preset_path, presets

    out: dict[str, Entry] = {}
    builtin: set[Path] = set()
    contents: set[bytes] = set()
    for name in presets():
        path = preset_path(name)
        builtin.add(path.resolve())
        contents.add(_digest(path))
        described = _describe(path, path.parent)
        if described is not None:
            out[name] = Entry(name, "built-in", path, *described)
    for folder in folders:
        root = Path(folder)
        if not root.is_dir():
            raise InputError("--examples", str(folder), "a folder of scenario files")
        for path in sorted(root.rglob("*.toml")):
            if path.resolve() in builtin or _digest(path) in contents:
                continue  # a link to a built-in scenario (examples/reference/S1.toml)
            rel = path.relative_to(root).with_suffix("").as_posix()
            key = f"{root.name}/{rel}"
            described = _describe(path, root)
            if described is not None and key not in out:
                out[key] = Entry(key, f"{root.name}/{Path(rel).parent.as_posix()}".rstrip("/."),
                                 path, *described)
    return out

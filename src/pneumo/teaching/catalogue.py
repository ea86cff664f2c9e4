"""The scenarios the web page offers: the built-in ones and every scenario file in given folders.

Each gets an id that the page sends back (``paper``, ``seed/paper_buffer``);
the server only ever opens files listed here, so a request cannot name an
arbitrary path.  A file that is not a valid scenario (a study file, say) is
left out.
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
    """

    id: str
    group: str
    path: Path
    description: str


def _describe(path: Path) -> str | None:
    """The description of a valid scenario file, or None when it is not one."""
    from pneumo.io.scenario import load_scenario

    try:
        scenario = load_scenario(path)
    except InputError:
        return None
    if not any(c.type_name.startswith("cylinder") for c in scenario.components.values()):
        return None
    return scenario.info.description


def catalogue(folders: Iterable[str | Path] = ()) -> dict[str, Entry]:
    """Built-in scenarios first, then the scenario files found (recursively) in ``folders``.

    Only scenarios with a cylinder are listed: the page animates one.  A file that is
    a built-in scenario (a link to it, as in examples/reference) is listed once, as
    the built-in one.

    Examples
    --------
    >>> entries = catalogue()
    >>> entries["paper"].group
    'built-in'
    """
    from pneumo.simulation import preset_path, presets

    out: dict[str, Entry] = {}
    builtin: set[Path] = set()
    builtin_texts: set[bytes] = set()
    for name in presets():
        path = preset_path(name)
        builtin.add(path.resolve())
        builtin_texts.add(path.read_bytes())
        text = _describe(path)
        if text is not None:
            out[name] = Entry(name, "built-in", path, text)
    for folder in folders:
        root = Path(folder)
        if not root.is_dir():
            raise InputError("--examples", str(folder), "a folder of scenario files")
        for path in sorted(root.rglob("*.toml")):
            if path.resolve() in builtin or (path.is_symlink()
                                             and path.read_bytes() in builtin_texts):
                # a link to a built-in scenario (examples/reference/S1.toml), also when
                # it links to a checkout's copy and pneumo is installed elsewhere
                continue
            rel = path.relative_to(root).with_suffix("").as_posix()
            key = f"{root.name}/{rel}"
            text = _describe(path)
            if text is not None and key not in out:
                out[key] = Entry(key, f"{root.name}/{Path(rel).parent.as_posix()}".rstrip("/."),
                                 path, text)
    return out

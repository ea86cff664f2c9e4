"""Output paths: checked before a run starts, and never a special file clobbered.

Every command that writes a file checks its paths with :func:`check_output`
before any work begins, so a run is never wasted on an output that cannot be
written, and no output of a command is written when another of its outputs is
bad.  What a path names decides how it is written (:func:`output_kind`):

``-``
    standard output, where the option allows it (as ``cat``, ``curl -o -``);
a regular file, or nothing yet
    a temporary file beside it, renamed into place (atomic: a reader never
    sees half a file, a failed write leaves the old file);
a symbolic link
    followed: the file it points to is replaced, the link stays (as
    ``sed -i --follow-symlinks``);
a character device or a FIFO (``/dev/null``, ``/dev/stdout``, a named pipe)
    written through, never renamed over: ``--metrics-json /dev/null`` leaves
    ``/dev/null`` a device;
a folder, a socket or a block device
    refused in one line.

A name too long for the file system (with the temporary file's additions:
:data:`TEMPORARY_EXTRA` bytes), or a path the system refuses to look at, is
refused in one line too.  Outputs that are folders (``export-controller -o``,
``soft-plc -o``, ``run --plot DIR``) are checked by :func:`check_output_folder`.

The temporary files are named ``.NAME.PID.XXXXXXXX.tmp``; one whose process
no longer runs (the run was killed) is removed by the next write of ``NAME``.
"""

from __future__ import annotations

import contextlib
import os
import re
import stat
import tempfile
from collections.abc import Sequence
from pathlib import Path

from pneumo.errors import InputError

STDOUT = "-"

#: how a path is written: see the module's docstring
REGULAR, THROUGH, STREAM = "regular", "through", "stdout"


def output_kind(path: str | Path) -> str:
    """``"stdout"`` for ``-``, ``"through"`` for a device or FIFO, else ``"regular"``.

    >>> output_kind("-"), output_kind("/dev/null"), output_kind("no/such/file.csv")
    ('stdout', 'through', 'regular')
    """
    if str(path) == STDOUT:
        return STREAM
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return REGULAR
    if stat.S_ISCHR(mode) or stat.S_ISFIFO(mode):
        return THROUGH
    return REGULAR


def final_path(path: str | Path) -> Path:
    """The file an atomic write replaces: ``path``, or the file a symbolic link points to."""
    p = Path(path)
    if p.is_symlink():
        return Path(os.path.realpath(p))
    return p


#: bytes a temporary file's name adds to its output's: ``.``, ``.PID.`` (at most 7 digits
#: on Linux), 8 random characters and ``.tmp``
TEMPORARY_EXTRA = 1 + 9 + 8 + 4


def _name_max(folder: Path) -> int:
    """The longest file name [bytes] the file system of ``folder`` (or the nearest existing
    folder above it) takes; 255 where it does not say."""
    for above in (folder, *folder.parents):
        try:
            return int(os.pathconf(above, "PC_NAME_MAX"))
        except (OSError, ValueError):
            continue
    return 255


def check_name_length(option: str, text: str, extra: int = TEMPORARY_EXTRA) -> None:
    """Refuse a path whose file name, with ``extra`` bytes more (the temporary file beside
    it, a journal's suffix), or any of whose folders' names, is too long to create.

    >>> check_name_length("-o", "a" * 300 + ".csv")
    Traceback (most recent call last):
    ...
    pneumo.errors.InputError: -o = 'aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa...': \
a name of at most 233 bytes (this one has 304; the file system takes 255, and the \
temporary file written beside it needs 22 more)
    """
    p = Path(text)
    limit = _name_max(p.parent if str(p.parent) else Path("."))
    shown = text if len(text) <= 60 else text[:40] + "..."
    for part in p.parts[:-1]:
        if len(os.fsencode(part)) > limit:
            raise InputError(option, shown, f"folder names of at most {limit} bytes (one of "
                             f"this path has {len(os.fsencode(part))})")
    name = len(os.fsencode(p.name))
    if name + extra > limit:
        beside = f", and the temporary file written beside it needs {extra} more" \
            if extra else ""
        raise InputError(option, shown, f"a name of at most {limit - extra} bytes (this "
                         f"one has {name}; the file system takes {limit}{beside})")
    if len(os.fsencode(text)) >= 4096:
        raise InputError(option, shown, "a path of fewer than 4096 bytes")


def check_output(option: str, path: str | Path | None, suffixes: Sequence[str] = (),
                 stdout: bool = True, extra: int = TEMPORARY_EXTRA) -> None:
    """Refuse, before any work, an output path that cannot be written.

    Parameters
    ----------
    option : str
        The option that names the path (``--csv``), for the message.
    path : str or Path or None
        The path given (None: the option was not given).
    suffixes : sequence of str
        File name endings allowed (without the dot); empty for any.
    stdout : bool
        Whether ``-`` (standard output) is allowed.
    extra : int
        Bytes the longest name written beside the output adds to its name
        (:data:`TEMPORARY_EXTRA`; a sweep's journal adds more).
    """
    if path is None:
        return
    text = str(path)
    if text == STDOUT:
        if not stdout:
            raise InputError(option, text, "a file name; this option cannot write to "
                             "standard output")
        return
    if not text:
        raise InputError(option, text, "a file name")
    if "\0" in text:
        raise InputError(option, text, "a path without NUL characters")
    try:
        _check_file(option, text, suffixes, extra)
    except OSError as exc:  # a path the system will not look at (a loop of links, ...)
        raise InputError(option, text, f"a path this system can write ({exc.strerror})"
                         ) from None


def _check_file(option: str, text: str, suffixes: Sequence[str], extra: int) -> None:
    if output_kind(text) == THROUGH:
        if not os.access(text, os.W_OK):
            raise InputError(option, text, "a device or pipe this user may write")
        return
    check_name_length(option, text, extra)
    p = Path(text)
    if p.is_symlink() and not p.exists():
        raise InputError(option, text, f"a symbolic link to '{os.readlink(p)}', which does "
                         "not exist")
    target = final_path(p)
    if target.is_dir():
        raise InputError(option, text, "a folder; give a file name in it")
    if target.exists() and not target.is_file():
        raise InputError(option, text, "a regular file, a device or a pipe (this is a socket "
                         "or a block device)")
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(option, text, f"the folder '{parent}' does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(option, text, f"the folder '{parent}' is not writable")
    if target.exists() and not os.access(target, os.W_OK):
        raise InputError(option, text, "a file this user may write (it is read-only)")
    _probe(option, text, parent, target.name)
    if suffixes and target.suffix.lstrip(".").lower() not in suffixes and \
            p.suffix.lstrip(".").lower() not in suffixes:
        raise InputError(option, text, "a file name ending in " + ", ".join(
            f".{s}" for s in suffixes))
    check_name_length(option, str(target), extra)


def _probe(option: str, text: str, folder: Path, name: str, folder_itself: bool = False
           ) -> None:
    """Create and remove a temporary file (or folder) in ``folder``: the permission bits
    do not tell everything (root may write anywhere by them, yet not into /proc; a file
    system may be mounted read-only)."""
    try:
        if folder_itself:
            os.rmdir(tempfile.mkdtemp(prefix=temporary_prefix(name), suffix=".tmp",
                                      dir=folder))
        else:
            fd, tmp = tempfile.mkstemp(prefix=temporary_prefix(name), suffix=".tmp",
                                       dir=folder)
            os.close(fd)
            os.unlink(tmp)
    except OSError as exc:
        what = "a folder in a writable one" if folder_itself else "a file in a writable folder"
        raise InputError(option, text, f"{what}: nothing can be created in '{folder}' "
                         f"({exc.strerror})") from None


def check_output_folder(option: str, path: str | Path) -> Path:
    """Refuse, before any work, a folder output that cannot be made or written; return it.

    The folder may exist (it must be a folder this user may write) or not (its
    parent must exist and be writable, and the name fit); ``-`` is refused, since a
    folder cannot be standard output, and so are a file, a dangling symbolic link
    and a name too long.  Files written into it get names of their own (short ones).
    """
    text = str(path)
    if text == STDOUT:
        raise InputError(option, text, "a folder name; files are written into it, so it "
                         "cannot be standard output")
    if not text or "\0" in text:
        raise InputError(option, text, "a folder name")
    try:
        return _check_folder(option, text)
    except OSError as exc:
        raise InputError(option, text, f"a folder this system can write ({exc.strerror})"
                         ) from None


def _check_folder(option: str, text: str) -> Path:
    # a folder's files are written through temporary files of names up to ~40 bytes
    check_name_length(option, text, extra=0)
    p = Path(text)
    if p.is_symlink() and not p.exists():
        raise InputError(option, text, f"a symbolic link to '{os.readlink(p)}', which does "
                         "not exist")
    if p.exists():
        if not p.is_dir():
            raise InputError(option, text, "a folder (this is a file)")
        if not os.access(p, os.W_OK | os.X_OK):
            raise InputError(option, text, "a folder this user may write")
        _probe(option, text, p, "probe")
        return p
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        state = "is not a folder" if parent.exists() else "does not exist"
        raise InputError(option, text, f"a folder in an existing one ('{parent}' {state})")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(option, text, f"a folder in a writable one ('{parent}' is not "
                         "writable)")
    _probe(option, text, parent, p.name, folder_itself=True)
    return p


def check_outputs(outputs: Sequence[tuple[str, str | None]]) -> None:
    """At most one of the ``(option, path)`` pairs may write to standard output."""
    to_stdout = [option for option, path in outputs if path == STDOUT]
    if len(to_stdout) > 1:
        raise InputError(to_stdout[1], STDOUT, f"a file name: {to_stdout[0]} already writes "
                         "to standard output")


def temporary_prefix(name: str) -> str:
    """Start of the temporary files of this process for the output file ``name``."""
    return f".{name}.{os.getpid()}."


_TEMPORARY = re.compile(r"^\.(?P<name>.+)\.(?P<pid>\d+)\.[A-Za-z0-9_]+\.tmp$")


def _running(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # another user's process
    return True


def remove_stale(target: Path) -> list[Path]:
    """Remove the temporary files of ``target`` left by processes that no longer run.

    Returns the files removed.  A temporary file of a process still running
    (another pneumo writing the same output) is left alone.
    """
    folder = target.parent if str(target.parent) else Path(".")
    removed: list[Path] = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for entry in entries:
        match = _TEMPORARY.match(entry.name)
        if match is None or match["name"] != target.name or _running(int(match["pid"])):
            continue
        with contextlib.suppress(OSError):
            if entry.is_file(follow_symlinks=False):
                os.unlink(entry.path)
                removed.append(Path(entry.path))
    return removed

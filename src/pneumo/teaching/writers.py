"""Writing an animation: GIF with pillow, MP4 with Debian's ``ffmpeg``; both atomically.

A failed or interrupted write never leaves a partial file: frames go to a
temporary file beside the target, which is moved into place at the end.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import tempfile
import time
from collections.abc import Iterable
from pathlib import Path

import numpy as np

from pneumo.errors import InputError
from pneumo.io.output import write_atomic
from pneumo.io.paths import check_output, final_path, remove_stale, temporary_prefix

FORMATS = ("gif", "mp4")


def check_target(path: str | Path) -> str:
    """The format (``gif`` or ``mp4``) of an output path; bad suffix or folder -> InputError."""
    p = Path(path)
    fmt = p.suffix.lstrip(".").lower()
    if fmt not in FORMATS:
        raise InputError("-o", str(path), "a file name ending in .gif or .mp4")
    check_output("-o", str(p), stdout=False)
    if fmt == "mp4" and shutil.which("ffmpeg") is None:
        raise InputError("-o", str(path), "MP4 needs ffmpeg, which is not installed (Debian "
                         "package 'ffmpeg': apt-get install ffmpeg); or write a .gif")
    return fmt


def write_gif(frames: Iterable[np.ndarray], path: str | Path, fps: float) -> int:
    """Write RGB ``frames`` as a looping GIF at ``fps`` [1/s]; returns the frame count."""
    from PIL import Image

    images = [Image.fromarray(f).quantize(colors=256, method=Image.Quantize.FASTOCTREE)
              for f in frames]
    if not images:
        raise ValueError("no frames")
    duration = max(20, round(1000.0 / fps))

    def write(fh: object) -> None:
        # every frame whole (disposal 2: each replaces the last), none stored as the
        # offset rectangle of its change, which some viewers and editors show broken
        images[0].save(fh, format="GIF", save_all=True, append_images=images[1:],  # type: ignore[arg-type]
                       duration=duration, loop=0, optimize=False, disposal=2)

    write_atomic(path, write)
    return len(images)


def write_mp4(frames: Iterable[np.ndarray], path: str | Path, fps: float) -> int:
    """Pipe RGB ``frames`` to ``ffmpeg`` (H.264, yuv420p) into an MP4; returns the frame count."""
    exe = shutil.which("ffmpeg")
    if exe is None:
        raise InputError("-o", str(path), "MP4 needs ffmpeg (Debian package 'ffmpeg')")
    path = final_path(path)
    directory = path.parent if str(path.parent) else Path(".")
    remove_stale(path)
    fd, tmp = tempfile.mkstemp(prefix=temporary_prefix(path.name), suffix=".tmp",
                               dir=directory)
    os.close(fd)
    count = 0
    proc: subprocess.Popen[bytes] | None = None
    try:
        for frame in frames:
            if proc is None:
                h, w = frame.shape[:2]
                proc = subprocess.Popen(
                    [exe, "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24",
                     "-s", f"{w}x{h}", "-r", f"{fps:g}", "-i", "-", "-an", "-c:v", "libx264",
                     "-pix_fmt", "yuv420p", "-movflags", "+faststart", "-f", "mp4", tmp],
                    stdin=subprocess.PIPE, stderr=subprocess.PIPE)
            assert proc.stdin is not None
            proc.stdin.write(np.ascontiguousarray(frame, dtype=np.uint8).tobytes())
            count += 1
        if proc is None:
            raise ValueError("no frames")
        assert proc.stdin is not None
        proc.stdin.close()
        err = proc.stderr.read().decode(errors="replace") if proc.stderr else ""
        if proc.wait() != 0:
            raise RuntimeError(f"ffmpeg failed: {err.strip()}")
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if proc is not None and proc.poll() is None:
            proc.kill()
            proc.wait()
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return count


def animate(source: str, out: str | Path, overrides: Iterable[str] = (),
            speed: float | None = None, fps: float = 20.0,
            p_range: tuple[float, float] | None = None) -> dict[str, float]:
    """Run a scenario and write its animation to ``out`` (.gif or .mp4); ``p_range``
    [Pa abs] is the colour scale (default: the scenario's, see
    :func:`pneumo.schematic.live.pressure_range`).  Without a ``speed`` the clip plays
    in slow motion, the shortest stroke over 2 s of video
    (:func:`pneumo.teaching.animation.slow_motion`).

    Returns the frame count, the playback speed, the simulation time and the render
    time [s].
    """
    from pneumo.circuit import network as nw
    from pneumo.simulation import load
    from pneumo.teaching.animation import CutAway, frame_times, slow_motion, stroke_durations
    from pneumo.teaching.data import teaching_data

    fmt = check_target(out)
    sim = load(source, overrides)
    t_end = sim.scenario.simulation.t_end
    frame_times(t_end, fps, speed if speed is not None else 1.0)  # bad options: before the run
    started = time.perf_counter()
    result = sim.run()
    ran = time.perf_counter() - started
    if speed is None:
        net = sim.network
        durations: list[float] = []
        for c, name in enumerate(net.cyl_names):
            durations += stroke_durations(result.t, result[f"{name}.x"], result[f"{name}.v"],
                                          float(net.cyl_f[c, nw.CF_STROKE]))
        speed = slow_motion(durations, t_end, fps)
    times = frame_times(t_end, fps, speed)
    view = CutAway(teaching_data(sim, result, p_range))
    started = time.perf_counter()
    writer = write_gif if fmt == "gif" else write_mp4
    count = writer(view.frames(times), out, fps)
    return {"frames": count, "speed": speed, "run_s": ran,
            "render_s": time.perf_counter() - started}

"""The teaching page and the animation as a teacher meets them: one entry per scenario,
the circuit at rest before any run, a slow motion that shows every stroke, GIF frames
stored whole."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

import pneumo
from pneumo.teaching.animation import slow_motion, stroke_durations
from pneumo.teaching.catalogue import catalogue
from pneumo.teaching.jobs import Limits, preview
from pneumo.teaching.writers import write_gif

ROOT = Path(__file__).resolve().parents[1]


def test_a_copy_of_a_built_in_scenario_is_listed_once(tmp_path: Path) -> None:
    from pneumo.simulation import preset_path

    folder = tmp_path / "examples"
    folder.mkdir()
    # a copy, not a link: an installed package's presets are not where a source tree's
    # links point, so paths cannot tell them apart
    shutil.copy(preset_path("S1"), folder / "S1.toml")
    changed = folder / "S1_heavy.toml"
    changed.write_text(preset_path("S1").read_text().replace('mass = "5 kg"', 'mass = "9 kg"'))
    entries = catalogue([folder])
    assert "examples/S1" not in entries and "S1" in entries
    assert "examples/S1_heavy" in entries
    # the repository's own examples: every built-in scenario once
    ids = list(catalogue([ROOT / "examples"]))
    assert len(ids) == len(set(ids))
    assert not any(i.startswith("examples/reference/S") for i in ids)


def test_the_default_slow_motion_shows_each_stroke_over_two_seconds() -> None:
    sim = pneumo.load("S1")
    r = sim.run()
    (duration,) = stroke_durations(r.t, r["cylinder.x"], r["cylinder.v"], 0.4)
    # the stroke, from the piston's start to the end stop, as the metrics time it
    m = r.metrics()
    assert duration == pytest.approx(m["t_stroke_end"] - m["t_move"], abs=2e-3)
    speed = slow_motion([duration], 1.0, 20.0)
    assert duration / speed == pytest.approx(2.0)
    assert duration / speed * 20.0 >= 2.0 * 20.0  # at least 40 frames of the stroke
    # a long slow stroke plays in real time; a clip never exceeds its frame cap
    assert slow_motion([5.0], 6.0, 20.0) == 1.0
    assert slow_motion([1e-4], 100.0, 20.0) == pytest.approx(100.0 * 20.0 / 5000)


def test_gif_frames_are_stored_whole(tmp_path: Path) -> None:
    from PIL import Image

    frames = [np.zeros((40, 60, 3), np.uint8) for _ in range(3)]
    frames[1][5:10, 5:10] = 255
    frames[2][20:30, 30:40] = 128
    path = tmp_path / "clip.gif"
    assert write_gif(frames, path, 10.0) == 3
    with Image.open(path) as im:
        extents = []
        for k in range(im.n_frames):
            im.seek(k)
            extents.append(im.dispose_extent)
            assert im.disposal_method == 2
    assert extents == [(0, 0, 60, 40)] * 3


def test_the_preview_is_the_plant_at_rest_without_a_run() -> None:
    import json

    out = preview("paper", [], Limits())
    assert out["ok"]
    body = json.loads(out["body"])
    assert body["preview"] and body["samples"] == 1 and body["metrics"] == {}
    data = body["data"]
    assert data["t"] == [0.0] and data["x"] == [0.0]
    assert data["geometry"]["bore"] == pytest.approx(0.08)
    assert "<svg" in data["schematic"]["svg"]
    bad = preview("paper", ["components.cylinder.bore=-5 mm"], Limits())
    assert not bad["ok"] and bad["status"] == 400

"""``pneumo animate``: the cut-away GIF and MP4, their frame counts, colours and bad input."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from PIL import Image, ImageSequence

import pneumo
from pneumo.cli import main
from pneumo.teaching.animation import CutAway, frame_times
from pneumo.teaching.data import teaching_data

SHORT = ["--set", "simulation.t_end=0.5 s"]


@pytest.fixture(scope="module")
def paper_view() -> CutAway:
    sim = pneumo.load("paper")
    return CutAway(teaching_data(sim, sim.run()))


def _gif_frames(path: Path) -> list[np.ndarray]:
    with Image.open(path) as im:
        return [np.asarray(f.convert("RGB")) for f in ImageSequence.Iterator(im)]


def test_gif_has_duration_times_fps_over_speed_frames_that_differ(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "paper.gif"
    code = main(["animate", "paper", "-o", str(out), "--fps", "8", "--speed", "0.5", *SHORT])
    assert code == 0
    assert "wrote" in capsys.readouterr().out
    frames = _gif_frames(out)
    assert abs(len(frames) - 0.5 * 8 / 0.5) <= 1
    assert not np.array_equal(frames[0], frames[len(frames) // 2])
    assert not np.array_equal(frames[len(frames) // 2], frames[-1])
    with Image.open(out) as im:
        assert im.info["duration"] == pytest.approx(1000 / 8, abs=10)
    assert [p.name for p in tmp_path.iterdir()] == ["paper.gif"]  # no temporary left


def test_chamber_colour_follows_its_pressure(paper_view: CutAway) -> None:
    d = paper_view.data
    row, col = paper_view.pixel_of(*paper_view.chamber_point("B"))
    colours = {}
    for t in (0.0, 1.8):  # chamber B at the ambient pressure, then at the supply pressure
        image = paper_view.render(t)
        pb = float(np.interp(t, d.t, d.pB)) / 1e5
        expected = np.array(paper_view.cmap(paper_view.norm(pb))[:3]) * 255
        colours[t] = image[row, col].astype(float)
        assert np.abs(colours[t] - expected).max() < 6, (t, colours[t], expected)
    assert np.abs(colours[0.0] - colours[1.8]).max() > 60


def test_frames_move_the_piston_and_the_cursor(paper_view: CutAway, tmp_path: Path) -> None:
    a, b = paper_view.render(0.05), paper_view.render(0.25)
    assert not np.array_equal(a, b)
    assert paper_view.piston.get_x() == pytest.approx(
        float(np.interp(0.25, paper_view.data.t, paper_view.data.x)) * 1e3)
    assert paper_view.cursors[0].get_xdata()[0] == pytest.approx(0.25)
    # the frame shown in docs/teaching.md (rewritten with PNEUMO_UPDATE_SCREENSHOTS=1)
    update = os.environ.get("PNEUMO_UPDATE_SCREENSHOTS") == "1"
    folder = Path(__file__).resolve().parents[1] / "docs" / "img" if update else tmp_path
    Image.fromarray(paper_view.render(0.2)).save(folder / "animation_frame.png")


def test_frame_times_cover_the_run() -> None:
    times = frame_times(2.0, 20, 0.1)
    assert times.size == 400
    assert times[0] == 0.0 and times[-1] == 2.0


def test_mp4_through_ffmpeg(tmp_path: Path) -> None:
    if shutil.which("ffmpeg") is None:
        pytest.skip("MP4 needs ffmpeg: install the Debian package 'ffmpeg' (.ci/run does)")
    out = tmp_path / "paper.mp4"
    assert main(["animate", "paper", "-o", str(out), "--fps", "10", "--speed", "1", "-q",
                 *SHORT]) == 0
    assert out.read_bytes()[4:8] == b"ftyp"
    if shutil.which("ffprobe"):
        probe = subprocess.run(
            ["ffprobe", "-v", "error", "-count_frames", "-select_streams", "v:0",
             "-show_entries", "stream=nb_read_frames,width,height", "-of", "csv=p=0",
             str(out)], capture_output=True, text=True, check=True)
        width, height, frames = (int(v) for v in probe.stdout.strip().split(","))
        assert abs(frames - 0.5 * 10) <= 1
        assert width % 2 == 0 and height % 2 == 0


@pytest.mark.parametrize(("args", "words"), [
    (["-o", "x.avi"], ".gif or .mp4"),
    (["-o", "x.gif", "--speed", "0"], "speed"),
    (["-o", "x.gif", "--speed", "fast"], "speed"),
    (["-o", "x.gif", "--fps", "-3"], "frame rate"),
    (["-o", "x.gif", "--fps", "10", "--speed", "0.0001"], "frames"),
    (["-o", "missing/x.gif"], "does not exist"),
])
def test_bad_input_is_one_line_and_exit_2(args: list[str], words: str, tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str],
                                          monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as info:
        raise SystemExit(main(["animate", "paper", *args]))
    assert info.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and words in err
    assert list(tmp_path.iterdir()) == []


def test_mp4_without_ffmpeg_says_which_package(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str],
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("pneumo.teaching.writers.shutil.which", lambda name: None)
    assert main(["animate", "paper", "-o", str(tmp_path / "x.mp4")]) == 2
    assert "'ffmpeg'" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_a_scenario_without_a_cylinder_is_refused(capsys: pytest.CaptureFixture[str],
                                                  tmp_path: Path) -> None:
    example = Path(__file__).resolve().parents[1] / "examples" / "basics" / "tank_blowdown.toml"
    assert main(["animate", str(example), "-o", str(tmp_path / "x.gif")]) == 2
    assert "no cylinder" in capsys.readouterr().err

"""The diagram as a designer reads it: cushions, silencers, the file's own units, a scale,
titles, hops where lines cross, no flow markers on a static drawing; the report holds it."""

from __future__ import annotations

import itertools
import re
from pathlib import Path

import pytest

import pneumo
from pneumo.cli import main
from pneumo.schematic import diagram_of, to_svg
from pneumo.sizing.report import default_paper

ROOT = Path(__file__).resolve().parents[1]
CUSHIONED = str(ROOT / "examples" / "components" / "cushioned.toml")
BLOWDOWN = str(ROOT / "examples" / "basics" / "tank_blowdown.toml")


def component(svg: str, name: str) -> str:
    """The SVG text of one component's group."""
    start = svg.index(f'data-name="{name}"')
    return svg[start:svg.index('<g class="component"', start + 1)
               if '<g class="component"' in svg[start + 1:] else len(svg)]


def test_every_component_has_a_title_naming_it_and_its_features() -> None:
    svg = to_svg(diagram_of(CUSHIONED))
    d = diagram_of(CUSHIONED)
    titles = re.findall(r'<g class="component"[^>]*>\s*<title>([^<]*)</title>', svg)
    assert len(titles) == len(d.components) == 5
    assert any(t.startswith("cylinder cylinder: double-acting, 40 mm bore x 200 mm, "
                            "adjustable cushioning at both ends") for t in titles)
    assert "directional valve valve: 5/2, drawn in position retract" in titles


def piston_shapes(source: str) -> int:
    """Rectangles drawn on a diagram's piston (the piston, its rod, the cushions)."""
    svg = to_svg(diagram_of(source))
    piston = svg[svg.index('class="piston"'):]
    return piston[:piston.index("</g>")].count("<polygon")


def test_cushions_are_drawn_at_the_cushioned_ends_only(tmp_path: Path) -> None:
    assert piston_shapes("S1") == 2  # piston and rod
    assert piston_shapes(CUSHIONED) == 4  # and a cushion at each end
    text = Path(CUSHIONED).read_text()
    cap_only = tmp_path / "cap_only.toml"
    cap_only.write_text("\n".join(line for line in text.splitlines()
                                  if not line.startswith("cushion_B")))
    assert piston_shapes(str(cap_only)) == 3
    svg = to_svg(diagram_of(str(cap_only)))
    assert "adjustable cushioning at the cap end</title>" in svg
    assert "adjustable cushioning" not in to_svg(diagram_of("S1"))


def test_a_valve_exhaust_is_a_silencer_and_a_plain_vent_is_not() -> None:
    svg = to_svg(diagram_of(CUSHIONED))
    assert "<title>silencer exhaust:" in svg and ">silencer</text>" in svg
    # the tank blows down through the valve's port 2 into a plain exhaust; its exhaust
    # ports 3 and 5 (joined to 4) vent through a silencer
    vent = to_svg(diagram_of(BLOWDOWN))
    assert "<title>exhaust out to the atmosphere</title>" in component(vent, "out")
    assert "<title>silencer out2:" in component(vent, "out2")


@pytest.mark.parametrize(("overrides", "label"), [
    ([], "87 psig"),  # as the file writes it, not 7.01 bar abs
    (["components.supply.p=6 bar gauge"], "6 bar gauge"),
    (["components.supply.p=101 psia"], "101 psia"),
])
def test_the_supply_is_labelled_in_the_units_the_file_used(overrides: list[str],
                                                           label: str) -> None:
    svg = component(to_svg(diagram_of(CUSHIONED, overrides)), "supply")
    assert f">{label}</text>" in svg


def test_lines_that_cross_without_joining_hop() -> None:
    d = diagram_of(CUSHIONED)
    hops = [(r, h) for r in d.routes for h in r.hops]
    assert hops, "the exhaust line crosses the supply line under the valve"
    for route, (x, y) in hops:
        # the hopping line does not pass through the crossing point ...
        for line in route.lines:
            for (x0, y0), (x1, y1) in itertools.pairwise(line):
                if abs(y0 - y) < 1e-6 and abs(y1 - y) < 1e-6:
                    assert not min(x0, x1) < x < max(x0, x1)
        # ... but over it, in a half circle
        assert min(py for line in route.lines for px, py in line if abs(px - x) < 0.5) \
            == pytest.approx(y - 4.0)
        # ... another connection's vertical line does, and no junction dot is there
        assert any(abs(a[0] - x) < 1e-6 and min(a[1], b[1]) < y < max(a[1], b[1])
                   for other in d.routes if other is not route
                   for line in other.lines for a, b in itertools.pairwise(line))
        assert all(abs(dx - x) > 1.0 or abs(dy - y) > 1.0
                   for r in d.routes for dx, dy in r.dots)


def test_a_static_diagram_has_no_flow_markers_and_the_live_one_has_one_pair_per_port() -> None:
    d = diagram_of("paper")
    assert 'class="flow' not in to_svg(d)
    live = to_svg(d, live=True)
    ports = sum(len(r.flows) for r in d.routes)
    assert live.count('class="flow flow-in"') == live.count('class="flow flow-out"') == ports
    assert live.count('visibility="hidden"') == 2 * ports


def test_scale_sets_the_png_size(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from PIL import Image

    one, three = tmp_path / "one.png", tmp_path / "three.png"
    assert main(["schematic", CUSHIONED, "-o", str(one), "-q"]) == 0
    assert main(["schematic", CUSHIONED, "-o", str(three), "--scale", "3"]) == 0
    w1, h1 = Image.open(one).size
    w3, h3 = Image.open(three).size
    assert (w3, h3) == (3 * w1, 3 * h1)
    assert f"{w3} x {h3} px" in capsys.readouterr().out
    for bad in ("0", "9", "nan", "big"):
        with pytest.raises(SystemExit) as stop:
            main(["schematic", CUSHIONED, "-o", str(tmp_path / "x.png"), "--scale", bad])
        assert stop.value.code == 2
        err = capsys.readouterr().err
        assert "--scale" in err and "1 to 8" in err
    assert not (tmp_path / "x.png").exists()


def test_paper_follows_the_locale() -> None:
    assert default_paper({"LC_PAPER": "en_US.UTF-8", "LANG": "de_DE.UTF-8"}) == "letter"
    assert default_paper({"LANG": "en_GB.UTF-8"}) == "a4"
    assert default_paper({"LANG": "C.UTF-8"}) == "a4"
    assert default_paper({"LC_ALL": "fr_CA.UTF-8"}) == "letter"


def test_the_report_holds_the_diagram_and_prints_on_the_paper_asked(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("LANG", "de_DE.UTF-8")
    monkeypatch.delenv("LC_ALL", raising=False)
    monkeypatch.delenv("LC_PAPER", raising=False)
    a4, letter = tmp_path / "a4.html", tmp_path / "letter.html"
    assert main(["report", CUSHIONED, "-o", str(a4), "-q"]) == 0
    assert main(["report", CUSHIONED, "-o", str(letter), "--paper", "letter", "-q"]) == 0
    text = a4.read_text()
    assert '<figure class="schematic"><svg' in text and "size: A4;" in text
    assert "adjustable cushioning at both ends" in text
    assert "size: letter;" in letter.read_text()
    assert pneumo.__version__

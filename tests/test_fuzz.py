"""The fuzz, sampled (tests/fuzzing.py): mutated examples and built-in scenarios are refused
in one line, run to finite figures, or fail in the solver with a message; never anything else.

The whole fuzz (``python tests/fuzzing.py``, about 21,000 mutations; ``--per-group 10``
about 5,300) takes many minutes; the suite runs a fixed sample of it, drawn with a fixed
seed so that every run tests the same cases: one mutation of every file, and every kind
of mutation on the first leaf of paper.toml and on its first component's ``type``.
"""

from __future__ import annotations

import random
from collections import defaultdict

import pytest

import fuzzing

#: mutations per file in the sample
PER_FILE = 1


def sample() -> list[tuple]:
    everything = fuzzing.cases()
    by_file = defaultdict(list)
    for case in everything:
        by_file[case[0]].append(case)
    rng = random.Random(23)
    picked = []
    for file in sorted(by_file):
        picked += rng.sample(by_file[file], min(PER_FILE, len(by_file[file])))
    paper = [c for c in everything if c[0].name == "paper.toml" and "examples" in c[0].parts]
    first_leaf = next(c for c in paper if c[2] in fuzzing.HOW)[1]
    kind_path = next(c[1] for c in paper if c[1][-1] == "type")
    picked += [(paper[0][0], first_leaf, how) for how in fuzzing.HOW]
    picked += [(paper[0][0], kind_path, how) for how in fuzzing.NODE_HOW]
    return picked


SAMPLE = sample()


def test_the_sample_covers_every_file_and_every_mutation() -> None:
    assert {c[0] for c in SAMPLE} == set(fuzzing.FILES)
    assert {c[2] for c in SAMPLE} == set(fuzzing.HOW) | set(fuzzing.NODE_HOW)


@pytest.mark.parametrize("case", SAMPLE, ids=[
    f"{c[0].stem}-{'.'.join(map(str, c[1]))}-{c[2]}" for c in SAMPLE])
def test_a_mutated_example_is_refused_run_or_a_solver_failure(case: tuple) -> None:
    kind, detail = fuzzing.outcome(*case)
    assert kind in ("refused", "finite", "solver"), detail


def test_mutation_kinds() -> None:
    doc = {"a": {"b": "80 mm", "c": [1, {"t": 0.5}]}, "d": "valve", "e": True}
    assert list(fuzzing.leaves(doc)) == [("a", "b"), ("a", "c", 0), ("a", "c", 1, "t")]
    assert list(fuzzing.nodes(doc)) == [("a",), ("a", "b"), ("a", "c"), ("a", "c", 0),
                                        ("a", "c", 1), ("a", "c", 1, "t"), ("d",), ("e",)]
    assert fuzzing.mutated(doc, ("a", "b"), "negated")["a"]["b"] == "-80.0 mm"
    assert fuzzing.mutated(doc, ("a", "b"), "tiny")["a"]["b"] == "1e-320 mm"
    assert fuzzing.mutated(doc, ("a", "c", 0), "1e9")["a"]["c"][0] == 1_000_000_000
    assert "b" not in fuzzing.mutated(doc, ("a", "b"), "removed")["a"]
    assert fuzzing.mutated(doc, ("a", "c", 1, "t"), "text")["a"]["c"][1]["t"] == "text"
    assert fuzzing.mutated(doc, ("d",), "list")["d"] == ["valve"]
    assert fuzzing.mutated(doc, ("e",), "table")["e"] == {"value": True}
    assert fuzzing.mutated(doc, ("a", "c", 0), "string")["a"]["c"][0] == "1"
    assert fuzzing.mutated(doc, ("d",), "string")["d"] == "x"
    assert fuzzing.mutated(doc, ("a", "c"), "deleted")["a"] == {"b": "80 mm"}
    assert doc["a"]["c"] == [1, {"t": 0.5}]  # the original is left alone


def test_every_file_and_kind_is_in_the_full_fuzz() -> None:
    everything = fuzzing.cases()
    assert {c[0] for c in everything} == set(fuzzing.FILES)
    assert {c[2] for c in everything} == set(fuzzing.HOW) | set(fuzzing.NODE_HOW)
    assert len(fuzzing.sample(everything, 10)) >= 4000

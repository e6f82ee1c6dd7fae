"""The diagrams in diagrams/ are the ones the code builds (regenerate: `graspdiagram diagrams`)."""

from pathlib import Path

import pytest

from graspdiagram.drawing import DRAWINGS, dot_of, normalised_dot

DIAGRAMS = Path(__file__).resolve().parent.parent / "diagrams"


@pytest.mark.parametrize("stem", DRAWINGS)
def test_committed_dot_matches_the_code(stem):
    committed = (DIAGRAMS / f"{stem}.dot").read_text()
    assert dot_of(stem) == committed, f"diagrams/{stem}.dot is stale: run `graspdiagram diagrams`"
    assert (DIAGRAMS / f"{stem}.svg").is_file()


def test_the_imitation_drawing_shows_every_part_wired():
    dot = (DIAGRAMS / "imitation_gen3.dot").read_text()
    for system in ("utterances", "speech_recognizer", "command_interpreter", "segmenter", "self_mask",
                   "matcher", "hand_tracker", "supervisor", "motion", "station"):
        assert system in dot, system


def test_ids_are_renumbered_by_first_appearance_and_edges_sorted():
    dot = "digraph _245 {\ns93 [label=a]\ns12 [label=b]\ns12:y0 -> s93:u0\ns93:y0 -> s12:u1\n}"
    assert normalised_dot(dot) == "digraph _0 {\ns1 [label=a]\ns2 [label=b]\ns1:y0 -> s2:u1\ns2:y0 -> s1:u0\n}\n"

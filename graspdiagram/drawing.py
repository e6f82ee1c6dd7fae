"""Each method's Drake Diagram drawn from the code: Graphviz DOT from Diagram.GetGraphvizString,
written to diagrams/ (and an SVG rendering where Graphviz's `dot` is installed), so the
pictures in the repository are the diagrams the code builds.

    graspdiagram diagrams [--out diagrams]

The DOT names systems by Drake's run-time ids; `normalised_dot` renumbers them in order of
appearance, so the text depends only on the diagram's structure (the test compares it).
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from pathlib import Path

from graspdiagram.atomic import write_text
from graspdiagram.errors import GraspDiagramError
from graspdiagram.imitation.diagram import ImitationConfig, Models, Voice, build_imitation_diagram
from graspdiagram.language.semantic import SentenceEncoder
from graspdiagram.learning.cpcvv.match import CPCVVMatcher
from graspdiagram.perception.segmentation.tabletop import TabletopSegmenter
from graspdiagram.scenario import Scenario
from graspdiagram.simulated.hand import hand_model_path
from graspdiagram.single_demo.diagram import build_single_demo_diagram
from graspdiagram.store import ObjectStore

DRAWINGS = ("imitation_gen3", "single_demo_panda")  # file stems under diagrams/


class _NoRecognizer:
    """Stands in for Whisper when only the diagram's shape is wanted (never asked to listen)."""

    name = "none"

    def transcribe(self, clip, hotwords=()):
        raise AssertionError("the drawing's recognizer is never run")


def build_for_drawing(stem: str, store_dir: Path):
    """The diagram `stem` names, built as the product builds it."""
    if stem == "imitation_gen3":
        models = Models(ObjectStore(store_dir / "objects.db"), SentenceEncoder(), TabletopSegmenter(),
                        CPCVVMatcher.from_weights(), recognizer=_NoRecognizer())
        return build_imitation_diagram(Scenario(arm="gen3"), models, ImitationConfig(voice=Voice.AUDIO),
                                       hand_model_file=str(hand_model_path())).diagram
    if stem == "single_demo_panda":
        return build_single_demo_diagram(Scenario(arm="panda")).diagram
    raise GraspDiagramError(f"no drawing {stem!r}", f"draw one of: {', '.join(DRAWINGS)}")


def normalised_dot(dot: str) -> str:
    """The DOT with Drake's run-time ids renumbered by first appearance (nodes are declared in
    the diagram's system order) and the edges sorted (Drake lists them in no fixed order)."""
    ids: dict[str, str] = {}

    def rename(match: re.Match) -> str:
        number = ids.setdefault(match.group(2), str(len(ids)))
        return match.group(1) + number

    text = re.sub(r"(\bclusters?|\bs|\b_)(\d+)", rename, dot)
    lines = text.splitlines()
    edges = sorted(line for line in lines if "->" in line)
    first = next((i for i, line in enumerate(lines) if "->" in line), len(lines))
    rest = [line for line in lines if "->" not in line]
    return "\n".join(rest[:first] + edges + rest[first:]) + "\n"


def dot_of(stem: str) -> str:
    with tempfile.TemporaryDirectory() as tmp:
        diagram = build_for_drawing(stem, Path(tmp))
        return normalised_dot(diagram.GetGraphvizString(max_depth=1))


def draw(out: Path, stems=DRAWINGS) -> list[Path]:
    """Writes OUT/STEM.dot for each drawing, and OUT/STEM.svg when `dot` is installed."""
    out = Path(out)
    written = []
    dot_exe = shutil.which("dot")
    for stem in stems:
        text = dot_of(stem)
        write_text(out / f"{stem}.dot", text)
        written.append(out / f"{stem}.dot")
        if dot_exe is not None:
            svg = subprocess.run([dot_exe, "-Tsvg"], input=text, capture_output=True, text=True, check=True).stdout
            write_text(out / f"{stem}.svg", svg)
            written.append(out / f"{stem}.svg")
    return written

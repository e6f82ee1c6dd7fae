"""`graspdiagram diagrams`: each method's diagram drawn from the code into diagrams/."""

from __future__ import annotations

import shutil
from pathlib import Path


def register(sub, bench_sub) -> None:
    p = sub.add_parser("diagrams", help="draw each method's Drake Diagram (Graphviz DOT, and SVG with `dot`)")
    p.add_argument("--out", type=Path, default=Path("diagrams"), help="folder (default: diagrams)")
    p.set_defaults(func=run_diagrams)


def run_diagrams(args) -> int:
    from graspdiagram.drawing import draw

    for path in draw(args.out):
        print(f"wrote {path}")
    if shutil.which("dot") is None:
        print("no SVG: Graphviz's `dot` is not installed (apt-get install graphviz)")
    return 0

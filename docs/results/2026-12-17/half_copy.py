"""Copies a trained CP-CVV folder with its weights stored as float16 (what `train cpcvv --half`
writes), to measure what half storage costs in accuracy on weights trained without it.

    PYTHONPATH=. python docs/results/2026-12-17/half_copy.py models/cpcvv /tmp/cpcvv_half
"""

import sys
from pathlib import Path

from graspdiagram.learning.cpcvv.weights import load_nets, save_ensemble


def main(src: str, dst: str) -> None:
    _, nets, card = load_nets(Path(src))
    card = dict(card, train_config=dict(card["train_config"], save_half=True))
    save_ensemble(Path(dst), nets, card, half=True)
    print(f"{src} -> {dst} (float16)")


if __name__ == "__main__":
    main(*sys.argv[1:3])

"""Loading the learned and perceiving parts the imitation diagram wraps (its Models), once: the
sentence encoder, the segmenter, CP-CVV and (for spoken requests) Whisper, beside the store."""

from __future__ import annotations

import numpy as np

from graspdiagram.imitation.diagram import Models
from graspdiagram.language.rescore import make_recognizer
from graspdiagram.language.semantic import SentenceEncoder
from graspdiagram.learning.cpcvv.match import CPCVVMatcher
from graspdiagram.perception.segmentation.tabletop import TabletopSegmenter


def load_models(store, audio: bool, whisper_dir: str | None = None) -> Models:
    """Every model the imitation diagram wraps, loaded once and warmed up (so the first request
    is not charged for loading them); Whisper only for spoken requests (`audio`), from
    `whisper_dir` where given (a larger model of the user's), else the installed tiny.en."""
    encoder = SentenceEncoder()
    encoder.encode(["warm up"])
    cpcvv = CPCVVMatcher.from_weights()
    cpcvv.support_features(np.zeros((64, 64, 3), np.uint8), np.ones((64, 64), bool))
    recognizer = make_recognizer(model_dir=whisper_dir) if audio else None
    return Models(store, encoder, TabletopSegmenter(), cpcvv, recognizer=recognizer)

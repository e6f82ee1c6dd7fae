"""Compute time measured around the calls of the models a diagram wraps (speech recognition,
segmentation, CP-CVV matching): what a request costs the robot's computer, apart from the
simulated time its motions take."""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

from graspdiagram.imitation.diagram import Models


class TimedCalls:
    """Wraps a model object; sums the wall time of the named methods' calls."""

    def __init__(self, inner, methods: tuple[str, ...]):
        self._inner, self._methods, self.seconds = inner, methods, 0.0

    def __getattr__(self, name):
        value = getattr(self._inner, name)
        if name not in self._methods:
            return value

        def timed(*args, **kwargs):
            start = time.perf_counter()
            try:
                return value(*args, **kwargs)
            finally:
                self.seconds += time.perf_counter() - start
        return timed


@dataclass
class ModelTimers:
    speech: TimedCalls | None
    segmentation: TimedCalls
    matching: TimedCalls

    def totals(self) -> dict[str, float]:
        """Seconds spent so far in each model; the difference of two readings is what ran between."""
        return {"speech": self.speech.seconds if self.speech is not None else 0.0,
                "segmentation": self.segmentation.seconds, "matching": self.matching.seconds}


def timed_models(models: Models) -> tuple[Models, ModelTimers]:
    """The same models, each call of the recognizer, the segmenter and CP-CVV timed."""
    speech = TimedCalls(models.recognizer, ("transcribe",)) if models.recognizer is not None else None
    segmentation = TimedCalls(models.segmenter, ("segment",))
    matching = TimedCalls(models.cpcvv, ("match", "support_features"))
    timed = dataclasses.replace(models, recognizer=speech if speech is not None else None,
                                segmenter=segmentation, cpcvv=matching)
    return timed, ModelTimers(speech, segmentation, matching)

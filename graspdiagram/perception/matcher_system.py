"""The Matcher: which candidate segment is the object the user asked for (CP-CVV, seed 000).

Inputs
- `segmented`: abstract SegmentedFrame (its segments' crop_rgb / crop_mask are what is matched)
- `target_object`: abstract int id or str name of the stored object searched for
Outputs
- `match`: abstract MatchResult (typed: status FOUND or why not, scores of every candidate, the
  look number of the frame it scored)
- `best_segment`: abstract Segment, or None when not found
- `score`: [soft vote of the best candidate for the target] (0 when there is none)
- `aligned_rotation`: [rad] in-plane rotation turning the stored object's image into the
  found segment's pose (+u toward +v), e.g. to rotate the stored grasp

Every candidate is scored against every stored object in one batch (the k x C matrix of
Eq. 6-7, per candidate). A candidate is the target when the soft vote for the target is at
least `accept_threshold` (paper: 0.9) and, unless disabled, no other stored object scores
higher for it (one-shot classification, Eq. 7). The best such candidate wins.

The work runs on a worker thread (graspdiagram/offload.py), asked whenever the frame or the
target changes; outputs read the held result. Stored objects come from a SupportProvider (the ObjectStore satisfies it);
their features are computed once, cached in the provider when it can cache, else in memory.
"""

from __future__ import annotations

import enum
import zlib
from dataclasses import dataclass, field, replace
from typing import Protocol, runtime_checkable

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector

from graspdiagram.errors import GraspDiagramError
from graspdiagram.learning.cpcvv.match import CPCVVMatcher
from graspdiagram.offload import OffloadConfig, OffloadedSystem, WorkRequest
from graspdiagram.perception.segmentation.system import SegmentedFrame
from graspdiagram.values import LearnedObject, Segment


@runtime_checkable
class SupportProvider(Protocol):
    """Where stored objects come from (graspdiagram.store.ObjectStore is one)."""

    def get_object(self, name_or_id: str | int) -> LearnedObject: ...

    def list_objects(self) -> list[LearnedObject]: ...


class InMemorySupport:
    """A SupportProvider over a list of LearnedObject values (tests, scripts)."""

    def __init__(self, objects: list[LearnedObject]):
        self._objects = []
        for i, obj in enumerate(objects):
            if obj.id is None:
                obj.id = i + 1
            self._objects.append(obj)
        self._cache: dict[tuple[int, str], np.ndarray] = {}

    def get_object(self, name_or_id):
        for obj in self._objects:
            if obj.id == name_or_id or (isinstance(name_or_id, str) and obj.name == name_or_id.strip()):
                return obj
        raise GraspDiagramError(f"no stored object {name_or_id!r}",
                                "teach the object first or ask for a known one")

    def list_objects(self):
        return list(self._objects)

    def get_cached_array(self, object_id, key):
        return self._cache.get((object_id, key))

    def set_cached_array(self, object_id, key, array):
        self._cache[(object_id, key)] = np.asarray(array)


class MatchStatus(enum.Enum):
    FOUND = "found"
    NO_TARGET = "no target object given"
    UNKNOWN_OBJECT = "the target object is not in the store"
    NO_CANDIDATES = "no candidate segments"
    BELOW_THRESHOLD = "no candidate reaches the acceptance threshold"
    OTHER_OBJECT = "the candidates that reach the threshold look more like other stored objects"


@dataclass
class MatchResult:
    status: MatchStatus
    segment_index: int = -1
    segment: Segment | None = None
    score: float = 0.0
    rotation: float = 0.0
    target_id: int | None = None
    target_name: str = ""
    candidate_scores: np.ndarray = field(default_factory=lambda: np.zeros(0))  # soft vote vs target
    candidate_best_object: list[str] = field(default_factory=list)  # stored object each resembles most
    detail: str = ""
    look: int = -1  # the segmented frame's look number it scored (perception/segmentation/system.py)

    @property
    def found(self) -> bool:
        return self.status is MatchStatus.FOUND


@dataclass
class MatcherConfig:
    accept_threshold: float = 0.9  # the paper's soft-vote threshold
    require_best_class: bool = True  # the target must also win Eq. 7 among stored objects
    period_s: float = 0.1  # how often the inputs are looked at


class Matcher:
    """The matching logic without Drake: provider + CPCVVMatcher + the acceptance rule."""

    def __init__(self, provider: SupportProvider, matcher=None, config: MatcherConfig | None = None):
        if matcher is None:
            matcher = CPCVVMatcher.from_weights()
        self.provider = provider
        self.cpcvv = matcher
        self.config = config or MatcherConfig()
        self._features: dict[tuple[int, str], np.ndarray] = {}

    def _key(self, obj: LearnedObject) -> str:
        crc = zlib.crc32(np.ascontiguousarray(obj.image_rgb).tobytes())
        crc = zlib.crc32(np.packbits(np.asarray(obj.mask, bool)).tobytes(), crc)
        return f"{self.cpcvv.cache_key}-{crc:08x}"

    def features(self, obj: LearnedObject) -> np.ndarray:
        """(k, D) features of a stored object, computed once."""
        key = self._key(obj)
        mem = self._features.get((obj.id, key))
        if mem is not None:
            return mem
        f = None
        getter = getattr(self.provider, "get_cached_array", None)
        if getter is not None and obj.id is not None:
            f = getter(obj.id, key)
        if f is None:
            if not np.asarray(obj.mask, bool).any():
                raise GraspDiagramError(f"stored object {obj.name!r} has an empty mask",
                                        "teach the object again")
            f = self.cpcvv.support_features(obj.image_rgb, obj.mask)
            setter = getattr(self.provider, "set_cached_array", None)
            if setter is not None and obj.id is not None:
                setter(obj.id, key, f)
        self._features[(obj.id, key)] = f
        return f

    def match(self, segments: list[Segment], target) -> MatchResult:
        if target is None or (isinstance(target, str) and not target.strip()):
            return MatchResult(MatchStatus.NO_TARGET)
        try:
            tgt = self.provider.get_object(target)
        except GraspDiagramError as err:
            return MatchResult(MatchStatus.UNKNOWN_OBJECT, detail=err.problem)
        usable = [i for i, s in enumerate(segments or []) if np.asarray(s.crop_mask, bool).any()]
        if not usable:
            return MatchResult(MatchStatus.NO_CANDIDATES, target_id=tgt.id, target_name=tgt.name)
        stored = self.provider.list_objects() if self.config.require_best_class else [tgt]
        if not any(o.id == tgt.id for o in stored):
            stored = [tgt] + list(stored)
        t_col = next(j for j, o in enumerate(stored) if o.id == tgt.id)
        support = np.stack([self.features(o) for o in stored], axis=1)  # (k, C, D)
        crops = [(segments[i].crop_rgb, segments[i].crop_mask) for i in usable]
        scores = self.cpcvv.match(crops, support, [np.asarray(o.mask, bool) for o in stored])
        soft = scores.soft  # (N, C)
        to_target = soft[:, t_col]
        best_obj = [stored[j].name for j in np.argmax(soft, axis=1)]
        ok = to_target >= self.config.accept_threshold
        if self.config.require_best_class:
            ok_cls = ok & (np.argmax(soft, axis=1) == t_col)
        else:
            ok_cls = ok
        all_scores = np.zeros(len(segments))
        all_scores[usable] = to_target
        common = dict(target_id=tgt.id, target_name=tgt.name, candidate_scores=all_scores,
                      candidate_best_object=best_obj)
        if not ok_cls.any():
            status = MatchStatus.OTHER_OBJECT if ok.any() else MatchStatus.BELOW_THRESHOLD
            j = int(np.argmax(to_target))
            return MatchResult(status, score=float(to_target[j]), **common,
                               detail=f"best candidate {usable[j]} scored {to_target[j]:.3f}")
        j = int(np.argmax(np.where(ok_cls, to_target, -np.inf)))
        i = usable[j]
        return MatchResult(MatchStatus.FOUND, segment_index=i, segment=segments[i],
                           score=float(to_target[j]), rotation=float(scores.rotation[j, t_col]), **common)


MATCH_LATENCY_S = 0.3  # modelled: 10 segments against 15 stored objects, 2 cores (bench cpcvv)


class MatcherSystem(OffloadedSystem):
    """Drake system around a Matcher (see the module docstring for ports); its matching runs on
    a worker thread (graspdiagram/offload.py)."""

    def __init__(self, matcher: Matcher, offload: OffloadConfig = OffloadConfig(latency_s=MATCH_LATENCY_S)):
        super().__init__("matcher", matcher.config.period_s, offload)
        self.matcher = matcher
        # Value[object]: an int id or a str name (or None for "nothing asked").
        self._segmented = self.DeclareAbstractInputPort("segmented", AbstractValue.Make(SegmentedFrame()))
        self._target = self.DeclareAbstractInputPort("target_object", AbstractValue.Make(None))
        held = {self.all_state_ticket()}
        initial = MatchResult(MatchStatus.NO_TARGET)
        self.DeclareAbstractOutputPort("match", lambda: AbstractValue.Make(initial),
                                       lambda c, v: v.set_value(self.match(c)), held)
        self.DeclareAbstractOutputPort("best_segment", lambda: AbstractValue.Make(None),
                                       lambda c, v: v.set_value(self.match(c).segment), held)
        self.DeclareVectorOutputPort("score", BasicVector(1), lambda c, o: o.SetFromVector([self.match(c).score]), held)
        self.DeclareVectorOutputPort("aligned_rotation", BasicVector(1),
                                     lambda c, o: o.SetFromVector([self.match(c).rotation]), held)

    def match(self, context) -> MatchResult:
        value = self.result(context).value
        return value if value is not None else MatchResult(MatchStatus.NO_TARGET)

    def request(self, context, state) -> WorkRequest | None:
        frame = self._segmented.Eval(context) if self._segmented.HasValue(context) else SegmentedFrame()
        target = self._target.Eval(context) if self._target.HasValue(context) else None
        key = (frame.look, frame.time, target)
        if key == state.requested_key:
            return None  # nothing new: keep the held result
        return WorkRequest(state.requested + 1, frame.time, (frame, target), key=key)

    def work(self, request: WorkRequest) -> MatchResult:
        frame, target = request.inputs
        return replace(self.matcher.match(list(frame.segments), target), look=frame.look)

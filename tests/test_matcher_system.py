"""The Matcher system: fixed inputs in, the right segment (or a typed 'not found') out."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from graspdiagram.learning.cpcvv import voting
from graspdiagram.learning.cpcvv.match import MatchScores
from graspdiagram.offload import OffloadConfig
from graspdiagram.perception.segmentation.system import SegmentedFrame
from graspdiagram.perception.matcher_system import (
    InMemorySupport,
    MatchStatus,
    Matcher,
    MatcherConfig,
    MatcherSystem,
)
from graspdiagram.values import LearnedObject, Segment


def _blob(color, shape=(40, 30), angle=0.0):
    """A coloured ellipse crop; `angle` turns it (rad, +u toward +v)."""
    h, w = shape
    v, u = np.mgrid[0:h, 0:w].astype(float)
    du, dv = u - (w - 1) / 2, v - (h - 1) / 2
    x = np.cos(angle) * du + np.sin(angle) * dv
    y = -np.sin(angle) * du + np.cos(angle) * dv
    mask = (x / (0.45 * w)) ** 2 + (y / (0.2 * w)) ** 2 <= 1
    rgb = np.zeros((h, w, 3), np.uint8)
    rgb[mask] = color
    return rgb, mask


def _segment(color, angle=0.0):
    rgb, mask = _blob(color, angle=angle)
    return Segment(mask=mask, bbox=(0, 0, mask.shape[1], mask.shape[0]), crop_rgb=rgb, crop_mask=mask,
                   centroid_px=np.array([15.0, 20.0]), principal_axis=angle)


def _learned(name, color, angle=0.0):
    rgb, mask = _blob(color, angle=angle)
    return LearnedObject(name=name, name_embedding=np.zeros(4, np.float32), image_rgb=rgb, mask=mask,
                         principal_axis=angle)


class ColourMatcher:
    """Stands in for CPCVVMatcher: k=3 'nets' that compare mean colours (one slightly off)."""

    cache_key = "colour-v1"

    def __init__(self):
        self.support_calls = 0
        self.match_calls = 0

    def support_features(self, rgb, mask):
        self.support_calls += 1
        mean = rgb[mask].mean(axis=0) / 255.0
        return np.stack([mean, mean, mean * 0.97])

    def match(self, crops, support, support_masks):
        from graspdiagram.learning.cpcvv.align import canonical_rotation

        self.match_calls += 1
        q = np.stack([np.stack([rgb[m].mean(0) / 255.0] * 3) for rgb, m in crops], axis=1)  # (k, N, 3)
        d2 = ((q[:, :, None, :] - support[:, None, :, :]) ** 2).sum(-1)
        p = np.exp(-d2 / 0.01)
        rc = np.array([canonical_rotation(m) for _, m in crops])
        rs = np.array([canonical_rotation(m) for m in support_masks])
        rot = (rs[None] - rc[:, None] + np.pi) % (2 * np.pi) - np.pi
        return MatchScores(p, voting.soft_same(p), voting.hard_votes(p), rot)


RED, GREEN, BLUE, ORANGE = (200, 30, 30), (30, 180, 40), (30, 40, 200), (230, 140, 20)


@pytest.fixture
def store():
    return InMemorySupport([_learned("mug", RED), _learned("spoon", GREEN), _learned("toy", BLUE)])


AT_ONCE = OffloadConfig()  # no latency modelled


def _run(system, segments, target, steps=1):
    context = system.CreateDefaultContext()
    system.GetInputPort("segmented").FixValue(context, SegmentedFrame(look=3, segments=tuple(segments)))
    system.GetInputPort("target_object").FixValue(context, target)
    sim = Simulator(system, context)
    sim.AdvanceTo(steps * system.matcher.config.period_s * 0.99)
    return context


def test_picks_the_matching_segment_and_reports_its_rotation(store):
    fake = ColourMatcher()
    system = MatcherSystem(Matcher(store, fake), offload=AT_ONCE)
    segments = [_segment(GREEN), _segment(ORANGE), _segment(RED, angle=np.radians(40))]
    ctx = _run(system, segments, "mug")
    result = system.GetOutputPort("match").Eval(ctx)
    assert result.found and result.status is MatchStatus.FOUND and result.look == 3  # the frame it scored
    assert result.segment_index == 2
    best = system.GetOutputPort("best_segment").Eval(ctx)  # Drake hands out a copy
    np.testing.assert_array_equal(best.crop_rgb, segments[2].crop_rgb)
    score = system.GetOutputPort("score").Eval(ctx)[0]
    assert score >= 0.9 and score == pytest.approx(result.candidate_scores[2])
    rotation = system.GetOutputPort("aligned_rotation").Eval(ctx)[0]
    # The stored mug lies at 0 rad, the found one at 40 degrees: the stored image turns by +40.
    assert abs((rotation - np.radians(40) + np.pi) % np.pi - np.pi / 2) == pytest.approx(np.pi / 2, abs=0.05)
    assert fake.match_calls == 1  # every candidate in one batch
    assert fake.support_calls == 3  # every stored object once


def test_absent_object_is_a_typed_not_found(store):
    system = MatcherSystem(Matcher(store, ColourMatcher()), offload=AT_ONCE)
    ctx = _run(system, [_segment(GREEN), _segment(ORANGE)], "toy")
    result = system.GetOutputPort("match").Eval(ctx)
    assert not result.found and result.status is MatchStatus.BELOW_THRESHOLD
    assert system.GetOutputPort("best_segment").Eval(ctx) is None
    assert result.segment_index == -1 and result.candidate_scores.shape == (2,)
    assert result.candidate_best_object[0] == "spoon"


def test_unknown_target_no_candidates_and_no_target(store):
    m = Matcher(store, ColourMatcher())
    assert m.match([_segment(RED)], "kettle").status is MatchStatus.UNKNOWN_OBJECT
    assert m.match([], "mug").status is MatchStatus.NO_CANDIDATES
    assert m.match([_segment(RED)], None).status is MatchStatus.NO_TARGET
    assert m.match([_segment(RED)], 1).found  # ids work as well as names


def test_threshold_is_configurable_and_other_objects_compete(store):
    # An orange segment is closer to red than to the others but far from exact.
    loose = Matcher(store, ColourMatcher(), MatcherConfig(accept_threshold=0.0))
    assert loose.match([_segment(ORANGE)], "mug").found
    assert loose.match([_segment(ORANGE)], "spoon").status is MatchStatus.OTHER_OBJECT
    no_cls = Matcher(store, ColourMatcher(), MatcherConfig(accept_threshold=0.0, require_best_class=False))
    assert no_cls.match([_segment(ORANGE)], "spoon").found


def test_features_are_cached_in_the_provider_and_reused(store):
    fake = ColourMatcher()
    m = Matcher(store, fake)
    m.match([_segment(RED)], "mug")
    m2 = Matcher(store, fake)  # a fresh matcher finds the cached arrays
    m2.match([_segment(BLUE)], "toy")
    assert fake.support_calls == 3
    assert any(k[1].startswith("colour-v1") for k in store._cache)


def test_unchanged_inputs_are_not_matched_again(store):
    fake = ColourMatcher()
    system = MatcherSystem(Matcher(store, fake), offload=AT_ONCE)
    _run(system, [_segment(RED)], "mug", steps=4)
    assert fake.match_calls == 1


def test_with_shipped_cpcvv_weights():
    """The real nets: rendered views of held-out synthetic objects (a seed never trained on)."""
    from graspdiagram.data.render import RenderConfig
    from graspdiagram.data.synthesize import synthesize_dataset
    from graspdiagram.data.fss import load_pair, masked_crop, scan_fss
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        synthesize_dataset(Path(tmp), classes=6, images=2, seed=987654, progress=False,
                           render_config=RenderConfig(image_size=160))
        classes = scan_fss(Path(tmp))
        crops = []
        for c in classes:
            crops.append([masked_crop(*load_pair(i, m)) for i, m in zip(c.images, c.masks)])
    objects = [LearnedObject(name=c.name, name_embedding=np.zeros(4, np.float32), image_rgb=v[0][0],
                             mask=v[0][1], principal_axis=0.0) for c, v in zip(classes[:4], crops[:4])]
    store = InMemorySupport(objects)
    matcher = Matcher(store)  # loads models/cpcvv
    segs = [Segment(mask=m, bbox=(0, 0, m.shape[1], m.shape[0]), crop_rgb=r, crop_mask=m,
                    centroid_px=np.zeros(2), principal_axis=0.0) for r, m in
            (crops[5][1], crops[2][1], crops[4][1])]
    found = matcher.match(segs, classes[2].name)
    assert found.found and found.segment_index == 1
    assert found.candidate_scores[1] > max(found.candidate_scores[0], found.candidate_scores[2])
    # Stored object 3 is not among the candidates (5, 2 and 4 are).
    absent = matcher.match(segs, classes[3].name)
    assert not absent.found

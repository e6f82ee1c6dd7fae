"""`bench registration --object NAME --views N`: one object seen whole, alone (prompted, as
registration sees it) and in clutter; and the `--whole-object` switch it is compared with."""

from __future__ import annotations

import pytest

from graspdiagram.bench.registration import RegistrationBenchConfig, object_views
from graspdiagram.cli import main
from graspdiagram.perception.segmentation.tabletop import TabletopConfig

SEED = 5  # a development view in which the toy car comes apart unprompted (cabin and chassis)


@pytest.fixture(scope="module")
def views():
    out = {}
    for whole in (True, False):
        cfg = RegistrationBenchConfig(object_views="toy_car", views=1,
                                      segmenter=TabletopConfig(prompt_whole_object=whole))
        out[whole] = object_views(cfg, SEED, progress=False)
    return out


def test_the_prompted_segment_is_the_whole_car_only_with_whole_object(views):
    on, off = views[True]["alone"], views[False]["alone"]
    assert on["n"] == off["n"] == 1
    (row_on,), (row_off,) = on["rows"], off["rows"]
    # unprompted, both are the same segmentation: the car in two pieces or more
    assert row_on["pieces"] == row_off["pieces"] >= 2 and not row_on["whole"]
    assert row_on["prompted_whole"] and row_on["prompted_iou"] >= 0.9 and on["prompted_whole_rate"] == 1.0
    assert not row_off["prompted_whole"] and row_off["prompted_iou"] < 0.8 and off["prompted_whole_rate"] == 0.0


def test_the_clutter_views_count_every_scene(views):
    for result in views.values():
        clutter = result["clutter"]
        assert clutter["n"] + len(clutter["skipped_seeds"]) == 1
        assert result["object"] == "toy_car" and result["seeds"] == [SEED, SEED]
        for row in clutter["rows"]:
            assert 0.0 <= row["iou"] <= 1.0 and row["pieces"] >= (1 if row["iou"] > 0 else 0)


def test_an_unknown_object_is_refused_before_any_work(capsys):
    assert main(["bench", "registration", "--object", "no_such_thing", "--json", "-"]) == 2
    err = capsys.readouterr().err
    assert "'no_such_thing' is no shipped object" in err and "toy_car" in err  # the fix names them

"""A tiny CP-CVV training run (CLI: data synth -> train cpcvv --quick -> bench cpcvv) beats chance."""

import json

import pytest

from graspdiagram.cli import main
from graspdiagram.learning.cpcvv.weights import CARD_FILE, WEIGHTS_FILE, read_card


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    root = tmp_path_factory.mktemp("cpcvv")
    data, out = root / "data", root / "run"
    assert main(["data", "synth", "--out", str(data), "--classes", "24", "--images", "6",
                 "--seed", "31", "--size", "96"]) == 0
    assert main(["train", "cpcvv", "--data", str(data), "--k", "3", "--out", str(out), "--quick",
                 "--test-fraction", "0.25", "--seed", "2"]) == 0
    return data, out


def test_training_writes_weights_card_and_curves(trained):
    data, out = trained
    card = read_card(out)
    assert (out / WEIGHTS_FILE).is_file() and (out / CARD_FILE).is_file()
    assert sorted(p.name for p in (out / "curves").glob("*.png")) == ["net1.png", "net2.png", "net3.png"]
    assert card["k"] == 3 and len(card["split"]["test_classes"]) == 6
    trained_on = {c for s in card["split"]["slots"] for c in s}
    assert not trained_on & set(card["split"]["test_classes"])
    assert "train cpcvv" in card["command"] and card["data"]["generator_seed"] == 31
    for v in card["validation"]:  # best checkpoint chosen by validation loss
        h = card["history"][v["net"]]
        assert v["val_loss"] == min(h["val_loss"])


def test_held_out_classes_beat_chance(trained, tmp_path):
    data, out = trained
    report = tmp_path / "bench.json"
    assert main(["bench", "cpcvv", "--data", str(data), "--weights", str(out), "--ways", "5",
                 "--json", str(report)]) == 0
    r = json.loads(report.read_text())
    assert r["classes"] == 6 and r["excluded_training_classes"] == 18  # only held-out classes
    assert r["ways"] == 5 and r["queries"] > 0
    for key in ("accuracy_single", "accuracy_soft", "accuracy_hard", "ms_per_query", "ms_match_10x6"):
        assert key in r
    assert len(r["accuracy_per_net"]) == 3
    # 5-way chance is 0.2.
    assert r["accuracy_soft"] >= 0.45, r
    assert r["accuracy_single"] >= 0.35, r


def test_convnext_small_is_selectable_and_warns_without_weights():
    import torch

    from graspdiagram.learning.cpcvv.backbones import build_backbone
    from graspdiagram.learning.cpcvv.siamese import SiameseNet

    with pytest.warns(UserWarning, match="random initialisation"):
        bb = build_backbone("convnext_small")
    assert bb.freeze == 0 and not bb.pretrained and bb.cnn_dim == 768
    net = SiameseNet(bb.make_tail(), bb.feature_dim).eval()
    x = torch.randint(0, 255, (2, 3, 64, 64), dtype=torch.uint8)
    with torch.no_grad():
        assert net(bb.trunk(x), bb.trunk(x)).shape == (2,)


def test_unknown_backbone_is_a_clear_error(tmp_path):
    assert main(["train", "cpcvv", "--data", str(tmp_path), "--backbone", "resnet9000",
                 "--out", str(tmp_path / "o")]) == 2


def test_colour_histogram_counts_object_pixels_only():
    import numpy as np
    import torch

    from graspdiagram.learning.cpcvv.backbones import COLOUR_BINS, _colour_histogram_module

    img = np.zeros((2, 3, 8, 8), np.uint8)
    img[0, 0, :4] = 250  # top half pure red, bottom half black background
    img[1, 2, :, :2] = 200  # a blue strip
    img[1, :, :, 2:4] = 120  # a grey strip
    h = _colour_histogram_module()(torch.from_numpy(img)).numpy() ** 2  # back to frequencies
    assert h.shape == (2, int(np.prod(COLOUR_BINS)))
    np.testing.assert_allclose(h.sum(axis=1), 1.0, rtol=1e-6)
    assert h[0].max() == 1.0  # every object pixel in one bin: background ignored
    assert np.sort(h[1])[-2:] == pytest.approx([0.5, 0.5])

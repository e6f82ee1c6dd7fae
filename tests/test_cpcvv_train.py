"""A tiny CP-CVV training run (CLI: data synth -> train cpcvv --quick -> bench cpcvv) beats chance."""

import json

import pytest
import torch
from safetensors.torch import load_file

from graspdiagram.cli import main
from graspdiagram.learning.cpcvv.weights import CARD_FILE, WEIGHTS_FILE, read_card


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    root = tmp_path_factory.mktemp("cpcvv")
    data, out = root / "data", root / "run"
    assert main(["data", "synth", "--out", str(data), "--classes", "24", "--images", "6",
                 "--seed", "31", "--size", "96"]) == 0
    assert main(["train", "cpcvv", "--data", str(data), "--k", "3", "--out", str(out), "--quick",
                 "--test-fraction", "0.25", "--seed", "2", "--half"]) == 0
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
    assert "--half" in card["command"] and card["train_config"]["save_half"]
    stored = load_file(str(out / WEIGHTS_FILE))
    assert {t.dtype for t in stored.values() if t.is_floating_point()} == {torch.float16}
    for v in card["validation"]:  # best checkpoint chosen by validation loss
        h = card["history"][v["net"]]
        assert v["val_loss"] == min(h["val_loss"])
    # the train command tests the saved nets on the held-out classes (bench cpcvv) for the card
    test = card["test"]
    assert test["classes"] == 6 and test["ways"] == 6 and len(test["accuracy_per_net"]) == 3
    assert 0.0 <= test["accuracy_soft"] <= 1.0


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


def test_colour_bench_scores_each_descriptor_alone(trained, tmp_path):
    data, _ = trained
    report = tmp_path / "colour.json"
    assert main(["bench", "colour", "--data", str(data), "--ways", "5", "--split", "train",
                 "--json", str(report)]) == 0
    r = json.loads(report.read_text())
    assert r["classes"] == 22 and r["split"] == "train"  # 24 classes, the default split holds 10% (2) out
    assert set(r["accuracy_colour_only"]) == {"hsv_hard", "hs_soft"}
    for acc in r["accuracy_colour_only"].values():  # colour alone tells these classes apart well above chance (0.2)
        assert 0.4 <= acc <= 1.0, r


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


@pytest.mark.parametrize("name", ["hsv_hard", "hs_soft"])
def test_colour_descriptor_counts_object_pixels_only(name):
    import numpy as np
    import torch

    from graspdiagram.learning.cpcvv.backbones import colour_module, colour_dim

    img = np.zeros((2, 3, 8, 8), np.uint8)
    img[0, 0, :4] = 250  # top half pure red, bottom half black background
    img[1, 2, :, :2] = 200  # a blue strip
    img[1, :, :, 2:4] = 120  # a grey strip
    h = colour_module(name)(torch.from_numpy(img)).numpy() ** 2  # back to frequencies
    assert h.shape == (2, colour_dim(name))
    np.testing.assert_allclose(h.sum(axis=1), 1.0, rtol=1e-6)
    if name == "hsv_hard":
        assert h[0].max() == 1.0  # every object pixel in one bin: background ignored
        assert np.sort(h[1])[-2:] == pytest.approx([0.5, 0.5])
    else:  # soft bins share the mass with neighbours, but blue and grey never overlap
        blue = colour_module(name)(torch.from_numpy(img[1:2, :, :, :2].copy())).numpy()
        grey = colour_module(name)(torch.from_numpy(img[1:2, :, :, 2:4].copy())).numpy()
        assert float((blue * grey).sum()) == pytest.approx(0.0, abs=1e-6)


def _uniform_colour(rgb):
    """A (1, 3, 8, 8) uint8 image: a 4 x 4 patch of one colour on the black background."""
    import numpy as np
    import torch

    img = np.zeros((1, 3, 8, 8), np.uint8)
    img[0, :, 2:6, 2:6] = np.asarray(rgb, np.uint8)[:, None, None]
    return torch.from_numpy(img)


def test_soft_colour_bins_keep_one_colour_under_light_changes():
    """A colour seen bright or dim, or with a hue a few degrees off, overlaps itself (the
    Bhattacharyya coefficient of the two descriptors) far more under hs_soft than under the
    hard HSV bins, and stays apart from a different colour."""
    from graspdiagram.learning.cpcvv.backbones import colour_module

    def overlap(name, a, b):
        m = colour_module(name)
        return float((m(_uniform_colour(a)) * m(_uniform_colour(b))).sum())

    bright, dim = (200, 60, 40), (110, 33, 22)  # same hue and saturation, 55% of the light
    assert overlap("hs_soft", bright, dim) == pytest.approx(1.0, abs=1e-5)
    assert overlap("hsv_hard", bright, dim) == pytest.approx(0.0, abs=1e-6)
    hue_a, hue_b = (200, 115, 40), (200, 125, 40)  # hue 28 and 32 degrees, either side of a hard bin edge
    assert overlap("hs_soft", hue_a, hue_b) > 0.9
    assert overlap("hsv_hard", hue_a, hue_b) == pytest.approx(0.0, abs=1e-6)
    assert overlap("hs_soft", bright, (40, 60, 200)) == pytest.approx(0.0, abs=1e-6)


def test_class_batch_draws_two_distinct_images_of_distinct_classes():
    import numpy as np

    from graspdiagram.learning.cpcvv.train import sample_class_batch

    index = {c: np.arange(10 * c, 10 * c + (1 if c == 3 else 10)) for c in range(8)}
    images, views, labels = sample_class_batch(index, 6, 4, np.random.default_rng(0))
    assert len(images) == len(views) == len(labels) == 12
    assert len(set(labels[::2])) == 6 and (labels[::2] == labels[1::2]).all()
    for a, b, c in zip(images[::2], images[1::2], labels[::2]):
        assert a in index[c] and b in index[c]
        assert a != b or len(index[c]) == 1  # the one-image class pairs two views of it
    assert views.min() >= 0 and views.max() < 4
    # Asking for more classes than there are takes each class once.
    _, _, labels = sample_class_batch(index, 50, 1, np.random.default_rng(1))
    assert sorted(labels[::2]) == list(range(8))


def test_in_batch_pairs_take_class_mates_nearest_and_random_negatives():
    import numpy as np
    import torch

    from graspdiagram.learning.cpcvv.train import in_batch_pairs

    # Images 0/1 are class 0, 2/3 class 1, 4/5 class 2; image 0 looks most like image 4.
    emb = torch.eye(6)
    emb[0, 4] = emb[4, 0] = 0.9
    emb[2, 1] = 0.5
    labels = np.array([0, 0, 1, 1, 2, 2])
    i, j, same = in_batch_pairs(emb, labels, hard=1, rand=0, rng=np.random.default_rng(0))
    pairs = list(zip(i.tolist(), j.tolist(), same.tolist()))
    assert pairs[:3] == [(0, 1, 1.0), (2, 3, 1.0), (4, 5, 1.0)]  # every class-mate pair once
    hard = {a: b for a, b, y in pairs[3:]}
    assert len(pairs) == 3 + 6 and not any(y for _, _, y in pairs[3:])
    assert hard[0] == 4 and hard[4] == 0 and labels[hard[2]] != 1
    i, j, same = in_batch_pairs(emb, labels, hard=0, rand=4, rng=np.random.default_rng(0))
    assert len(i) == 3 + 6 * 4 and (labels[i[3:]] != labels[j[3:]]).all()


def test_in_batch_loss_weighs_positive_and_negative_pairs_half_each():
    import numpy as np
    import torch

    from graspdiagram.learning.cpcvv.siamese import SiameseNet
    from graspdiagram.learning.cpcvv.train import in_batch_loss

    torch.manual_seed(0)
    net = SiameseNet(torch.nn.Linear(6, 5), 5 + 2).eval()
    cnn, colour = torch.randn(6, 6), torch.rand(6, 2)
    labels = np.array([4, 4, 7, 7, 9, 9])
    # Every other-class image as a hard negative: each negative pair is scored from both sides.
    loss, acc_pos, acc_neg = in_batch_loss(net, (cnn, colour), labels, 4, 0, np.random.default_rng(0), "cpu")
    emb = net.embed((cnn, colour))
    pos, neg = [], []
    for i in range(6):
        for j in range(i + 1, 6):
            p = float(torch.sigmoid(net.head(emb[i:i + 1], emb[j:j + 1])))
            (pos if labels[i] == labels[j] else neg).append((p, -np.log(p) if labels[i] == labels[j] else -np.log(1 - p)))
    assert len(pos) == 3 and len(neg) == 12
    expect = 0.5 * np.mean([b for _, b in pos]) + 0.5 * np.mean([b for _, b in neg])
    assert float(loss) == pytest.approx(expect, rel=1e-5)
    assert acc_pos == pytest.approx(np.mean([p > 0.5 for p, _ in pos]))
    assert acc_neg == pytest.approx(np.mean([p < 0.5 for p, _ in neg]))


@pytest.mark.parametrize("pairing", ["random", "in_batch"])
def test_both_pairings_learn_class_identity_from_cached_features(pairing):
    """train_one_net on a made-up view cache whose features carry the class: either pairing
    must tell held-out (validation) classes apart far above 5-way chance."""
    import numpy as np
    import torch
    from types import SimpleNamespace

    from graspdiagram.learning.cpcvv.slots import partition_classes
    from graspdiagram.learning.cpcvv.train import TrainConfig, ViewCache, train_one_net

    rng = np.random.default_rng(0)
    n_classes, images, views, dim = 40, 4, 2, 16
    centres = rng.normal(size=(n_classes, dim))
    labels = np.repeat(np.arange(n_classes), images)
    cnn = centres[labels][:, None, :] + 0.35 * rng.normal(size=(len(labels), views, dim))
    cache = ViewCache((torch.tensor(cnn, dtype=torch.float16), torch.zeros(len(labels), views, 0)),
                      labels, [f"c{i}" for i in range(n_classes)], [""] * len(labels))
    part = partition_classes(cache.class_names, [], 5, 0)
    backbone = SimpleNamespace(feature_dim=dim, make_tail=lambda: torch.nn.Linear(dim, dim))
    cfg = TrainConfig(pairing=pairing, epochs=4, pairs_per_epoch=1024, batch_size=32, val_pairs=200,
                      val_ways=5)
    _, summary = train_one_net(0, part, cache, backbone, cfg, torch.device("cpu"), progress=False)
    assert len(summary["history"]["val_loss"]) == 4
    assert summary["val_oneshot_5way"] > 0.7, summary  # chance: 0.2

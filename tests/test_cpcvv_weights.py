"""Loading CP-CVV weights never unpickles anything; a saved ensemble loads back exactly."""

import json
import os
import pickle
from pathlib import Path

import pytest
import torch

from graspdiagram.errors import ModelFileError
from graspdiagram.learning.cpcvv.backbones import build_backbone, load_state_dict_file
from graspdiagram.learning.cpcvv.siamese import CPCVVEnsemble, SiameseNet
from graspdiagram.learning.cpcvv.weights import CARD_FILE, WEIGHTS_FILE, load_ensemble, save_ensemble


class _Payload:
    """Unpickling this creates a marker file: proof that a pickle was executed."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return (os.makedirs, (str(self.marker),))


def _evil_pickle(path: Path, marker: Path) -> None:
    with open(path, "wb") as fh:
        pickle.dump({"weights": _Payload(marker)}, fh)


def _card(bb, k=2):
    return {"format": "graspdiagram-cpcvv", "version": 1, "k": k,
            "network": {"backbone": bb.name, "freeze": bb.freeze, "backbone_weights": None,
                        "backbone_sha256": bb.weights_sha256, "feature_dim": bb.feature_dim,
                        "input_size": 64, "dropout": 0.3, "colour": "hs_soft"},
            "split": {"slots": [["a"], ["b"]], "test_classes": []}}


@pytest.fixture(scope="module")
def head_only_backbone():
    return build_backbone("efficientnet_lite0", None, 17)  # nets = heads: quick to build


def test_round_trip_gives_identical_outputs(tmp_path, head_only_backbone):
    bb = head_only_backbone
    torch.manual_seed(0)
    nets = [SiameseNet(bb.make_tail(), bb.feature_dim) for _ in range(2)]
    for n in nets:
        n.eval()
    save_ensemble(tmp_path, nets, _card(bb))
    loaded, card = load_ensemble(tmp_path)
    x = torch.randint(0, 255, (3, 3, 64, 64), dtype=torch.uint8)
    ref = CPCVVEnsemble(bb.trunk, nets)
    torch.testing.assert_close(loaded.embeddings(x), ref.embeddings(x))
    e = ref.embeddings(x)
    torch.testing.assert_close(loaded.prob_matrix(e, e), ref.prob_matrix(e, e))
    assert card["k"] == 2


def test_half_storage_halves_the_file_and_loads_as_float32_close_to_the_nets(tmp_path, head_only_backbone):
    bb = head_only_backbone
    torch.manual_seed(0)
    nets = [SiameseNet(bb.make_tail(), bb.feature_dim).eval() for _ in range(2)]
    save_ensemble(tmp_path / "full", nets, _card(bb))
    save_ensemble(tmp_path / "half", nets, _card(bb), half=True)
    full_size = (tmp_path / "full" / WEIGHTS_FILE).stat().st_size
    assert (tmp_path / "half" / WEIGHTS_FILE).stat().st_size < 0.55 * full_size
    loaded, _ = load_ensemble(tmp_path / "half")
    assert all(p.dtype == torch.float32 for p in loaded.parameters())
    x = torch.randint(0, 255, (3, 3, 64, 64), dtype=torch.uint8)
    ref = CPCVVEnsemble(bb.trunk, nets)
    e_ref, e_half = ref.embeddings(x), loaded.embeddings(x)
    torch.testing.assert_close(e_half, e_ref, atol=2e-3, rtol=2e-2)
    p_ref, p_half = ref.prob_matrix(e_ref, e_ref), loaded.prob_matrix(e_half, e_half)
    assert (p_half - p_ref).abs().max() < 0.01
    assert not torch.equal(p_half, p_ref)  # it really was rounded


@pytest.mark.parametrize("colour", ["hsv_hard", "none", "legacy"])
def test_card_names_the_colour_descriptor_the_nets_were_trained_with(tmp_path, colour):
    """Cards name the colour descriptor and loading rebuilds it; cards from before the field
    said only `colour_histogram: true`, which meant the hard HSV bins."""
    bb = build_backbone("efficientnet_lite0", None, 17, "hsv_hard" if colour == "legacy" else colour)
    nets = [SiameseNet(bb.make_tail(), bb.feature_dim).eval() for _ in range(2)]
    card = _card(bb)
    if colour == "legacy":
        del card["network"]["colour"]
        card["network"]["colour_histogram"] = True
    else:
        card["network"]["colour"] = colour
    save_ensemble(tmp_path, nets, card)
    loaded, _ = load_ensemble(tmp_path)
    x = torch.randint(0, 255, (3, 3, 64, 64), dtype=torch.uint8)
    torch.testing.assert_close(loaded.embeddings(x), CPCVVEnsemble(bb.trunk, nets).embeddings(x))
    card["network"]["colour"] = "rainbow"
    (tmp_path / CARD_FILE).write_text(json.dumps(card))
    with pytest.raises(ModelFileError, match="colour descriptor"):
        load_ensemble(tmp_path)


def test_pickle_disguised_as_weights_is_refused_without_running(tmp_path, head_only_backbone):
    marker = tmp_path / "PWNED"
    (tmp_path / CARD_FILE).write_text(json.dumps(_card(head_only_backbone)))
    _evil_pickle(tmp_path / WEIGHTS_FILE, marker)
    with pytest.raises(ModelFileError, match="safetensors"):
        load_ensemble(tmp_path)
    assert not marker.exists()


def test_pickled_backbone_weights_are_refused_without_running(tmp_path):
    marker = tmp_path / "PWNED"
    evil = tmp_path / "convnext_small.pth"
    _evil_pickle(evil, marker)
    with pytest.raises(ModelFileError, match="plain tensors"):
        load_state_dict_file(evil)
    with pytest.raises(ModelFileError):
        build_backbone("convnext_small", str(evil))
    assert not marker.exists()


def test_weights_for_another_backbone_file_are_refused(tmp_path, head_only_backbone):
    nets = [SiameseNet(head_only_backbone.make_tail(), head_only_backbone.feature_dim) for _ in range(2)]
    card = _card(head_only_backbone)
    card["network"]["backbone_sha256"] = "0" * 64
    save_ensemble(tmp_path, nets, card)
    with pytest.raises(ModelFileError, match="SHA-256"):
        load_ensemble(tmp_path)


def test_missing_card_names_the_fix(tmp_path):
    with pytest.raises(ModelFileError) as err:
        load_ensemble(tmp_path)
    assert "train cpcvv" in err.value.fix


def test_shipped_weights_are_safetensors_with_a_card():
    from graspdiagram.learning.cpcvv.weights import default_weights_dir, read_card

    folder = default_weights_dir()
    card = read_card(folder)
    with open(folder / WEIGHTS_FILE, "rb") as fh:
        header_len = int.from_bytes(fh.read(8), "little")
        header = json.loads(fh.read(header_len))  # a safetensors header is plain JSON
    assert header["__metadata__"]["format"] == "graspdiagram-cpcvv"
    assert card["k"] == int(header["__metadata__"]["k"])
    for key in ("command", "data", "split", "validation", "network"):
        assert key in card
    assert card["data"].get("generator_version") is not None and "generator_seed" in card["data"]
    total = sum(p.stat().st_size for p in folder.rglob("*") if p.is_file())
    assert total < 50 * 2**20

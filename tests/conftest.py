"""Test environment: no network, no writes outside a temp dir, shared test data when present."""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from pathlib import Path

import pytest

import graspdiagram  # noqa: F401  (first: keeps triton out of the render processes, see its __init__)

_TMP = Path(tempfile.mkdtemp(prefix="graspdiagram-tests-"))
atexit.register(shutil.rmtree, _TMP, ignore_errors=True)
for var in ("XDG_CACHE_HOME", "XDG_CONFIG_HOME", "XDG_DATA_HOME", "MPLCONFIGDIR"):
    os.environ[var] = str(_TMP / var.lower())
os.environ["HF_HUB_OFFLINE"] = "1"
os.environ["TRANSFORMERS_OFFLINE"] = "1"
os.environ.setdefault("MPLBACKEND", "Agg")

REPO = Path(__file__).resolve().parent.parent
SHARED_DATA = Path(os.environ.get("GRASPDIAGRAM_SHARED_DATA", REPO.parent / "shared" / "data"))


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """../shared/data (test photos); tests that need it skip where it is absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"shared test data not found at {SHARED_DATA} (set GRASPDIAGRAM_SHARED_DATA)")
    return SHARED_DATA


@pytest.fixture(scope="session")
def trained_bar():
    """A grasp network trained briefly on a synthetic bar (shared by the single-demo tests):
    (frame, net, TrainResult, validation crops)."""
    from graspdiagram.learning.grasp_dataset import DatasetConfig, make_crop_set
    from graspdiagram.learning.grasp_train import TrainConfig, train_grasp_net
    from tests.grasp_fixtures import synthetic_frame

    frame = synthetic_frame("bar")
    train = make_crop_set(frame, config=DatasetConfig(positives=1024, negatives=1024), seed=0)
    val = make_crop_set(frame, config=DatasetConfig(positives=384, negatives=384), seed=1)
    net, result = train_grasp_net(train, val, TrainConfig(iterations=200, eval_every=50, seed=0))
    return frame, net, result, val

"""Test environment: no network, no writes outside a temp dir, shared test data when present."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest

import graspdiagram  # noqa: F401  (first: keeps triton out of the render processes, see its __init__)

_TMP = Path(tempfile.mkdtemp(prefix="graspdiagram-tests-"))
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

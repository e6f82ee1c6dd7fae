"""Where things live: shipped models, the default object store, and caches.

The repository's models/ folder sits beside the package (editable install, see Makefile);
GRASPDIAGRAM_MODELS overrides it. Nothing here touches the network.
"""

from __future__ import annotations

import os
from pathlib import Path

from graspdiagram.errors import ModelFileError

PACKAGE_DIR = Path(__file__).resolve().parent
REPO_DIR = PACKAGE_DIR.parent


def models_dir() -> Path:
    """The folder of robot, object and network models."""
    root = Path(os.environ.get("GRASPDIAGRAM_MODELS", REPO_DIR / "models"))
    if not root.is_dir():
        raise ModelFileError(
            f"models folder {root} does not exist",
            "install graspdiagram from its repository (make setup) or set GRASPDIAGRAM_MODELS "
            "to a folder holding robots/, objects/ and weights",
        )
    return root


def model_file(relative: str | os.PathLike) -> Path:
    """A file under models/, with a clear error when it is missing."""
    path = models_dir() / relative
    if not path.exists():
        raise ModelFileError(
            f"model file {path} is missing",
            "restore it from the repository (git checkout -- models/) or pass a path to your own",
        )
    return path


def data_home() -> Path:
    """Per-user data folder (XDG_DATA_HOME/graspdiagram), created on demand."""
    base = Path(os.environ.get("XDG_DATA_HOME", Path.home() / ".local" / "share"))
    path = base / "graspdiagram"
    path.mkdir(parents=True, exist_ok=True)
    return path


def default_store_path() -> Path:
    """The object store used when none is given: GRASPDIAGRAM_STORE or the data folder."""
    env = os.environ.get("GRASPDIAGRAM_STORE")
    return Path(env) if env else data_home() / "objects.db"

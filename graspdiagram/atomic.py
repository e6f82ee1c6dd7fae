"""Writing files so that a crash never leaves half of one: a temporary file beside the target,
then one rename. Every writer in the project goes through here."""

from __future__ import annotations

import json
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import numpy as np


@contextmanager
def replacing(path: str | Path, suffix: str = ".tmp", durable: bool = False) -> Iterator[Path]:
    """Yields a temporary path in the target's folder; when the block ends without an error
    it becomes `path` (mode 0644), otherwise it is removed. `suffix` lets writers that go by
    the file name (cv2, matplotlib) see the right extension; `durable` fsyncs before the rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=suffix)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        if durable:
            with open(tmp, "rb+") as fh:
                os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_bytes(path: str | Path, data: bytes, durable: bool = False) -> Path:
    with replacing(path, durable=durable) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def write_text(path: str | Path, text: str) -> Path:
    with replacing(path) as tmp:
        tmp.write_text(text)
    return Path(path)


def write_json(path: str | Path, payload, indent: int = 2) -> Path:
    """JSON with numpy scalars and arrays turned into plain numbers and lists."""
    return write_text(path, json_text(payload, indent))


def json_text(payload, indent: int = 2) -> str:
    """The text write_json writes (numpy values as plain numbers and lists), newline-terminated."""
    return json.dumps(payload, indent=indent, default=_jsonable) + "\n"


def _jsonable(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")

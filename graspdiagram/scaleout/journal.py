"""Finished rows of a sweep, one file each, so that an interrupted sweep resumes where it stopped.

A journal is a folder (beside the command's JSON report, `<report>.partial/`) with one
subfolder per map: identity.json (the options its rows depend on) and one `<job key>.json`
per finished job, each written atomically, so a crash leaves whole rows or none, never half
of one. A run with other options refuses rows it did not make instead of mixing them in.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from graspdiagram.atomic import json_text, write_json
from graspdiagram.errors import GraspDiagramError

IDENTITY_FILE = "identity.json"


def as_json(value):
    """`value` as it reads back from a journal (numpy numbers as plain ones, tuples as lists),
    so that fresh and resumed rows are the same."""
    return json.loads(json_text(value))


class Journal:
    """The rows kept under `folder` for a run with `identity`."""

    def __init__(self, folder: Path, identity: dict):
        self.folder = Path(folder)
        self.identity = as_json(identity)

    def finished(self, name: str, extra: dict | None = None) -> dict:
        """{job key: row} that map `name` finished before; `extra` is what else its rows depend
        on (e.g. the torch threads a backend gives each job). Starts the map's folder."""
        folder = self.folder / name
        want = as_json({"options": self.identity, "extra": extra or {}})
        rows = {}
        for path in sorted(folder.glob("*.json")):
            if path.name == IDENTITY_FILE:
                continue
            try:
                record = json.loads(path.read_text())
                rows[record["key"]] = record["row"]
            except (OSError, ValueError, KeyError):
                path.unlink(missing_ok=True)  # unreadable: that job runs again
        if rows:
            try:
                found = json.loads((folder / IDENTITY_FILE).read_text())
            except (OSError, ValueError):
                found = None
            if found != want:
                raise GraspDiagramError(
                    f"{self.folder} holds {len(rows)} finished rows of a run with other options ({_changes(found, want)})",
                    f"rerun with that run's options to resume it, or delete {self.folder} to start afresh")
        write_json(folder / IDENTITY_FILE, want, indent=1)
        return rows

    def record(self, name: str, key: str, row) -> None:
        write_json(self.folder / name / f"{key}.json", {"key": key, "row": row}, indent=None)

    def remove(self) -> None:
        """Once the report is written the rows are no longer needed."""
        shutil.rmtree(self.folder, ignore_errors=True)


def _changes(found, want: dict) -> str:
    if not isinstance(found, dict):
        return "its identity.json is missing"
    a, b = _flat(found), _flat(want)
    return ", ".join(f"{k} {a.get(k)!r} -> {b.get(k)!r}" for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k))


def _flat(identity: dict) -> dict:
    return {**{f"--{k}": v for k, v in (identity.get("options") or {}).items()}, **(identity.get("extra") or {})}

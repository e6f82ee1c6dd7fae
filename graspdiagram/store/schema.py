"""The store's SQLite schema, its version, and the migrations between versions.

Identity: PRAGMA application_id holds APPLICATION_ID ("GDOS"), so another program's SQLite file
is recognised as foreign and left alone; PRAGMA user_version holds the schema version.
Each migration runs inside the caller's transaction, so a failed or interrupted migration
leaves the file at its old version.

History:
- v1: `objects` only; the name embedding as raw float32 bytes, the grasp as one JSON text,
  names compared case-sensitively.
- v2: embeddings as .npy (dtype and shape kept), the encoder's id (`embedding_model`), the grasp
  in typed columns, `extra` details, case-insensitive unique names, and the `demonstrations`
  and `cached_arrays` tables.
- v3: `pronunciation`, the name's pronunciation key (graspdiagram.language.pronounce: phonemes
  of the name as heard and of other readings of it), so that a request spelt otherwise by the
  recognizer still finds the object; '' where none was recorded (objects of older stores: the
  key is then made from the name when it is needed). Added as a column: v2 files upgrade in
  place, and their rows keep every value.
"""

from __future__ import annotations

import json
import sqlite3
from typing import Callable

import numpy as np

from graspdiagram.errors import StoreError
from graspdiagram.store import codecs

APPLICATION_ID = 0x47444F53  # "GDOS": graspdiagram object store
SCHEMA_VERSION = 3

# Kept verbatim so tests (and anyone holding an old file) can build a v1 store.
SCHEMA_V1 = """
CREATE TABLE objects (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    name TEXT NOT NULL UNIQUE,
    name_embedding BLOB NOT NULL,
    image_png BLOB NOT NULL,
    mask_png BLOB NOT NULL,
    principal_axis REAL NOT NULL,
    method TEXT NOT NULL,
    hand_landmarks BLOB,
    grasp_json TEXT,
    learned_at REAL NOT NULL
);
"""

_OBJECTS_V2 = """
CREATE TABLE objects (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    name TEXT NOT NULL UNIQUE COLLATE NOCASE,
    name_embedding BLOB NOT NULL,
    embedding_model TEXT NOT NULL DEFAULT '',
    image_png BLOB NOT NULL,
    mask_png BLOB NOT NULL,
    principal_axis REAL NOT NULL,
    method TEXT NOT NULL CHECK (method IN ('imitation', 'single-demo')),
    hand_landmarks BLOB,
    grasp_X_FG BLOB,
    grasp_width REAL,
    grasp_frame TEXT,
    grasp_extra TEXT,
    learned_at REAL NOT NULL,
    extra TEXT NOT NULL DEFAULT '{}'
);
"""

_OTHER_TABLES_V2 = """
CREATE TABLE demonstrations (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    object_name TEXT NOT NULL COLLATE NOCASE,
    arm TEXT NOT NULL,
    X_WHover BLOB NOT NULL,
    X_WGrasp BLOB NOT NULL,
    gripper_width REAL NOT NULL,
    gripper_force REAL NOT NULL,
    hover_png BLOB NOT NULL,
    weights_path TEXT,
    recorded_at REAL NOT NULL,
    extra TEXT NOT NULL DEFAULT '{}'
);
CREATE INDEX demonstrations_by_object ON demonstrations (object_name, arm);
CREATE TABLE cached_arrays (
    object_id INTEGER NOT NULL REFERENCES objects (id) ON DELETE CASCADE,
    key TEXT NOT NULL,
    array BLOB NOT NULL,
    updated_at REAL NOT NULL,
    PRIMARY KEY (object_id, key)
);
"""


_V3_COLUMNS = "ALTER TABLE objects ADD COLUMN pronunciation TEXT NOT NULL DEFAULT ''"


def create_current(conn: sqlite3.Connection) -> None:
    """Builds an empty store at SCHEMA_VERSION (inside the caller's transaction)."""
    _executescript_in_transaction(conn, _OBJECTS_V2 + _OTHER_TABLES_V2 + ";" + _V3_COLUMNS)
    conn.execute(f"PRAGMA application_id = {APPLICATION_ID}")
    conn.execute(f"PRAGMA user_version = {SCHEMA_VERSION}")


def create_v1(conn: sqlite3.Connection) -> None:
    """Builds an empty v1 store (for migration tests and tools)."""
    _executescript_in_transaction(conn, SCHEMA_V1)
    conn.execute(f"PRAGMA application_id = {APPLICATION_ID}")
    conn.execute("PRAGMA user_version = 1")


def _executescript_in_transaction(conn: sqlite3.Connection, script: str) -> None:
    # sqlite3.executescript() would COMMIT first; run statement by statement instead.
    for statement in script.split(";"):
        if statement.strip():
            conn.execute(statement)


def _migrate_v1_to_v2(conn: sqlite3.Connection) -> None:
    rows = conn.execute(
        "SELECT id, name, name_embedding, image_png, mask_png, principal_axis, method, "
        "hand_landmarks, grasp_json, learned_at FROM objects ORDER BY id"
    ).fetchall()
    seen: dict[str, str] = {}
    for row in rows:
        folded = row[1].casefold()
        if folded in seen:
            raise StoreError(
                f"cannot upgrade the store: names {seen[folded]!r} and {row[1]!r} differ only in case",
                "open the file with an older graspdiagram and rename one of them, then retry",
            )
        seen[folded] = row[1]
    conn.execute("ALTER TABLE objects RENAME TO objects_v1")
    _executescript_in_transaction(conn, _OBJECTS_V2)
    for (oid, name, emb_raw, image_png, mask_png, axis, method, hand, grasp_json, learned_at) in rows:
        embedding = np.frombuffer(emb_raw, dtype="<f4").astype(np.float32)
        X_FG = width = frame = grasp_extra = None
        if grasp_json:
            grasp = json.loads(grasp_json)
            X_FG = codecs.encode_array(np.asarray(grasp["X_FG"], dtype=np.float64).reshape(4, 4))
            width = float(grasp["width"])
            frame = str(grasp.get("frame", "object"))
            grasp_extra = codecs.encode_json(grasp.get("extra", {}))
        conn.execute(
            "INSERT INTO objects (id, name, name_embedding, embedding_model, image_png, mask_png, "
            "principal_axis, method, hand_landmarks, grasp_X_FG, grasp_width, grasp_frame, "
            "grasp_extra, learned_at, extra) VALUES (?, ?, ?, '', ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
            (oid, name, codecs.encode_array(embedding), image_png, mask_png, axis, method, hand,
             X_FG, width, frame, grasp_extra, learned_at, codecs.encode_json({"migrated_from": 1})),
        )
    conn.execute("DROP TABLE objects_v1")
    _executescript_in_transaction(conn, _OTHER_TABLES_V2)


def _migrate_v2_to_v3(conn: sqlite3.Connection) -> None:
    conn.execute(_V3_COLUMNS)


# MIGRATIONS[v] upgrades a store at version v to version v + 1.
MIGRATIONS: dict[int, Callable[[sqlite3.Connection], None]] = {1: _migrate_v1_to_v2, 2: _migrate_v2_to_v3}


def migrate(conn: sqlite3.Connection, from_version: int) -> None:
    """Runs every migration from `from_version` to SCHEMA_VERSION (inside the caller's transaction)."""
    for version in range(from_version, SCHEMA_VERSION):
        MIGRATIONS[version](conn)
        conn.execute(f"PRAGMA user_version = {version + 1}")

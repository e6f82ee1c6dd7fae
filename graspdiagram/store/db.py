"""ObjectStore: what the robot has learned, in one SQLite file.

- Every write is one `BEGIN IMMEDIATE ... COMMIT` transaction, so a crash mid-write leaves the
  file as it was; WAL mode lets readers go on while another process writes, and a busy timeout
  plus retries lets two processes share one store.
- A file that is not SQLite, another program's SQLite file, a damaged store, or one made by a
  newer graspdiagram raises StoreError naming the file and the fix; such a file is never changed.
- Objects are independent rows: adding one never alters another (continual learning without
  forgetting).
- Forgetting an object drops its cached arrays and its demonstrations too (the robot forgets
  the object entirely); trained-weights files named by those demonstrations stay on disk, the
  store does not own them.
- Names are unique regardless of case ("Mug" and "mug" are one object). Each keeps the name as
  heard and its pronunciation key (`pronunciations`, `set_pronunciation`; in LearnedObject.extra
  under "pronunciation"); renaming an object drops its key (it no longer says the new name).
- One connection per store, guarded by a lock: safe to share between the threads of one process.
"""

from __future__ import annotations

import sqlite3
import threading
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import numpy as np

from graspdiagram import paths
from graspdiagram.errors import StoreError
from graspdiagram.store import archive, codecs, schema
from graspdiagram.store.rows import (
    DEMO_COLUMNS,
    N_OBJECT_COLUMNS,
    OBJECT_COLUMNS,
    check_pronunciation,
    check_embedding,
    check_name,
    demo_from_row,
    demo_row,
    object_from_row,
    object_row,
)
from graspdiagram.values import Demonstration, LearnedObject

BUSY_TIMEOUT_S = 30.0
BEGIN_RETRIES = 5
_RESTORE_FIX = (
    "the file was not changed; restore the store from an export (graspdiagram objects import "
    "FILE --store NEW.db), or move the file away to start an empty store at that path"
)


class ObjectStore:
    """The learned objects and demonstrations, in an SQLite file (created when missing)."""

    def __init__(self, path: str | Path | None = None, *, busy_timeout_s: float = BUSY_TIMEOUT_S):
        self.path = Path(path).expanduser() if path is not None else paths.default_store_path()
        self._busy_timeout_s = float(busy_timeout_s)
        self._lock = threading.RLock()
        self._conn: sqlite3.Connection | None = None
        self._conn = self._open()

    # ---- opening, identity, migration -------------------------------------------------------

    def _open(self) -> sqlite3.Connection:
        if self.path.is_dir():
            raise StoreError(
                f"store path {self.path} is a folder",
                "pass the path of a store file, e.g. objects.db inside that folder",
            )
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise StoreError(f"cannot create the folder of store {self.path} ({err})",
                             "choose a writable location with --store PATH") from err
        try:
            conn = sqlite3.connect(str(self.path), timeout=self._busy_timeout_s,
                                   isolation_level=None, check_same_thread=False)
        except sqlite3.Error as err:
            raise StoreError(f"cannot open store {self.path} ({err})",
                             "check the path and its permissions") from err
        try:
            self._check_identity_and_prepare(conn)
        except BaseException:
            conn.close()
            raise
        return conn

    def _check_identity_and_prepare(self, conn: sqlite3.Connection) -> None:
        conn.execute(f"PRAGMA busy_timeout = {int(self._busy_timeout_s * 1000)}")
        try:
            app_id, version, n_tables = self._identity(conn)
        except sqlite3.DatabaseError as err:
            if "malformed" in str(err):
                raise StoreError(f"store {self.path} is damaged ({err})", _RESTORE_FIX) from err
            raise StoreError(
                f"{self.path} is not a graspdiagram object store: it is not an SQLite database "
                f"or its header is damaged ({err})",
                "pass the path of a graspdiagram store with --store (this file was not changed); "
                "if it was a store, restore it from an export (graspdiagram objects import)",
            ) from err
        is_empty = app_id == 0 and n_tables == 0
        if not is_empty and app_id != schema.APPLICATION_ID:
            raise StoreError(
                f"{self.path} is an SQLite database of another program (application id "
                f"{app_id:#x}, {n_tables} tables), not a graspdiagram object store",
                "pass the path of a graspdiagram store with --store; this file was not changed",
            )
        if version > schema.SCHEMA_VERSION:
            raise StoreError(
                f"store {self.path} has schema version {version}, newer than this graspdiagram "
                f"understands ({schema.SCHEMA_VERSION})",
                "upgrade graspdiagram to open it; the file was not changed",
            )
        try:
            # Only now, once the file is known to be ours (or empty), may anything be written.
            conn.execute("PRAGMA journal_mode = WAL")
            conn.execute("PRAGMA foreign_keys = ON")
            if not is_empty:
                problems = [row[0] for row in conn.execute("PRAGMA quick_check").fetchall()]
                if problems != ["ok"]:
                    raise StoreError(
                        f"store {self.path} is damaged: {'; '.join(problems[:3])}", _RESTORE_FIX)
        except sqlite3.DatabaseError as err:
            raise StoreError(f"store {self.path} is damaged ({err})", _RESTORE_FIX) from err
        if is_empty or version < schema.SCHEMA_VERSION:
            self._initialise_or_migrate(conn)

    @staticmethod
    def _identity(conn: sqlite3.Connection) -> tuple[int, int, int]:
        app_id = conn.execute("PRAGMA application_id").fetchone()[0]
        version = conn.execute("PRAGMA user_version").fetchone()[0]
        n_tables = conn.execute(
            "SELECT count(*) FROM sqlite_master WHERE type = 'table'").fetchone()[0]
        return app_id, version, n_tables

    def _initialise_or_migrate(self, conn: sqlite3.Connection) -> None:
        try:
            with self._transaction(conn):
                # Re-read under the write lock: another process may have done it meanwhile.
                app_id, version, n_tables = self._identity(conn)
                if app_id == 0 and n_tables == 0:
                    schema.create_current(conn)
                elif version < schema.SCHEMA_VERSION:
                    schema.migrate(conn, version)
        except sqlite3.Error as err:
            raise StoreError(f"cannot initialise or upgrade store {self.path} ({err})",
                             "the file was not changed; check its permissions and retry") from err

    # ---- transactions and error wrapping ----------------------------------------------------

    @contextmanager
    def _transaction(self, conn: sqlite3.Connection | None = None) -> Iterator[sqlite3.Connection]:
        """One write transaction, holding the write lock from its start (BEGIN IMMEDIATE)."""
        with self._lock:
            conn = conn or self._connection()
            self._begin(conn)
            try:
                yield conn
            except BaseException:
                try:
                    conn.execute("ROLLBACK")
                except sqlite3.Error:
                    pass  # the transaction is gone already; nothing was committed
                raise
            else:
                try:
                    conn.execute("COMMIT")
                except sqlite3.Error as err:
                    try:
                        conn.execute("ROLLBACK")
                    except sqlite3.Error:
                        pass
                    raise self._wrap(err) from err

    def _begin(self, conn: sqlite3.Connection) -> None:
        delay = 0.05
        for attempt in range(BEGIN_RETRIES):
            try:
                conn.execute("BEGIN IMMEDIATE")
                return
            except sqlite3.OperationalError as err:
                busy = "locked" in str(err) or "busy" in str(err)
                if not busy:
                    raise self._wrap(err) from err
                if attempt == BEGIN_RETRIES - 1:
                    raise StoreError(
                        f"store {self.path} stayed locked by another process for "
                        f"{BEGIN_RETRIES} x {self._busy_timeout_s:.0f} s",
                        "finish or stop the other graspdiagram process using this store, then retry",
                    ) from err
                time.sleep(delay)
                delay *= 2

    @contextmanager
    def _reading(self) -> Iterator[sqlite3.Connection]:
        with self._lock:
            conn = self._connection()
            try:
                yield conn
            except sqlite3.Error as err:
                raise self._wrap(err) from err

    def _connection(self) -> sqlite3.Connection:
        if self._conn is None:
            raise StoreError(f"store {self.path} is closed", "open a new ObjectStore")
        return self._conn

    def _wrap(self, err: sqlite3.Error) -> StoreError:
        if isinstance(err, sqlite3.DatabaseError) and "malformed" in str(err):
            return StoreError(f"store {self.path} is damaged ({err})", _RESTORE_FIX)
        return StoreError(f"store {self.path}: {err}", "retry; if it persists, check the file")

    @contextmanager
    def _writing(self) -> Iterator[sqlite3.Connection]:
        try:
            with self._transaction() as conn:
                yield conn
        except sqlite3.Error as err:
            raise self._wrap(err) from err

    # ---- objects ----------------------------------------------------------------------------

    def add_object(self, obj: LearnedObject, replace: bool = False) -> int:
        """Stores `obj` and sets obj.id. An existing name (any case) is a StoreError unless
        `replace`, which overwrites that object in place (same id; its cached arrays are dropped,
        its demonstrations kept). A learned_at of 0 is set to now."""
        if not obj.learned_at:
            obj.learned_at = time.time()
        row = object_row(obj)
        with self._writing() as conn:
            obj.id = self._put_object(conn, row, replace)
        return obj.id

    def _put_object(self, conn: sqlite3.Connection, row: tuple, replace: bool) -> int:
        existing = conn.execute("SELECT id, name FROM objects WHERE name = ?", (row[0],)).fetchone()
        if existing and not replace:
            raise StoreError(
                f"store {self.path} already has an object named {existing[1]!r} (id {existing[0]})",
                "choose another name, rename or forget the old one (graspdiagram objects "
                "rename|forget), or replace it (replace=True, --replace)",
            )
        if existing:
            conn.execute("DELETE FROM objects WHERE id = ?", (existing[0],))
            cursor = conn.execute(
                f"INSERT INTO objects ({OBJECT_COLUMNS}) VALUES ({', '.join('?' * N_OBJECT_COLUMNS)})",
                (existing[0], *row))
        else:
            cursor = conn.execute(
                f"INSERT INTO objects ({OBJECT_COLUMNS.removeprefix('id, ')}) "
                f"VALUES ({', '.join('?' * (N_OBJECT_COLUMNS - 1))})", row)
        return int(cursor.lastrowid)

    def get_object(self, name_or_id: str | int) -> LearnedObject:
        """One object by name (any case) or id; a string of digits that is no name is an id."""
        with self._reading() as conn:
            row = self._find_object_row(conn, name_or_id, f"SELECT {OBJECT_COLUMNS} FROM objects")
            if row is None:
                raise self._unknown(conn, name_or_id)
        return object_from_row(row)

    def _find_object_row(self, conn, name_or_id, select: str):
        if isinstance(name_or_id, (int, np.integer)):
            return conn.execute(f"{select} WHERE id = ?", (int(name_or_id),)).fetchone()
        name = str(name_or_id).strip()
        row = conn.execute(f"{select} WHERE name = ?", (name,)).fetchone()
        if row is None and name.isdigit():
            row = conn.execute(f"{select} WHERE id = ?", (int(name),)).fetchone()
        return row

    def _unknown(self, conn, name_or_id) -> StoreError:
        names = [r[0] for r in conn.execute("SELECT name FROM objects ORDER BY id")]
        what = f"id {name_or_id}" if isinstance(name_or_id, (int, np.integer)) else repr(name_or_id)
        return StoreError(
            f"store {self.path} has no object {what}; known objects: "
            + (", ".join(names) if names else "none"),
            "check the name with `graspdiagram objects list`, or teach the object first",
        )

    def list_objects(self) -> list[LearnedObject]:
        with self._reading() as conn:
            rows = conn.execute(f"SELECT {OBJECT_COLUMNS} FROM objects ORDER BY id").fetchall()
        return [object_from_row(row) for row in rows]

    def object_names(self) -> list[str]:
        with self._reading() as conn:
            return [r[0] for r in conn.execute("SELECT name FROM objects ORDER BY id")]

    def name_embeddings(self, embedding_model: str | None = None) -> tuple[list[str], np.ndarray]:
        """(names, (N, D) float32 unit rows) for the semantic match, ordered by id; only the
        rows made by `embedding_model` when given."""
        query = "SELECT name, name_embedding, embedding_model FROM objects"
        params: tuple = ()
        if embedding_model is not None:
            query, params = query + " WHERE embedding_model = ?", (embedding_model,)
        with self._reading() as conn:
            rows = conn.execute(query + " ORDER BY id", params).fetchall()
        if not rows:
            return [], np.zeros((0, 0), np.float32)
        vectors = [codecs.decode_array(r[1]).astype(np.float32).ravel() for r in rows]
        if len({v.shape[0] for v in vectors}) > 1:
            models = sorted({r[2] or "unknown" for r in rows})
            raise StoreError(
                f"store {self.path} holds name embeddings of different sizes (encoders: "
                f"{', '.join(models)})",
                "pass embedding_model= to pick one encoder, or re-encode the names "
                "(graspdiagram objects rename NAME NAME re-encodes one)",
            )
        return [r[0] for r in rows], np.stack(vectors)

    def pronunciations(self) -> dict[str, str]:
        """name -> pronunciation key ('' where none was recorded), for the request match by sound."""
        with self._reading() as conn:
            return {r[0]: r[1] for r in conn.execute("SELECT name, pronunciation FROM objects ORDER BY id")}

    def set_pronunciation(self, name: str, key: str) -> None:
        """Records the pronunciation key of the object `name` (any case)."""
        key = check_pronunciation(key)
        with self._writing() as conn:
            row = self._find_object_row(conn, name, "SELECT id, name FROM objects")
            if row is None:
                raise self._unknown(conn, name)
            conn.execute("UPDATE objects SET pronunciation = ? WHERE id = ?", (key, row[0]))

    def rename_object(self, old: str, new: str, new_embedding: np.ndarray | None = None,
                      embedding_model: str | None = None) -> None:
        """Renames an object (and its demonstrations). The name embedding is replaced by
        `new_embedding` when given; otherwise the old one stays (the caller's choice)."""
        new = check_name(new)
        emb_blob = None
        if new_embedding is not None:
            emb_blob = codecs.encode_array(check_embedding(new_embedding))
        with self._writing() as conn:
            row = self._find_object_row(conn, old, "SELECT id, name FROM objects")
            old_name = row[1] if row else str(old).strip()
            n_demos = conn.execute("SELECT count(*) FROM demonstrations WHERE object_name = ?",
                                   (old_name,)).fetchone()[0]
            if row is None and n_demos == 0:
                raise self._unknown(conn, old)
            clash = conn.execute("SELECT id, name FROM objects WHERE name = ?", (new,)).fetchone()
            if clash and (row is None or clash[0] != row[0]):
                raise StoreError(f"store {self.path} already has an object named {clash[1]!r}",
                                 "choose another new name, or forget that object first")
            if row is not None:
                conn.execute("UPDATE objects SET pronunciation = CASE WHEN name = ? THEN pronunciation ELSE '' END, "
                             "name = ? WHERE id = ?", (new, new, row[0]))
                if emb_blob is not None:
                    conn.execute("UPDATE objects SET name_embedding = ? WHERE id = ?",
                                 (emb_blob, row[0]))
                if embedding_model is not None:
                    conn.execute("UPDATE objects SET embedding_model = ? WHERE id = ?",
                                 (embedding_model, row[0]))
            conn.execute("UPDATE demonstrations SET object_name = ? WHERE object_name = ?",
                         (new, old_name))

    def forget_object(self, name_or_id: str | int) -> None:
        """Deletes the object, its cached arrays and its demonstrations (by name). A name with
        demonstrations but no learned object forgets those demonstrations."""
        with self._writing() as conn:
            row = self._find_object_row(conn, name_or_id, "SELECT id, name FROM objects")
            name = row[1] if row else str(name_or_id).strip()
            n_demos = conn.execute("SELECT count(*) FROM demonstrations WHERE object_name = ?",
                                   (name,)).fetchone()[0]
            if row is None and (n_demos == 0 or isinstance(name_or_id, (int, np.integer))):
                raise self._unknown(conn, name_or_id)
            if row is not None:
                conn.execute("DELETE FROM objects WHERE id = ?", (row[0],))
            conn.execute("DELETE FROM demonstrations WHERE object_name = ?", (name,))

    # ---- demonstrations ---------------------------------------------------------------------

    def add_demonstration(self, demo: Demonstration) -> int:
        """Stores `demo` (its object need not be a learned object yet) and sets demo.id.
        A recorded_at of 0 is set to now."""
        if not demo.recorded_at:
            demo.recorded_at = time.time()
        row = demo_row(demo)
        with self._writing() as conn:
            demo.id = self._put_demonstration(conn, row)
        return demo.id

    @staticmethod
    def _put_demonstration(conn: sqlite3.Connection, row: tuple) -> int:
        cursor = conn.execute(
            f"INSERT INTO demonstrations ({DEMO_COLUMNS.removeprefix('id, ')}) "
            f"VALUES ({', '.join('?' * 10)})", row)
        return int(cursor.lastrowid)

    def get_demonstration(self, demo_id: int) -> Demonstration:
        with self._reading() as conn:
            row = conn.execute(f"SELECT {DEMO_COLUMNS} FROM demonstrations WHERE id = ?",
                               (int(demo_id),)).fetchone()
            if row is None:
                ids = [r[0] for r in conn.execute("SELECT id FROM demonstrations ORDER BY id")]
                raise StoreError(
                    f"store {self.path} has no demonstration {demo_id}; stored ids: "
                    + (", ".join(map(str, ids)) if ids else "none"),
                    "list them with graspdiagram objects show NAME",
                )
        return demo_from_row(row)

    def list_demonstrations(self, object_name: str | None = None,
                            arm: str | None = None) -> list[Demonstration]:
        clauses, params = [], []
        if object_name is not None:
            clauses.append("object_name = ?")
            params.append(object_name.strip())
        if arm is not None:
            clauses.append("arm = ?")
            params.append(arm)
        where = (" WHERE " + " AND ".join(clauses)) if clauses else ""
        with self._reading() as conn:
            rows = conn.execute(f"SELECT {DEMO_COLUMNS} FROM demonstrations{where} ORDER BY id",
                                params).fetchall()
        return [demo_from_row(row) for row in rows]

    def set_demonstration_weights(self, demo_id: int, weights_path: str) -> None:
        """Records the trained weights of a demonstration (stored as an absolute path)."""
        resolved = str(Path(weights_path).expanduser().resolve())
        with self._writing() as conn:
            cursor = conn.execute("UPDATE demonstrations SET weights_path = ? WHERE id = ?",
                                  (resolved, int(demo_id)))
            if cursor.rowcount == 0:
                raise StoreError(f"store {self.path} has no demonstration {demo_id}",
                                 "pass the id returned by add_demonstration")

    # ---- cached arrays (recomputable per-object results, e.g. matcher features) -------------

    def get_cached_array(self, object_id: int, key: str) -> np.ndarray | None:
        with self._reading() as conn:
            row = conn.execute("SELECT array FROM cached_arrays WHERE object_id = ? AND key = ?",
                               (int(object_id), key)).fetchone()
        return None if row is None else codecs.decode_array(row[0])

    def set_cached_array(self, object_id: int, key: str, array: np.ndarray) -> None:
        if not key:
            raise StoreError("a cache key must be a non-empty string",
                             "key the array by what made it, e.g. the weights' hash")
        blob = codecs.encode_array(array)
        with self._writing() as conn:
            if conn.execute("SELECT 1 FROM objects WHERE id = ?", (int(object_id),)).fetchone() is None:
                raise self._unknown(conn, int(object_id))
            conn.execute(
                "INSERT OR REPLACE INTO cached_arrays (object_id, key, array, updated_at) "
                "VALUES (?, ?, ?, ?)", (int(object_id), key, blob, time.time()))

    def _snapshot(self) -> tuple[list[LearnedObject], list[Demonstration]]:
        """Every object and demonstration as of one moment (one read transaction)."""
        with self._reading() as conn:
            conn.execute("BEGIN")
            try:
                objects = conn.execute(f"SELECT {OBJECT_COLUMNS} FROM objects ORDER BY id").fetchall()
                demos = conn.execute(f"SELECT {DEMO_COLUMNS} FROM demonstrations ORDER BY id").fetchall()
            finally:
                conn.execute("COMMIT")
        return [object_from_row(r) for r in objects], [demo_from_row(r) for r in demos]

    # ---- export / import --------------------------------------------------------------------

    def export(self, path: str | Path) -> None:
        """Writes every object and demonstration (and bundled weights) to one zip file,
        atomically. Cached arrays are left out (they are recomputed)."""
        archive.export_store(self, Path(path))

    def import_from(self, path: str | Path, replace: bool = False) -> list[str]:
        """Adds the objects and demonstrations of an export, all or nothing; returns the
        object names. A name already here is a StoreError unless `replace`."""
        return archive.import_archive(self, Path(path), replace=replace)

    # ---- lifetime ---------------------------------------------------------------------------

    def close(self) -> None:
        with self._lock:
            if self._conn is not None:
                self._conn.close()
                self._conn = None

    def __enter__(self) -> "ObjectStore":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"ObjectStore({str(self.path)!r})"

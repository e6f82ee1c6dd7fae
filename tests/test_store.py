"""The object store: round trips, crash safety, concurrency, bad files, migration, archives."""

from __future__ import annotations

import dataclasses
import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
import threading
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from graspdiagram.errors import StoreError
from graspdiagram.store import ObjectStore, schema
from graspdiagram.values import Demonstration, LearnedObject, ParallelGrasp

REPO = Path(__file__).resolve().parent.parent


def make_object(name: str, seed: int, with_grasp: bool = True) -> LearnedObject:
    rng = np.random.default_rng(seed)
    h, w = 20 + seed % 7, 30 + seed % 5
    embedding = rng.normal(size=384).astype(np.float32)
    X_FG = np.eye(4)
    X_FG[:3, 3] = rng.normal(size=3)
    return LearnedObject(
        name=name,
        name_embedding=embedding / np.linalg.norm(embedding),
        image_rgb=rng.integers(0, 256, size=(h, w, 3), dtype=np.uint8),
        mask=rng.random((h, w)) > 0.5,
        principal_axis=float(rng.uniform(-1.5, 1.5)),
        method="imitation",
        hand_landmarks_O=rng.normal(size=(21, 3)) if with_grasp else None,
        grasp=ParallelGrasp(X_FG=X_FG, width=0.031, frame="object",
                            extra={"score": 0.9}) if with_grasp else None,
        learned_at=1.7e9 + seed,
        embedding_model="all-MiniLM-L6-v2",
        extra={"source": "test", "n": seed, "nested": {"a": [1, 2.5]}},
    )


def make_demo(name: str, seed: int, arm: str = "panda") -> Demonstration:
    rng = np.random.default_rng(100 + seed)
    X1, X2 = np.eye(4), np.eye(4)
    X1[:3, 3], X2[:3, 3] = rng.normal(size=3), rng.normal(size=3)
    return Demonstration(
        object_name=name, arm=arm, X_WHover=X1, X_WGrasp=X2, gripper_width=0.02 + seed * 1e-3,
        gripper_force=40.0, hover_rgb=rng.integers(0, 256, size=(24, 32, 3), dtype=np.uint8),
        weights_path=None, recorded_at=1.7e9 + seed, extra={"camera": "wrist"},
    )


def assert_records_equal(a, b) -> None:
    assert type(a) is type(b)
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            assert x.dtype == y.dtype and x.shape == y.shape, f.name
            np.testing.assert_array_equal(x, y, err_msg=f.name)
        elif isinstance(x, ParallelGrasp):
            np.testing.assert_array_equal(x.X_FG, y.X_FG)
            assert (x.width, x.frame, x.extra) == (y.width, y.frame, y.extra)
        else:
            assert x == y, f.name


def run_python(code: str, *args: str) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.Popen([sys.executable, "-c", textwrap.dedent(code), *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.fixture
def store_path(tmp_path) -> Path:
    return tmp_path / "objects.db"


# ---- round trips -------------------------------------------------------------------------------


def test_round_trip_of_every_field(store_path):
    obj, bare, demo = make_object("red mug", 1), make_object("spoon", 2, with_grasp=False), make_demo("red mug", 1)
    with ObjectStore(store_path) as store:
        assert store.add_object(obj) == obj.id == 1
        store.add_object(bare)
        store.add_demonstration(demo)
        assert demo.id is not None
    with ObjectStore(store_path) as store:  # reopened: nothing lives only in memory
        assert_records_equal(store.get_object("red mug"), obj)
        assert_records_equal(store.get_object("RED MUG"), obj)
        assert_records_equal(store.get_object(obj.id), obj)
        assert_records_equal(store.get_object(str(bare.id)), bare)
        assert_records_equal(store.get_demonstration(demo.id), demo)
        assert [o.name for o in store.list_objects()] == ["red mug", "spoon"]
        assert store.object_names() == ["red mug", "spoon"]
        names, E = store.name_embeddings()
        assert names == ["red mug", "spoon"] and E.shape == (2, 384) and E.dtype == np.float32
        np.testing.assert_array_equal(E[1], bare.name_embedding)
        assert store.name_embeddings("other-encoder")[0] == []


def test_unset_times_are_set_to_now(store_path):
    obj, demo = make_object("cup", 3), make_demo("cup", 3)
    obj.learned_at = demo.recorded_at = 0.0
    before = time.time()
    with ObjectStore(store_path) as store:
        store.add_object(obj)
        store.add_demonstration(demo)
        assert store.get_object("cup").learned_at >= before
        assert store.get_demonstration(demo.id).recorded_at >= before


def test_bad_records_are_refused_and_nothing_written(store_path):
    with ObjectStore(store_path) as store:
        bad = make_object("x", 4)
        bad.mask = bad.mask[:-1]
        with pytest.raises(StoreError, match="differ in size"):
            store.add_object(bad)
        bad = make_object("x", 4)
        bad.extra = {"array": np.zeros(2)}
        with pytest.raises(StoreError, match="JSON"):
            store.add_object(bad)
        bad = make_object("  ", 4)
        with pytest.raises(StoreError, match="empty"):
            store.add_object(bad)
        bad_demo = make_demo("x", 4)
        bad_demo.X_WGrasp = np.eye(3)
        with pytest.raises(StoreError, match="X_WGrasp"):
            store.add_demonstration(bad_demo)
        assert store.object_names() == [] and store.list_demonstrations() == []


def test_empty_store(store_path):
    with ObjectStore(store_path) as store:
        names, E = store.name_embeddings()
        assert names == [] and E.shape[0] == 0
        assert store.list_objects() == []
        with pytest.raises(StoreError, match="known objects: none"):
            store.get_object("toy")


def test_default_path_comes_from_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("GRASPDIAGRAM_STORE", str(tmp_path / "env" / "store.db"))
    with ObjectStore() as store:
        assert store.path == tmp_path / "env" / "store.db"
        store.add_object(make_object("toy", 5))
    assert (tmp_path / "env" / "store.db").is_file()


def test_wal_mode_and_identity(store_path):
    ObjectStore(store_path).close()
    conn = sqlite3.connect(store_path)
    assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert conn.execute("PRAGMA application_id").fetchone()[0] == schema.APPLICATION_ID
    assert conn.execute("PRAGMA user_version").fetchone()[0] == schema.SCHEMA_VERSION
    conn.close()


# ---- objects are independent; replace, rename, forget, caches ---------------------------------


def test_adding_and_replacing_never_alters_other_objects(store_path):
    with ObjectStore(store_path) as store:
        first = make_object("screwdriver", 6)
        store.add_object(first)
        store.add_demonstration(make_demo("screwdriver", 6))
        for i in range(5):
            store.add_object(make_object(f"object {i}", 10 + i))
        assert_records_equal(store.get_object("screwdriver"), first)

        with pytest.raises(StoreError, match="already has an object named 'screwdriver'"):
            store.add_object(make_object("Screwdriver", 7))
        store.set_cached_array(first.id, "features", np.arange(3.0))
        replacement = make_object("Screwdriver", 7)
        assert store.add_object(replacement, replace=True) == first.id  # same id, new content
        assert_records_equal(store.get_object(first.id), replacement)
        assert store.get_cached_array(first.id, "features") is None  # stale features dropped
        assert len(store.list_demonstrations("screwdriver")) == 1  # demonstrations kept
        for i in range(5):
            assert_records_equal(store.get_object(f"object {i}"), _with_id(make_object(f"object {i}", 10 + i), i + 2))


def _with_id(obj: LearnedObject, oid: int) -> LearnedObject:
    obj.id = oid
    return obj


def test_unknown_object_lists_known_names(store_path):
    with ObjectStore(store_path) as store:
        store.add_object(make_object("toy", 1))
        store.add_object(make_object("spoon", 2))
        with pytest.raises(StoreError) as err:
            store.get_object("ladle")
        assert "known objects: toy, spoon" in str(err.value) and err.value.fix
        with pytest.raises(StoreError, match="no object id 99"):
            store.get_object(99)


def test_rename(store_path):
    with ObjectStore(store_path) as store:
        store.add_object(make_object("mug", 1))
        store.add_object(make_object("toy", 2))
        store.add_demonstration(make_demo("mug", 1))
        new_embedding = np.full(384, 1 / np.sqrt(384), np.float32)
        store.rename_object("MUG", "coffee cup", new_embedding=new_embedding, embedding_model="enc-2")
        cup = store.get_object("coffee cup")
        np.testing.assert_array_equal(cup.name_embedding, new_embedding)
        assert cup.embedding_model == "enc-2" and cup.id == 1
        assert [d.object_name for d in store.list_demonstrations()] == ["coffee cup"]
        assert store.list_demonstrations("mug") == []
        with pytest.raises(StoreError, match="no object 'mug'"):
            store.get_object("mug")
        with pytest.raises(StoreError, match="already has an object named 'toy'"):
            store.rename_object("coffee cup", "Toy")
        old_embedding = store.get_object("toy").name_embedding
        store.rename_object("toy", "Toy")  # a change of case is allowed; embedding kept
        assert store.object_names() == ["coffee cup", "Toy"]
        np.testing.assert_array_equal(store.get_object("toy").name_embedding, old_embedding)
        with pytest.raises(StoreError, match="no object 'ladle'"):
            store.rename_object("ladle", "spoon")


def test_forget_drops_object_caches_and_demonstrations(store_path):
    with ObjectStore(store_path) as store:
        store.add_object(make_object("mug", 1))
        toy = make_object("toy", 2)
        store.add_object(toy)
        store.add_demonstration(make_demo("mug", 1))
        store.add_demonstration(make_demo("toy", 2))
        store.set_cached_array(1, "k", np.ones(2))
        store.forget_object("mug")
        assert store.object_names() == ["toy"]
        assert [d.object_name for d in store.list_demonstrations()] == ["toy"]
        n_cache = store._conn.execute("SELECT count(*) FROM cached_arrays").fetchone()[0]
        assert n_cache == 0
        assert_records_equal(store.get_object("toy"), toy)
        with pytest.raises(StoreError, match="no object 'mug'"):
            store.forget_object("mug")
        # A name with demonstrations only (single-demo before registration) can be forgotten too.
        store.add_demonstration(make_demo("bolt", 3))
        store.forget_object("bolt")
        assert store.list_demonstrations("bolt") == []


def test_cached_arrays(store_path):
    with ObjectStore(store_path) as store:
        store.add_object(make_object("mug", 1))
        assert store.get_cached_array(1, "matcher:abc") is None
        features = np.random.default_rng(0).normal(size=(5, 1280)).astype(np.float16)
        store.set_cached_array(1, "matcher:abc", features)
        got = store.get_cached_array(1, "matcher:abc")
        assert got.dtype == np.float16 and np.array_equal(got, features)
        store.set_cached_array(1, "matcher:abc", np.zeros(2))
        assert store.get_cached_array(1, "matcher:abc").shape == (2,)
        with pytest.raises(StoreError, match="no object id 7"):
            store.set_cached_array(7, "k", np.zeros(1))
        with pytest.raises(StoreError, match="Python objects"):
            store.set_cached_array(1, "k", np.array([{}], dtype=object))


def test_demonstrations_filter_and_weights(store_path, tmp_path):
    with ObjectStore(store_path) as store:
        a = store.add_demonstration(make_demo("mug", 1, "panda"))
        store.add_demonstration(make_demo("mug", 2, "gen3"))
        store.add_demonstration(make_demo("toy", 3, "panda"))
        assert len(store.list_demonstrations()) == 3
        assert [d.arm for d in store.list_demonstrations("MUG")] == ["panda", "gen3"]
        assert [d.object_name for d in store.list_demonstrations(arm="panda")] == ["mug", "toy"]
        assert len(store.list_demonstrations("mug", "gen3")) == 1
        store.set_demonstration_weights(a, str(tmp_path / "w.safetensors"))
        assert store.get_demonstration(a).weights_path == str((tmp_path / "w.safetensors").resolve())
        with pytest.raises(StoreError, match="no demonstration 42"):
            store.get_demonstration(42)
        with pytest.raises(StoreError, match="no demonstration 42"):
            store.set_demonstration_weights(42, "w")


def test_threads_share_one_store(store_path):
    with ObjectStore(store_path) as store:
        errors = []

        def work(k):
            try:
                for i in range(5):
                    store.add_object(make_object(f"t{k}-{i}", 10 * k + i, with_grasp=False))
                    store.list_objects()
            except Exception as err:  # pragma: no cover - reported below
                errors.append(err)

        threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert errors == [] and len(store.object_names()) == 20


def test_closed_store_raises(store_path):
    store = ObjectStore(store_path)
    store.close()
    store.close()
    with pytest.raises(StoreError, match="closed"):
        store.object_names()


# ---- crash safety and concurrent processes ----------------------------------------------------


_HANG_INSIDE_REPLACE = """
import sys, time
import numpy as np
sys.path.insert(0, sys.argv[2])
from tests.test_store import make_object
from graspdiagram.store import ObjectStore

class HangOnInsert:
    # Passes statements to SQLite, but stops for good after the DELETE of a replace,
    # at the INSERT that would write the new row: the parent kills us there.
    def __init__(self, conn):
        self.conn = conn
    def execute(self, sql, *args):
        if sql.startswith("INSERT INTO objects"):
            print("inside-transaction", flush=True)
            time.sleep(600)
        return self.conn.execute(sql, *args)
    def close(self):
        self.conn.close()

store = ObjectStore(sys.argv[1])
store._conn = HangOnInsert(store._conn)
store.add_object(make_object("mug", 99), replace=True)
"""


def test_writer_killed_mid_transaction_leaves_store_as_it_was(store_path):
    original = make_object("mug", 1)
    with ObjectStore(store_path) as store:
        store.add_object(original)
        store.add_object(make_object("toy", 2))
    writer = run_python(_HANG_INSIDE_REPLACE, str(store_path), str(REPO))
    try:
        line = writer.stdout.readline()
        assert line.strip() == "inside-transaction", writer.stderr.read()
        # The old row is deleted inside the open transaction; a reader must still see it.
        with ObjectStore(store_path) as reader:
            assert_records_equal(reader.get_object("mug"), original)
        writer.send_signal(signal.SIGKILL)
    finally:
        writer.kill()
        writer.wait()
    with ObjectStore(store_path) as store:
        assert_records_equal(store.get_object("mug"), original)
        assert store.object_names() == ["mug", "toy"]
        store.add_object(make_object("spoon", 3))  # the lock died with the writer
        assert store._conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"


_WRITE_FOREVER = """
import sys
sys.path.insert(0, sys.argv[2])
from tests.test_store import make_object
from graspdiagram.store import ObjectStore
store = ObjectStore(sys.argv[1])
for i in range(100000):
    store.add_object(make_object(f"obj {i}", i))
    if i == 3:
        print("writing", flush=True)
"""


def test_writer_killed_at_a_random_moment_leaves_only_complete_objects(store_path):
    ObjectStore(store_path).close()
    writer = run_python(_WRITE_FOREVER, str(store_path), str(REPO))
    try:
        assert writer.stdout.readline().strip() == "writing", writer.stderr.read()
        time.sleep(0.37)
        writer.send_signal(signal.SIGKILL)
    finally:
        writer.kill()
        writer.wait()
    with ObjectStore(store_path) as store:
        assert store._conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        objects = store.list_objects()
        assert len(objects) >= 4
        assert [o.name for o in objects] == [f"obj {i}" for i in range(len(objects))]
        for i, obj in enumerate(objects):
            assert_records_equal(obj, _with_id(make_object(f"obj {i}", i), i + 1))


_WRITE_N = """
import sys
sys.path.insert(0, sys.argv[2])
from tests.test_store import make_demo, make_object
from graspdiagram.store import ObjectStore
k = int(sys.argv[3])
with ObjectStore(sys.argv[1]) as store:
    for i in range(12):
        store.add_object(make_object(f"p{k} obj {i}", 100 * k + i))
        store.add_demonstration(make_demo(f"p{k} obj {i}", i))
        store.list_objects()
print("done", flush=True)
"""


def test_concurrent_writer_processes_do_not_corrupt_the_store(store_path):
    # Three processes open the same missing file at once: creation, too, must be race-free.
    writers = [run_python(_WRITE_N, str(store_path), str(REPO), str(k)) for k in range(3)]
    for w in writers:
        out, err = w.communicate(timeout=120)
        assert w.returncode == 0 and out.strip() == "done", err
    with ObjectStore(store_path) as store:
        assert store._conn.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        names = store.object_names()
        assert sorted(names) == sorted(f"p{k} obj {i}" for k in range(3) for i in range(12))
        assert len(store.list_demonstrations()) == 36
        for k in range(3):
            got = store.get_object(f"p{k} obj 5")
            np.testing.assert_array_equal(got.image_rgb, make_object("x", 100 * k + 5).image_rgb)


# ---- corrupt and foreign files ----------------------------------------------------------------


def test_non_sqlite_file_is_refused_and_left_untouched(tmp_path):
    path = tmp_path / "notes.db"
    path.write_text("these are my notes, not a database\n" * 50)
    before = path.read_bytes()
    with pytest.raises(StoreError) as err:
        ObjectStore(path)
    assert str(path) in err.value.problem and "not an SQLite database" in err.value.problem
    assert err.value.fix
    assert path.read_bytes() == before
    assert not Path(str(path) + "-wal").exists()


def test_foreign_sqlite_file_is_refused_and_left_untouched(tmp_path):
    path = tmp_path / "other.sqlite"
    conn = sqlite3.connect(path)
    conn.execute("CREATE TABLE objects (id INTEGER, name TEXT)")
    conn.execute("INSERT INTO objects VALUES (1, 'precious')")
    conn.commit()
    conn.close()
    before = path.read_bytes()
    with pytest.raises(StoreError, match="another program") as err:
        ObjectStore(path)
    assert str(path) in err.value.problem
    assert path.read_bytes() == before
    conn = sqlite3.connect(path)
    assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "delete"  # not switched to WAL
    conn.close()


def _filled_store(path: Path, n: int = 6) -> None:
    with ObjectStore(path) as store:
        for i in range(n):
            store.add_object(make_object(f"o{i}", i))
    assert not Path(str(path) + "-wal").exists()  # checkpointed: everything is in the main file


def test_damaged_store_pages_are_reported(store_path):
    _filled_store(store_path)
    data = bytearray(store_path.read_bytes())
    page = int.from_bytes(data[16:18], "big")
    n_pages = len(data) // page
    rng = np.random.default_rng(0)
    for p in range(1, n_pages):  # garble the start of every page but the header page
        data[p * page: p * page + 64] = rng.integers(0, 256, 64, dtype=np.uint8).tobytes()
    store_path.write_bytes(bytes(data))
    with pytest.raises(StoreError, match="damaged") as err:
        with ObjectStore(store_path) as store:
            store.list_objects()
    assert str(store_path) in err.value.problem and "export" in err.value.fix


def test_damaged_header_and_truncation_are_reported(tmp_path):
    header = tmp_path / "header.db"
    _filled_store(header)
    data = bytearray(header.read_bytes())
    data[0:16] = b"garbage garbage!"
    header.write_bytes(bytes(data))
    with pytest.raises(StoreError, match="not an SQLite database"):
        ObjectStore(header)

    truncated = tmp_path / "truncated.db"
    _filled_store(truncated, n=12)
    data = truncated.read_bytes()
    truncated.write_bytes(data[: len(data) // 3])
    with pytest.raises(StoreError, match="damaged|not an SQLite"):
        with ObjectStore(truncated) as store:
            store.list_objects()


def test_newer_schema_and_folder_are_refused(tmp_path):
    path = tmp_path / "future.db"
    ObjectStore(path).close()
    conn = sqlite3.connect(path)
    conn.execute(f"PRAGMA user_version = {schema.SCHEMA_VERSION + 1}")
    conn.close()
    with pytest.raises(StoreError, match="newer than this graspdiagram"):
        ObjectStore(path)
    with pytest.raises(StoreError, match="is a folder"):
        ObjectStore(tmp_path)


# ---- migration --------------------------------------------------------------------------------


def _write_v1_store(path: Path, names: list[str]) -> list[LearnedObject]:
    """A store as graspdiagram's v1 schema wrote it (raw float32 embeddings, grasp as JSON)."""
    import json

    from graspdiagram.store import codecs

    conn = sqlite3.connect(path, isolation_level=None)
    conn.execute("BEGIN")
    schema.create_v1(conn)
    objects = []
    for i, name in enumerate(names):
        obj = make_object(name, i, with_grasp=(i % 2 == 0))
        grasp_json = None
        if obj.grasp is not None:
            grasp_json = json.dumps({"X_FG": obj.grasp.X_FG.tolist(), "width": obj.grasp.width,
                                     "frame": obj.grasp.frame})
        conn.execute(
            "INSERT INTO objects (name, name_embedding, image_png, mask_png, principal_axis, method, "
            "hand_landmarks, grasp_json, learned_at) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
            (name, obj.name_embedding.astype("<f4").tobytes(), codecs.encode_rgb_png(obj.image_rgb),
             codecs.encode_mask_png(obj.mask), obj.principal_axis, obj.method,
             None if obj.hand_landmarks_O is None else codecs.encode_array(obj.hand_landmarks_O),
             grasp_json, obj.learned_at))
        objects.append(obj)
    conn.execute("COMMIT")
    conn.close()
    return objects


def test_migration_from_v1(store_path):
    originals = _write_v1_store(store_path, ["screwdriver", "toy", "spoon"])
    with ObjectStore(store_path) as store:
        assert store._conn.execute("PRAGMA user_version").fetchone()[0] == schema.SCHEMA_VERSION
        for i, original in enumerate(originals):
            got = store.get_object(original.name)
            assert got.id == i + 1 and got.embedding_model == ""
            assert got.extra == {"migrated_from": 1}
            np.testing.assert_array_equal(got.name_embedding, original.name_embedding)
            np.testing.assert_array_equal(got.image_rgb, original.image_rgb)
            np.testing.assert_array_equal(got.mask, original.mask)
            assert got.principal_axis == original.principal_axis
            if original.grasp is None:
                assert got.grasp is None and got.hand_landmarks_O is None
            else:
                np.testing.assert_array_equal(got.grasp.X_FG, original.grasp.X_FG)
                assert got.grasp.width == original.grasp.width
                np.testing.assert_array_equal(got.hand_landmarks_O, original.hand_landmarks_O)
        # v2 features work on the upgraded file.
        assert store.add_object(make_object("mug", 9)) == 4
        store.add_demonstration(make_demo("mug", 9))
        store.set_cached_array(1, "k", np.ones(3))
        with pytest.raises(StoreError, match="already has"):
            store.add_object(make_object("TOY", 10))  # v2 names are case-insensitive


def test_failed_migration_leaves_the_v1_file_as_it_was(store_path):
    _write_v1_store(store_path, ["Mug", "mug"])  # legal in v1, a clash in v2
    with pytest.raises(StoreError, match="differ only in case"):
        ObjectStore(store_path)
    conn = sqlite3.connect(store_path)
    assert conn.execute("PRAGMA user_version").fetchone()[0] == 1
    assert [r[0] for r in conn.execute("SELECT name FROM objects ORDER BY id")] == ["Mug", "mug"]
    conn.close()


# ---- export / import --------------------------------------------------------------------------


def test_export_import_round_trip_with_weights(tmp_path):
    weights = tmp_path / "mug.safetensors"
    weights.write_bytes(b"\x08\x00\x00\x00\x00\x00\x00\x00{}      ")
    source = ObjectStore(tmp_path / "a.db")
    objs = [make_object("mug", 1), make_object("toy", 2, with_grasp=False)]
    for obj in objs:
        source.add_object(obj)
    demo = make_demo("mug", 1)
    source.add_demonstration(demo)
    source.set_demonstration_weights(demo.id, str(weights))
    source.add_demonstration(make_demo("bolt", 2, "gen3"))  # demonstration-only object
    archive = tmp_path / "out" / "objects.zip"
    source.export(archive)
    assert sorted(p.name for p in archive.parent.iterdir()) == ["objects.zip"]  # no temp left

    with ObjectStore(tmp_path / "b.db") as target:
        target.add_object(make_object("ladle", 5))
        assert target.import_from(archive) == ["mug", "toy"]
        assert target.object_names() == ["ladle", "mug", "toy"]
        for obj in objs:
            got = target.get_object(obj.name)
            assert_records_equal(got, _with_id(dataclasses.replace(obj), got.id))
        demos = target.list_demonstrations()
        assert [d.object_name for d in demos] == ["mug", "bolt"]
        copied = Path(demos[0].weights_path)
        assert copied.parent == tmp_path / "b-weights" and copied.read_bytes() == weights.read_bytes()
        np.testing.assert_array_equal(demos[0].hover_rgb, demo.hover_rgb)

        # Again: every name clashes; nothing changes without replace.
        before = (target.object_names(), len(target.list_demonstrations()))
        with pytest.raises(StoreError, match="nothing was imported"):
            target.import_from(archive)
        assert (target.object_names(), len(target.list_demonstrations())) == before
        assert target.import_from(archive, replace=True) == ["mug", "toy"]
        assert len(target.list_demonstrations()) == 2  # replaced, not duplicated
    source.close()


def test_import_of_bad_files(tmp_path):
    with ObjectStore(tmp_path / "s.db") as store:
        with pytest.raises(StoreError, match="does not exist"):
            store.import_from(tmp_path / "missing.zip")
        text = tmp_path / "notes.zip"
        text.write_text("hello")
        with pytest.raises(StoreError, match="not a zip file"):
            store.import_from(text)
        other = tmp_path / "other.zip"
        with zipfile.ZipFile(other, "w") as zf:
            zf.writestr("manifest.json", '{"format": "something-else"}')
        with pytest.raises(StoreError, match="not a graspdiagram export"):
            store.import_from(other)
        broken = tmp_path / "broken.zip"
        store.add_object(make_object("mug", 1))
        store.export(broken)
        with zipfile.ZipFile(broken) as zf:
            members = {n: zf.read(n) for n in zf.namelist() if not n.endswith("image.png")}
        with zipfile.ZipFile(broken, "w") as zf:
            for n, data in members.items():
                zf.writestr(n, data)
        store.forget_object("mug")
        with pytest.raises(StoreError, match="incomplete or damaged"):
            store.import_from(broken)
        assert store.object_names() == []


# ---- pronunciation keys (schema v3) -----------------------------------------------------------


def _write_v2_store(path: Path, names: list[str]) -> None:
    """A store as the v2 schema wrote it (no pronunciation column)."""
    from graspdiagram.store import codecs

    conn = sqlite3.connect(path, isolation_level=None)
    conn.execute("BEGIN")
    schema._executescript_in_transaction(conn, schema._OBJECTS_V2 + schema._OTHER_TABLES_V2)
    conn.execute(f"PRAGMA application_id = {schema.APPLICATION_ID}")
    conn.execute("PRAGMA user_version = 2")
    for i, name in enumerate(names):
        obj = make_object(name, i)
        conn.execute(
            "INSERT INTO objects (name, name_embedding, embedding_model, image_png, mask_png, principal_axis, "
            "method, learned_at, extra) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
            (name, codecs.encode_array(obj.name_embedding), obj.embedding_model, codecs.encode_rgb_png(obj.image_rgb),
             codecs.encode_mask_png(obj.mask), obj.principal_axis, obj.method, obj.learned_at,
             codecs.encode_json({"n": i})))
    conn.execute("COMMIT")
    conn.close()


def test_migration_from_v2_keeps_rows_and_adds_empty_keys(store_path):
    _write_v2_store(store_path, ["metronome", "red marker"])
    with ObjectStore(store_path) as store:
        assert store._conn.execute("PRAGMA user_version").fetchone()[0] == schema.SCHEMA_VERSION == 3
        assert store.pronunciations() == {"metronome": "", "red marker": ""}
        assert store.get_object("metronome").extra == {"n": 0}  # no key: nothing added to extra
        store.set_pronunciation("Metronome", "espeak:m'Etr@n,oUm")
        assert store.get_object("metronome").extra == {"n": 0, "pronunciation": "espeak:m'Etr@n,oUm"}
        names, E = store.name_embeddings()
        assert names == ["metronome", "red marker"] and E.shape == (2, 384)


def test_pronunciation_round_trips_and_export_carries_it(tmp_path):
    obj = make_object("metro gnome", 3)
    obj.extra["pronunciation"] = "espeak:m'EtroU n'oUm|m'Etr@n,oUm"
    with ObjectStore(tmp_path / "a.db") as store:
        store.add_object(obj)
        store.add_object(make_object("mug", 4))
        assert store.pronunciations() == {"metro gnome": "espeak:m'EtroU n'oUm|m'Etr@n,oUm", "mug": ""}
        got = store.get_object("metro gnome")
        assert got.extra["pronunciation"] == obj.extra["pronunciation"] and got.extra["n"] == 3
        raw = store._conn.execute("SELECT extra FROM objects WHERE name = 'metro gnome'").fetchone()[0]
        assert b"pronunciation" not in (raw if isinstance(raw, bytes) else raw.encode())  # its own column
        store.export(tmp_path / "a.zip")
        store.rename_object("metro gnome", "METRO GNOME")  # the same name: the key stays
        assert store.pronunciations()["METRO GNOME"].startswith("espeak:")
        store.rename_object("METRO GNOME", "metronome")  # another name: its key no longer says it
        assert store.pronunciations()["metronome"] == ""
        with pytest.raises(StoreError, match="has no object"):
            store.set_pronunciation("kazoo", "espeak:x")
    with ObjectStore(tmp_path / "b.db") as other:
        other.import_from(tmp_path / "a.zip")
        assert other.pronunciations()["metro gnome"] == obj.extra["pronunciation"]

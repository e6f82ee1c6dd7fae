"""The object store: what the robot has learned (objects, demonstrations), in SQLite.

The records it holds are graspdiagram.values.LearnedObject and .Demonstration.

    with ObjectStore(path) as store:          # None -> paths.default_store_path()
        store.add_object(LearnedObject(...))
        names, E = store.name_embeddings()

See db.py for the guarantees (transactions, WAL, schema version, foreign/corrupt files).
"""

from graspdiagram.store.db import ObjectStore

__all__ = ["ObjectStore"]

"""A synthetic CP-CVV dataset: procedural classes (synth_classes) rendered in the FSS-1000
layout (render), resumable, refusing to mix generator versions or seeds in one folder; batches
of classes run as jobs (graspdiagram.scaleout), in-process or on Ray.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

from graspdiagram.data.model_files import ModelSource
from graspdiagram.data.render import RenderConfig, render_models
from graspdiagram.data.synth_classes import GENERATOR_VERSION, make_class, write_class_model
from graspdiagram.errors import GraspDiagramError
from graspdiagram.scaleout import Job, Pool, in_process


def synthesize_dataset(out_root: Path, classes: int, images: int, seed: int,
                       render_config=None, progress: bool = True, command: str = "",
                       version: int = GENERATOR_VERSION, pool: Pool | None = None):
    """Writes `classes` procedural classes (models under out_root/_models) and renders
    `images` views of each into out_root in the FSS-1000 layout. Re-running resumes. Each
    batch of classes is one of `pool`'s jobs (default: in-process), for the models and again
    for the rendering (render_models)."""
    pool = pool or in_process()
    out_root = Path(out_root)
    _check_resumable(out_root, seed, version)
    models_root = out_root / "_models"
    models_root.mkdir(parents=True, exist_ok=True)
    cfg = render_config or RenderConfig()
    cfg = type(cfg)(**{**asdict(cfg), "images_per_model": images, "seed": seed})
    step = cfg.models_per_scene
    jobs = [Job(f"classes-{start // step:05d}", (range(start, min(start + step, classes)),))
            for start in range(0, classes, step)]
    batches = pool.map(write_classes, jobs, shared=(models_root, seed, version), desc="models", unit="batch",
                       progress=progress)
    sources = [source for batch in batches for source in batch]
    extra = {"generator": "graspdiagram.data.synth_classes", "generator_version": version,
             "generator_seed": seed, "classes_requested": classes, "command": command}
    return render_models(sources, models_root, out_root, cfg, progress, manifest_extra=extra, pool=pool)


def write_classes(shared: tuple[Path, int, int], indices: range) -> list[ModelSource]:
    """A job: the model files of classes `indices` (kept where written before)."""
    models_root, seed, version = shared
    sources = []
    for i in indices:
        spec = make_class(i, seed, version)
        folder = models_root / spec.name
        sdf = folder / f"{spec.name}.sdf"
        if not sdf.is_file():
            sdf = write_class_model(spec, folder)
        sources.append(ModelSource(spec.name, sdf))
    return sources


def _check_resumable(out_root: Path, seed: int, version: int) -> None:
    """Resuming into a folder made by another generator version or seed would mix two
    datasets: refuse, before anything is written."""
    manifest = out_root / "render_manifest.json"
    try:
        if manifest.is_file():
            m = json.loads(manifest.read_text())
            if m.get("generator") != "graspdiagram.data.synth_classes":
                raise GraspDiagramError(f"{out_root} holds rendered model files, not generated classes",
                                        "give a new --out folder")
            found = (m.get("generator_version"), m.get("generator_seed"))
        else:  # an interrupted run (no manifest yet): any class written so far tells
            meta = next((out_root / "_models").glob("*/class.json"), None)
            if meta is None:
                return
            found = (json.loads(meta.read_text()).get("generator_version"), seed)
    except (OSError, ValueError) as err:
        raise GraspDiagramError(f"cannot read what made {out_root} ({err})",
                                "give a new --out folder, or delete the broken one") from None
    if found != (version, seed):
        raise GraspDiagramError(
            f"{out_root} holds generator version {found[0]} seed {found[1]}, "
            f"not version {version} seed {seed}",
            "give a new --out folder, or the --generator-version and --seed it was made with")

"""A synthetic CP-CVV dataset: procedural classes (synth_classes) rendered in the FSS-1000
layout (render), resumable, refusing to mix generator versions or seeds in one folder.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

from graspdiagram.data.model_files import ModelSource
from graspdiagram.data.render import RenderConfig, render_models
from graspdiagram.data.synth_classes import GENERATOR_VERSION, make_class, write_class_model
from graspdiagram.errors import GraspDiagramError


def synthesize_dataset(out_root: Path, classes: int, images: int, seed: int,
                       render_config=None, progress: bool = True, command: str = "",
                       version: int = GENERATOR_VERSION):
    """Writes `classes` procedural classes (models under out_root/_models) and renders
    `images` views of each into out_root in the FSS-1000 layout. Re-running resumes."""
    out_root = Path(out_root)
    _check_resumable(out_root, seed, version)
    models_root = out_root / "_models"
    models_root.mkdir(parents=True, exist_ok=True)
    cfg = render_config or RenderConfig()
    cfg = type(cfg)(**{**asdict(cfg), "images_per_model": images, "seed": seed})
    sources = []
    for i in range(classes):
        spec = make_class(i, seed, version)
        folder = models_root / spec.name
        sdf = folder / f"{spec.name}.sdf"
        if not sdf.is_file():
            sdf = write_class_model(spec, folder)
        sources.append(ModelSource(spec.name, sdf))
    extra = {"generator": "graspdiagram.data.synth_classes", "generator_version": version,
             "generator_seed": seed, "classes_requested": classes, "command": command}
    return render_models(sources, models_root, out_root, cfg, progress, manifest_extra=extra)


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

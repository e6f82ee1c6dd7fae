"""The FSS-1000 folder layout: ROOT/<class>/<n>.jpg with its mask <n>.png.

The same layout holds the real FSS-1000 (1000 classes x 10 images), the synthetic classes and
rendered model folders, so training and benchmarks read all of them the same way. Folders
whose names start with "_" or "." (e.g. ROOT/_models) and folders without image/mask pairs are
not classes. Classes are split into train and test by a seeded shuffle (the paper: 1000
classes -> 900 train, 100 test).
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from graspdiagram.errors import ModelFileError

IMAGE_SUFFIXES = (".jpg", ".jpeg")
MASK_SUFFIX = ".png"


@dataclass(frozen=True)
class FssClass:
    name: str
    images: tuple[Path, ...]
    masks: tuple[Path, ...]

    def __len__(self) -> int:
        return len(self.images)


@dataclass(frozen=True)
class ClassSplit:
    train: tuple[str, ...]
    test: tuple[str, ...]
    seed: int
    test_fraction: float


def _stem_key(p: Path):
    return (0, int(p.stem), "") if p.stem.isdigit() else (1, 0, p.stem)


def scan_class(folder: Path) -> FssClass | None:
    """The image/mask pairs of one class folder (None when it holds none)."""
    images, masks = [], []
    for img in sorted((p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES), key=_stem_key):
        mask = img.with_suffix(MASK_SUFFIX)
        if mask.is_file():
            images.append(img)
            masks.append(mask)
    if not images:
        return None
    return FssClass(folder.name, tuple(images), tuple(masks))


def scan_fss(root: Path, min_images: int = 2) -> list[FssClass]:
    """All classes under root with at least `min_images` pairs, sorted by name."""
    root = Path(root)
    if not root.is_dir():
        raise ModelFileError(f"data folder {root} does not exist",
                             "pass a folder in the FSS-1000 layout ROOT/<class>/<n>.jpg + <n>.png "
                             "(make one with `graspdiagram data synth` or `data render`)")
    classes = []
    for folder in sorted(p for p in root.iterdir() if p.is_dir()):
        if folder.name.startswith(("_", ".")):
            continue
        c = scan_class(folder)
        if c is not None and len(c) >= min_images:
            classes.append(c)
    if not classes:
        raise ModelFileError(f"no classes with at least {min_images} image/mask pairs under {root}",
                             "each class folder needs <n>.jpg images with <n>.png masks beside them")
    return classes


def split_classes(names: list[str], test_fraction: float = 0.1, seed: int = 0) -> ClassSplit:
    """Seeded shuffle of the sorted class names; the first round(n * fraction) are the test set."""
    names = sorted(names)
    if not 0.0 < test_fraction < 1.0:
        raise ValueError("test_fraction must be in (0, 1)")
    order = np.random.default_rng(seed).permutation(len(names))
    n_test = max(1, int(round(len(names) * test_fraction)))
    test = tuple(sorted(names[i] for i in order[:n_test]))
    train = tuple(sorted(names[i] for i in order[n_test:]))
    return ClassSplit(train, test, seed, test_fraction)


def load_pair(image_path: Path, mask_path: Path) -> tuple[np.ndarray, np.ndarray]:
    """RGB uint8 (H, W, 3) and a bool mask (H, W); a mask of another size is resized to fit."""
    bgr = cv2.imread(str(image_path), cv2.IMREAD_COLOR)
    m = cv2.imread(str(mask_path), cv2.IMREAD_GRAYSCALE)
    if bgr is None or m is None:
        bad = image_path if bgr is None else mask_path
        raise ModelFileError(f"cannot read image {bad}", "replace or delete the broken file")
    if m.shape != bgr.shape[:2]:
        m = cv2.resize(m, (bgr.shape[1], bgr.shape[0]), interpolation=cv2.INTER_NEAREST)
    return bgr[:, :, ::-1].copy(), m > 127


def masked_crop(rgb: np.ndarray, mask: np.ndarray, margin: float = 0.04) -> tuple[np.ndarray, np.ndarray]:
    """The mask's bounding box (plus a margin) with the background zeroed: what the nets see."""
    mask = np.asarray(mask, bool)
    ys, xs = np.nonzero(mask)
    if len(ys) == 0:
        raise ModelFileError("empty mask", "give a mask that covers the object")
    h, w = mask.shape
    pad = int(round(margin * max(np.ptp(ys) + 1, np.ptp(xs) + 1)))
    v0, v1 = max(0, ys.min() - pad), min(h, ys.max() + 1 + pad)
    u0, u1 = max(0, xs.min() - pad), min(w, xs.max() + 1 + pad)
    crop_mask = mask[v0:v1, u0:u1]
    crop = rgb[v0:v1, u0:u1] * crop_mask[..., None]
    return crop.astype(np.uint8), crop_mask


def complete_class_dir(folder: Path, n_images: int) -> bool:
    c = scan_class(folder) if Path(folder).is_dir() else None
    return c is not None and len(c) >= n_images


def write_fss_class(folder: Path, images: list[tuple[np.ndarray, np.ndarray]], jpeg_quality: int = 92) -> None:
    """Writes 1.jpg/1.png ... into folder, all at once: built in a hidden sibling, then renamed."""
    folder = Path(folder)
    tmp = folder.parent / f".partial-{folder.name}"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    for n, (rgb, mask) in enumerate(images, start=1):
        ok1 = cv2.imwrite(str(tmp / f"{n}.jpg"), np.ascontiguousarray(rgb[:, :, ::-1]),
                          [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
        ok2 = cv2.imwrite(str(tmp / f"{n}.png"), np.asarray(mask, np.uint8) * 255)
        if not (ok1 and ok2):
            raise ModelFileError(f"cannot write images into {tmp}", "check free disk space and permissions")
    if folder.exists():
        shutil.rmtree(folder)
    os.replace(tmp, folder)

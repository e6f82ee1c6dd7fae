"""CP-CVV training (paper Sec. III-B, IV): k Siamese nets, net i trained on T_i = lambda - V_i
and validated on V_i; BCE loss, Adam, augmentation; best checkpoint by validation loss. The
loop only: the card is card.py's, the curves curves.py's, the held-out test the bench's.

For speed on a CPU the frozen trunk runs once per image VIEW, not once per training step:
every training image gets `views_per_image` views (view 0 clean, the others augmented), the
trunk's outputs are cached (float16) and shared by the k nets, and each net's training steps
only run its tail and head. Pairs are drawn fresh every epoch (half same-class, half not)
from random views. Each net is one job (graspdiagram.scaleout), in-process or a Ray task.
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
from safetensors.torch import load as load_safetensors
from safetensors.torch import save as save_safetensors
from tqdm import tqdm

from graspdiagram.data.fss import FssClass, load_pair, scan_fss, split_classes
from graspdiagram.errors import GraspDiagramError
from graspdiagram.learning.cpcvv import oneshot
from graspdiagram.learning.cpcvv.augment import AugmentConfig, augmented_input, net_input, to_tensor
from graspdiagram.learning.cpcvv.backbones import build_backbone
from graspdiagram.learning.cpcvv.card import make_card
from graspdiagram.learning.cpcvv.curves import plot_curves
from graspdiagram.learning.cpcvv.siamese import SiameseNet
from graspdiagram.learning.cpcvv.slots import SlotPartition, partition_classes
from graspdiagram.learning.cpcvv.weights import save_ensemble
from graspdiagram.scaleout import IN_PROCESS, Job, Pool, Resources, in_process


@dataclass
class TrainConfig:
    k: int = 5
    backbone: str = "efficientnet_lite0"
    backbone_weights: str | None = None
    freeze: int | None = None  # trunk depth; None: the backbone's default
    projection: int = 512  # efficientnet_lite0, freeze 17: per-net linear projection size (0: none)
    input_size: int = 128
    # Sized so that the shipped k=5 run fits about an hour on 2 CPU cores (models/cpcvv/README.md).
    views_per_image: int = 4
    epochs: int = 10
    pairs_per_epoch: int = 8000
    batch_size: int = 128
    lr: float = 1e-3  # the paper's 1e-4 measured worse for these head-only nets (models/cpcvv/README.md)
    dropout: float = 0.3
    val_pairs: int = 2000
    val_ways: int = 15
    seed: int = 0
    split_seed: int = 0
    test_fraction: float = 0.1
    max_classes: int = 0  # 0: all classes in the data folder
    device: str = "auto"
    threads: int = 2
    save_half: bool = False
    colour: str = "hs_soft"  # colour descriptor appended to the CNN features (catalog.COLOUR_DESCRIPTORS)
    # "random" (the paper's): independent pairs, half positive, two images each.
    # "in_batch": each step embeds batch_size images (2 of each of batch_size/2 classes); every
    # image is paired with its class mate, with the `hard_negatives` other-class images of the
    # batch nearest to it in the net's current feature space and with `random_negatives`
    # others; an epoch embeds half the images. Not the default (models/cpcvv/README.md).
    pairing: str = "random"
    hard_negatives: int = 3
    random_negatives: int = 3
    augment: AugmentConfig = field(default_factory=AugmentConfig)

    @classmethod
    def quick(cls) -> "TrainConfig":
        """A minute-scale configuration for tests and smoke runs."""
        return cls(k=3, input_size=96, views_per_image=3, epochs=4, pairs_per_epoch=2000,
                   batch_size=64, val_pairs=300, val_ways=5, projection=128)


@dataclass
class ViewCache:
    features: tuple  # trunk outputs, each (N, V, ...): cnn maps float16 (uint8 images when nothing is frozen), colour float16
    labels: np.ndarray  # (N,) class index into class_names
    class_names: list[str]
    paths: list[str]


def _device(name: str):
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise GraspDiagramError("--device cuda asked for, but torch sees no CUDA device",
                                "use --device cpu or auto")
    return torch.device(name)


def build_view_cache(classes: list[FssClass], trunk, cfg: TrainConfig, views: int, device,
                     desc: str = "views", progress: bool = True) -> ViewCache:
    """Runs the frozen trunk over `views` views of every image (view 0 clean)."""
    items = [(ci, img, msk) for ci, c in enumerate(classes) for img, msk in zip(c.images, c.masks)]
    feats, labels, paths = None, [], []
    chunk = 32
    bar = tqdm(total=len(items), desc=desc, unit="img", disable=not progress)
    for start in range(0, len(items), chunk):
        batch = items[start:start + chunk]
        arrays = []
        for j, (ci, img, msk) in enumerate(batch):
            rgb, mask = load_pair(img, msk)
            rng = np.random.default_rng([cfg.seed, start + j])
            arrays.append(net_input(rgb, mask, cfg.input_size))
            for _ in range(views - 1):
                arrays.append(augmented_input(rgb, mask, cfg.input_size, rng, cfg.augment))
            labels.append(ci)
            paths.append(str(img))
        x = to_tensor(np.stack(arrays)).to(device)
        with torch.no_grad():
            outs = trunk(x)
        outs = [(o if o.dtype == torch.uint8 else o.to(torch.float16)).cpu() for o in outs]
        outs = [o.reshape(len(batch), views, *o.shape[1:]).contiguous() for o in outs]
        if feats is None:
            feats = tuple(torch.empty((len(items), views, *o.shape[2:]), dtype=o.dtype) for o in outs)
        for f, o in zip(feats, outs):
            f[start:start + len(batch)] = o
        bar.update(len(batch))
    bar.close()
    return ViewCache(feats, np.array(labels), [c.name for c in classes], paths)


def _by_class(labels: np.ndarray, classes: np.ndarray) -> dict[int, np.ndarray]:
    return {int(c): np.nonzero(labels == c)[0] for c in classes}


def sample_pairs(index: dict[int, np.ndarray], n: int, views: int, rng: np.random.Generator,
                 clean: bool = False) -> tuple[np.ndarray, ...]:
    """n pairs (image a, view a, image b, view b, same?) from the classes in `index`, half
    positive; classes are drawn uniformly so big classes do not dominate."""
    classes = np.array(sorted(index))
    ca = rng.choice(classes, n)
    same = rng.random(n) < 0.5
    cb = ca.copy()
    for j in np.nonzero(~same)[0]:
        while cb[j] == ca[j]:
            cb[j] = rng.choice(classes)
    ia = np.array([rng.choice(index[c]) for c in ca])
    ib = np.empty(n, int)
    for j in range(n):
        pool = index[cb[j]]
        if same[j] and len(pool) > 1:
            pool = pool[pool != ia[j]]
        ib[j] = rng.choice(pool)
    va = np.zeros(n, int) if clean else rng.integers(0, views, n)
    vb = np.zeros(n, int) if clean else rng.integers(0, views, n)
    return ia, va, ib, vb, same.astype(np.float32)


def sample_class_batch(index: dict[int, np.ndarray], n_classes: int, views: int,
                       rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(images, views, labels) of 2 * n_classes images: two distinct images (one image twice,
    in two views, where a class has only one) of each of n_classes distinct classes."""
    classes = np.array(sorted(index))
    chosen = rng.choice(classes, min(n_classes, len(classes)), replace=False)
    images = np.concatenate([rng.choice(index[c], 2, replace=len(index[c]) < 2) for c in chosen])
    return images, rng.integers(0, views, len(images)), np.repeat(chosen, 2)


def in_batch_pairs(emb, labels: np.ndarray, hard: int, rand: int,
                   rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(first, second, same?) pair indices into a batch of embeddings (N, D): every same-class
    pair once, and for each image its `hard` nearest other-class images (largest dot product:
    the CNN features' cosine plus the colour histograms' overlap) and `rand` random others."""
    n = len(labels)
    other = labels[:, None] != labels[None, :]
    i, j = np.nonzero(np.triu(~other, 1))
    first, second = [i], [j]
    hard = min(hard, int(other.sum(1).min()))
    if hard:
        sim = (emb @ emb.T).cpu().numpy().astype(np.float64)
        sim[~other] = -np.inf
        near = np.argpartition(-sim, hard - 1, axis=1)[:, :hard]
        first.append(np.repeat(np.arange(n), hard))
        second.append(near.ravel())
    for a in range(n) if rand else ():
        pool = np.nonzero(other[a])[0]
        picks = rng.choice(pool, min(rand, len(pool)), replace=False)
        first.append(np.full(len(picks), a))
        second.append(picks)
    first, second = np.concatenate(first), np.concatenate(second)
    return first, second, (labels[first] == labels[second]).astype(np.float32)


def in_batch_loss(net, feats, labels: np.ndarray, hard: int, rand: int, rng: np.random.Generator,
                  device):
    """Class-balanced BCE over the batch's pairs (in_batch_pairs): the positives' mean and the
    negatives' mean weigh half each, as with half-positive random pairs. Returns
    (loss, positive-pair accuracy, negative-pair accuracy)."""
    emb = net.embed(feats)
    i, j, same = in_batch_pairs(emb.detach(), labels, hard, rand, rng)
    logit = net.head(emb[torch.from_numpy(i)], emb[torch.from_numpy(j)])
    y = torch.from_numpy(same).to(device)
    bce = torch.nn.functional.binary_cross_entropy_with_logits(logit, y, reduction="none")
    pos, neg = y > 0.5, y < 0.5
    loss = 0.5 * bce[pos].mean() + 0.5 * bce[neg].mean()
    correct = (logit > 0) == pos
    return loss, float(correct[pos].float().mean()), float(correct[neg].float().mean())


def _pair_batches(cache_feats, pairs, batch_size, device):
    ia, va, ib, vb, y = pairs
    for s in range(0, len(y), batch_size):
        sl = slice(s, s + batch_size)
        a = take(cache_feats, ia[sl], va[sl], device)
        b = take(cache_feats, ib[sl], vb[sl], device)
        yield a, b, torch.from_numpy(y[sl]).to(device)


def take(feats: tuple, images: np.ndarray, views, device) -> tuple:
    """The cached trunk outputs of the given (image, view) pairs, on the device."""
    i = torch.from_numpy(np.asarray(images))
    v = torch.from_numpy(np.asarray(views)) if not np.isscalar(views) else views
    return tuple(f[i, v].to(device) for f in feats)


def train_one_net(i: int, part: SlotPartition, cache: ViewCache, backbone, cfg: TrainConfig,
                  device, progress: bool = True) -> tuple[object, dict]:
    """Trains net i on T_i, keeps the weights of the epoch with the lowest loss on V_i."""
    torch.manual_seed(cfg.seed * 1000 + i)
    rng = np.random.default_rng([cfg.seed, 7, i])
    name_to_idx = {n: j for j, n in enumerate(cache.class_names)}
    train_idx = np.array([name_to_idx[c] for c in part.train_classes(i)])
    val_idx = np.array([name_to_idx[c] for c in part.validation(i)])
    train_index = _by_class(cache.labels, train_idx)
    val_index = _by_class(cache.labels, val_idx)
    val_pairs = sample_pairs(val_index, cfg.val_pairs, 1, np.random.default_rng([cfg.seed, 8, i]), clean=True)

    net = SiameseNet(backbone.make_tail(), backbone.feature_dim, cfg.dropout).to(device)
    opt = torch.optim.Adam([p for p in net.parameters() if p.requires_grad], lr=cfg.lr)
    V = cache.features[0].shape[1]
    history = {k: [] for k in ("train_loss", "train_acc", "val_loss", "val_acc", "val_oneshot")}
    best, best_loss, best_epoch = None, math.inf, -1
    steps = math.ceil(cfg.pairs_per_epoch / cfg.batch_size)
    bar = tqdm(total=cfg.epochs * steps, desc=f"net {i + 1}/{part.k}", unit="step", disable=not progress)
    for epoch in range(cfg.epochs):
        net.train()
        if cfg.pairing == "in_batch":
            train_loss, train_acc = _in_batch_epoch(net, opt, cache, train_index, cfg, steps, V, rng, device, bar)
        else:
            train_loss, train_acc = _random_pair_epoch(net, opt, cache, train_index, cfg, V, rng, device, bar)
        vl, va, v1 = validate(net, cache, val_idx, val_pairs, cfg.val_ways,
                              np.random.default_rng([cfg.seed, 9, i]), device)
        for key, val in zip(history, (train_loss, train_acc, vl, va, v1)):
            history[key].append(float(val))
        bar.set_postfix(train=f"{train_loss:.3f}", val=f"{vl:.3f}", acc1=f"{v1:.3f}")
        if vl < best_loss:
            best_loss, best_epoch = vl, epoch
            best = copy.deepcopy(net.state_dict())
    bar.close()
    net.load_state_dict(best)
    net.eval()
    summary = {"net": i, "best_epoch": best_epoch + 1, "val_loss": best_loss,
               "val_acc": history["val_acc"][best_epoch],
               f"val_oneshot_{cfg.val_ways}way": history["val_oneshot"][best_epoch],
               "train_classes": len(train_idx), "val_classes": len(val_idx), "history": history}
    return net, summary


def _random_pair_epoch(net, opt, cache, train_index, cfg, V, rng, device, bar):
    """One epoch of independent pairs; returns (mean BCE, pair accuracy)."""
    pairs = sample_pairs(train_index, cfg.pairs_per_epoch, V, rng)
    tot, correct, n = 0.0, 0, 0
    for a, b, y in _pair_batches(cache.features, pairs, cfg.batch_size, device):
        logit = net(a, b)
        loss = torch.nn.functional.binary_cross_entropy_with_logits(logit, y, reduction="sum")
        opt.zero_grad(set_to_none=True)
        (loss / len(y)).backward()
        opt.step()
        tot += float(loss.detach())
        correct += int(((logit > 0) == (y > 0.5)).sum())
        n += len(y)
        bar.update(1)
    return tot / n, correct / n


def _in_batch_epoch(net, opt, cache, train_index, cfg, steps, V, rng, device, bar):
    """One epoch of in-batch pairs; returns (mean balanced BCE, balanced pair accuracy)."""
    tot, acc = 0.0, 0.0
    for _ in range(steps):
        images, views, labels = sample_class_batch(train_index, cfg.batch_size // 2, V, rng)
        loss, acc_pos, acc_neg = in_batch_loss(net, take(cache.features, images, views, device), labels,
                                               cfg.hard_negatives, cfg.random_negatives, rng, device)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        tot += float(loss.detach())
        acc += (acc_pos + acc_neg) / 2
        bar.update(1)
    return tot / steps, acc / steps


def validate(net, cache: ViewCache, class_idx: np.ndarray, pairs, ways: int, rng, device):
    """(BCE loss, accuracy) on the fixed validation pairs and `ways`-way one-shot accuracy,
    all from one pass of the net over the clean views of the validation images."""
    sel = np.nonzero(np.isin(cache.labels, class_idx))[0]
    net.eval()
    with torch.no_grad():
        emb = torch.cat([net.embed(take(cache.features, sel[s:s + 256], 0, device))
                         for s in range(0, len(sel), 256)])
        row = np.full(len(cache.labels), -1)
        row[sel] = np.arange(len(sel))
        ia, _, ib, _, y = pairs
        logit = net.head(emb[torch.from_numpy(row[ia])], emb[torch.from_numpy(row[ib])])
        yt = torch.from_numpy(y).to(device)
        loss = float(torch.nn.functional.binary_cross_entropy_with_logits(logit, yt))
        acc = float(((logit > 0) == (yt > 0.5)).float().mean())
        labels = cache.labels[sel]
        oneshot_acc = float("nan")
        if len(np.unique(labels)) >= ways:
            rnd = oneshot.make_round(labels, ways, rng)
            q = torch.from_numpy(np.repeat(rnd.queries, ways))
            sup = torch.from_numpy(rnd.support[rnd.episode_classes.ravel()])
            logit_ep = net.head(emb[q], emb[sup]).view(len(rnd.queries), ways).cpu().numpy()
            oneshot_acc = float((np.argmax(logit_ep, axis=-1) == rnd.true_column).mean())
    return loss, acc, oneshot_acc


def train_net(shared: tuple, i: int) -> tuple[bytes, dict]:
    """A job: net i trained on the shared view cache; (its weights as safetensors bytes, its
    summary). On a Ray worker holding a GPU, `--device auto` trains it there."""
    part, cache, backbone, cfg, progress = shared
    net, summary = train_one_net(i, part, cache, backbone, cfg, _device(cfg.device), progress)
    return save_safetensors({k: v.detach().cpu().contiguous() for k, v in net.state_dict().items()}), summary


def train_cpcvv(data_root: Path, out_dir: Path, cfg: TrainConfig, command: str = "",
                progress: bool = True, pool: Pool | None = None) -> dict:
    """The whole CP-CVV training: split, slots, view cache, k nets; writes the weights, the
    curves and the card (card.py) to out_dir and returns the card. Testing the saved nets on
    the held-out classes is the bench's (bench/cpcvv.py), which the train command runs next.
    Each net is one of `pool`'s jobs (default: in-process; on Ray one CPU, and one GPU where
    the cluster has any), all reading the one view cache built here."""
    pool = pool or in_process()
    t0 = time.time()
    torch.set_num_threads(cfg.threads)
    device = _device(cfg.device)
    data_root, out_dir = Path(data_root), Path(out_dir)
    classes = scan_fss(data_root)
    if cfg.max_classes:
        classes = classes[: cfg.max_classes]
    split = split_classes([c.name for c in classes], cfg.test_fraction, cfg.split_seed)
    part = partition_classes(list(split.train), list(split.test), cfg.k, cfg.seed)
    train_classes = [c for c in classes if c.name in set(split.train)]

    backbone = build_backbone(cfg.backbone, cfg.backbone_weights, cfg.freeze, cfg.colour,
                              cfg.projection)
    backbone.trunk.to(device)
    cache = build_view_cache(train_classes, backbone.trunk, cfg, cfg.views_per_image, device,
                             desc="trunk views", progress=progress)
    t_cache = time.time() - t0
    backbone.trunk.cpu()  # done with it: the jobs need only its tails (and it may travel to workers)
    shared = (part, cache, backbone, cfg, progress and pool.kind == IN_PROCESS)
    trained = pool.map(train_net, [Job(f"net-{i:03d}", (i,)) for i in range(cfg.k)], shared=shared,
                       resources=Resources(cpus=1, gpu=True), desc="nets", progress=progress)
    nets, summaries = [], []
    for i, (weights, summary) in enumerate(trained):
        net = SiameseNet(backbone.make_tail(), backbone.feature_dim, cfg.dropout)
        net.load_state_dict(load_safetensors(weights))
        net.eval()
        plot_curves(summary, out_dir / "curves" / f"net{i + 1}.png")
        nets.append(net)
        summaries.append(summary)
    t_train = time.time() - t0 - t_cache
    del cache

    card = make_card(asdict(cfg), backbone, data_root, len(classes), split, part, summaries,
                     timing_s={"trunk_views": round(t_cache, 1), "training": round(t_train, 1)},
                     device=device, command=command)
    save_ensemble(out_dir, nets, card, half=cfg.save_half)
    return card

"""Training-curve plots of a CP-CVV net: loss and accuracies per epoch, the kept epoch marked."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from graspdiagram.atomic import replacing


def plot_curves(summary: dict, path: Path) -> None:
    """A PNG of one net's history (train_one_net's summary), written atomically to `path`."""
    import matplotlib  # deferred: plots only, and pyplot costs seconds to import

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h = summary["history"]
    ep = np.arange(1, len(h["train_loss"]) + 1)
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.4))
    ax1.plot(ep, h["train_loss"], label="train")
    ax1.plot(ep, h["val_loss"], label="validation")
    ax1.axvline(summary["best_epoch"], color="grey", ls=":", label="kept")
    ax1.set(xlabel="epoch", ylabel="BCE loss", title=f"net {summary['net'] + 1}: loss")
    ax1.legend()
    ax2.plot(ep, h["train_acc"], label="train pairs")
    ax2.plot(ep, h["val_acc"], label="val pairs")
    ax2.plot(ep, h["val_oneshot"], label="val one-shot")
    ax2.set(xlabel="epoch", ylabel="accuracy", ylim=(0.4, 1.01), title="accuracy")
    ax2.legend()
    fig.tight_layout()
    with replacing(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=90)
    plt.close(fig)

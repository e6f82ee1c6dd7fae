"""Support-side view averaging, measured and not adopted: is one-shot matching better when a
stored object's cached features are the mean over its image, the image turned by 180 degrees
and the two mirror images (the ambiguities the inertia-axis alignment leaves)? It would cost
nothing at match time (still one cached vector per object). Also: the max of P(same) over
the four support views (four times the head pairs at match time), and for comparison the
query-side test-time augmentation, the mean of P(same) over the candidate's four views against
the plain support (four times the candidate embeddings, the dearest part of a match).

The candidates stay as the matcher sees them; the rounds are those of `graspdiagram bench
cpcvv` (seed 0, 3 rounds, 15 ways, the weights' training classes left out).

    PYTHONPATH=. python docs/results/2026-12-17/support_views.py DATA OUT.json [WEIGHTS]
"""

import sys
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from graspdiagram.atomic import write_json
from graspdiagram.bench.cpcvv import load_net_inputs
from graspdiagram.data.fss import scan_fss
from graspdiagram.learning.cpcvv import oneshot
from graspdiagram.learning.cpcvv.match import CPCVVMatcher
from graspdiagram.learning.cpcvv.weights import trained_classes

WAYS, ROUNDS = 15, 3
KEYS = ("accuracy_single", "accuracy_soft", "accuracy_hard", "true_match_accepted", "wrong_match_accepted")


def main(data: Path, out: Path, weights: Path | None) -> None:
    torch.set_num_threads(2)
    matcher = CPCVVMatcher.from_weights(weights)
    ens = matcher.ensemble
    trained = trained_classes(matcher.card)
    classes = [c for c in scan_fss(data) if c.name not in trained]
    x, labels = load_net_inputs(classes, matcher.input_size)  # (N, 3, S, S), canonical pose
    views = {"id": x, "rot180": x.flip(2, 3), "vflip": x.flip(2), "hflip": x.flip(3)}
    emb = {name: torch.cat([ens.embeddings(v[s:s + 256]) for s in tqdm(range(0, len(v), 256), desc=name)], dim=1)
           for name, v in views.items()}
    cnn_dim = emb["id"].shape[2] - int(matcher.card["network"]["colour_dim"])

    def mean_of(names):  # the CNN part is unit length in the nets, so renormalise it
        e = torch.stack([emb[n] for n in names]).mean(0)
        return torch.cat([torch.nn.functional.normalize(e[..., :cnn_dim], dim=-1), e[..., cnn_dim:]], dim=-1)

    # name: (the candidate's views, whose P(same) are averaged; the stored object's views, whose
    # P(same) the max is taken of)
    plain = [emb["id"]]
    variants = {"baseline": (plain, plain),
                "mean_id_rot180": (plain, [mean_of(["id", "rot180"])]),
                "mean_id_vflip": (plain, [mean_of(["id", "vflip"])]),
                "mean_all4": (plain, [mean_of(list(views))]),
                "max_all4": (plain, [emb[n] for n in views]),
                "query_mean_p_all4": ([emb[n] for n in views], plain)}
    rng = np.random.default_rng(0)
    rounds = [oneshot.make_round(labels, WAYS, rng) for _ in range(ROUNDS)]
    result = {"data": str(data), "weights": str(weights or "models/cpcvv (shipped)"),
              "classes": len(classes), "images": int(len(labels)), "ways": WAYS, "rounds": ROUNDS}
    for name, (query_views, support_views) in variants.items():
        per_round = []
        for rnd in rounds:
            q = torch.from_numpy(np.repeat(rnd.queries, WAYS))
            s = torch.from_numpy(rnd.support[rnd.episode_classes.ravel()])
            p = torch.stack([torch.stack([ens.pair_probs(qv[:, q], sv[:, s]) for sv in support_views]).amax(0)
                             for qv in query_views]).mean(0)
            p_ep = p.numpy().reshape(ens.k, len(rnd.queries), WAYS)
            per_round.append({**oneshot.accuracies(p_ep, rnd.true_column),
                              **oneshot.pair_metrics(p_ep, rnd.true_column)})
        result[name] = {k: float(np.mean([r[k] for r in per_round])) for k in KEYS}
        result[name]["accuracy_soft_per_round"] = [r["accuracy_soft"] for r in per_round]
        print(name, {k: round(v, 4) for k, v in result[name].items() if k in KEYS})
    write_json(out, result, indent=1)


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]), Path(sys.argv[3]) if len(sys.argv) > 3 else None)

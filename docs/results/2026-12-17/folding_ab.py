"""Times the k nets' tails and heads for one match (10 candidates, 15 stored objects) with their
batch norms unfolded (the nets as saved) and folded (as the ensemble holds them), in turn in
one process so both see the same machine load; checks both give the same numbers.

usage: PYTHONPATH=. python docs/results/2026-12-17/folding_ab.py [WEIGHTS_DIR]
"""
import copy
import json
import sys
import time

import numpy as np
import torch

from graspdiagram.learning.cpcvv.bn_folding import fold_batch_norms
from graspdiagram.learning.cpcvv.weights import load_nets

torch.set_num_threads(2)
bb, saved, card = load_nets(sys.argv[1] if len(sys.argv) > 1 else None)
cfg = card["network"]
folded = [fold_batch_norms(copy.deepcopy(n)) for n in saved]
size = cfg["input_size"]
g = torch.Generator().manual_seed(0)
with torch.no_grad():
    cand = bb.trunk(torch.randint(0, 256, (10, 3, size, size), dtype=torch.uint8, generator=g))
    stored = bb.trunk(torch.randint(0, 256, (15, 3, size, size), dtype=torch.uint8, generator=g))
    eq = torch.stack([n.embed(cand) for n in saved])
    es = torch.stack([n.embed(stored) for n in saved])
a = eq[:, :, None].expand(-1, 10, 15, -1).reshape(len(saved), 150, -1)
b = es[:, None].expand(-1, 10, 15, -1).reshape(len(saved), 150, -1)
parts = {
    "tails_unfolded": lambda: torch.stack([n.embed(cand) for n in saved]),
    "tails_folded": lambda: torch.stack([n.embed(cand) for n in folded]),
    "heads_unfolded": lambda: torch.stack([n.head(a[i], b[i]) for i, n in enumerate(saved)]),
    "heads_folded": lambda: torch.stack([n.head(a[i], b[i]) for i, n in enumerate(folded)]),
}
times = {k: [] for k in parts}
with torch.no_grad():
    diff = {p: float((parts[f"{p}_unfolded"]() - parts[f"{p}_folded"]()).abs().max()) for p in ("tails", "heads")}
    for _ in range(60):
        for k, f in parts.items():
            t0 = time.perf_counter()
            f()
            times[k].append(time.perf_counter() - t0)
print(json.dumps({"max_abs_difference": diff,
                  **{f"ms_{k}": round(1000 * float(np.median(v)), 1) for k, v in times.items()}}))

#!/usr/bin/env python3
"""Times qpth (forward + backward) on the problems exported by `cargo bench --bench diff`.

Optional, not run in CI. Needs `pip install torch qpth`.

    cargo bench --bench diff                       # writes <tmp>/modeplan_diff_bench.json
    python3 benches/compare/qpth_bench.py [PATH]   # prints median times per batch

Each group of the file is one batch ({"Q","q","A","b","G","h","dl_dz"} per
problem); it is solved by one batched qpth call and differentiated with
loss = sum(z * dl_dz). Equality-only problems get one dummy inequality
0'z <= 1 because qpth needs G. Single thread (torch.set_num_threads(1)),
float64, CPU, like the Rust sequential figures.
"""
import json
import os
import statistics
import sys
import tempfile
import time

import torch
from qpth.qp import QPFunction, QPSolvers


def batch_tensors(cases):
    t = lambda key: torch.tensor([c[key] for c in cases], dtype=torch.float64)
    n = len(cases[0]["q"])
    q_mat, q, dl = t("Q"), t("q"), t("dl_dz")
    if len(cases[0]["G"]) == 0:
        g = torch.zeros(len(cases), 1, n, dtype=torch.float64)
        h = torch.ones(len(cases), 1, dtype=torch.float64)
    else:
        g, h = t("G"), t("h")
    if len(cases[0]["A"]) == 0:
        a, b = torch.empty(0, dtype=torch.float64), torch.empty(0, dtype=torch.float64)
    else:
        a, b = t("A"), t("b")
    return q_mat, q, g, h, a, b, dl


def time_batch(cases, repeats=20):
    q_mat, q, g, h, a, b, dl = batch_tensors(cases)
    times = []
    for _ in range(repeats + 2):
        qm = q_mat.clone().requires_grad_()
        qq = q.clone().requires_grad_()
        start = time.perf_counter()
        z = QPFunction(verbose=-1, solver=QPSolvers.PDIPM_BATCHED, maxIter=50)(qm, qq, g, h, a, b)
        (z * dl).sum().backward()
        times.append(time.perf_counter() - start)
    return statistics.median(times[2:])


def main():
    torch.set_num_threads(1)
    path = sys.argv[1] if len(sys.argv) > 1 else os.path.join(tempfile.gettempdir(), "modeplan_diff_bench.json")
    doc = json.load(open(path))
    for name, cases in doc.items():
        med = time_batch(cases)
        print(f"qpth {name:>14}: batch of {len(cases)}: median {med * 1e3:.3f} ms (forward + backward)")


if __name__ == "__main__":
    main()

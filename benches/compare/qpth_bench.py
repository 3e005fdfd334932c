#!/usr/bin/env python3
"""Times qpth (forward + backward) on the problems exported by `cargo bench --bench diff`.

Optional, not run in CI. Needs `pip install torch qpth`.

    cargo bench --bench diff                       # writes <tmp>/modeplan_diff_bench.json
    python3 benches/compare/qpth_bench.py [PATH] [--repeats N]

Each group of the file is one batch ({"Q","q","A","b","G","h","dl_dz"} per
problem, and "z", modeplan's solution, when exported); it is solved by one
batched qpth call (PDIPM_BATCHED) and differentiated with
loss = sum(z * dl_dz). Equality-only problems get one dummy inequality
0'z <= 1 because qpth needs G. Single thread (torch.set_num_threads(1)),
float64, CPU, like the Rust sequential figures. Two qpth settings are
timed: its defaults (check_Q_spd=True: an eigendecomposition of every Q per
call) and check_Q_spd=False; the median over the repeats is printed, with
the largest difference between qpth's z and modeplan's.
"""
import argparse
import json
import os
import statistics
import tempfile
import time

import torch
from qpth.qp import QPFunction, QPSolvers


def batch_tensors(cases):
    def t(key):
        return torch.tensor([c[key] for c in cases], dtype=torch.float64)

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


def time_batch(cases, repeats, check_spd):
    q_mat, q, g, h, a, b, dl = batch_tensors(cases)
    times = []
    z = None
    for _ in range(repeats + 2):
        qm = q_mat.clone().requires_grad_()
        qq = q.clone().requires_grad_()
        start = time.perf_counter()
        z = QPFunction(verbose=-1, solver=QPSolvers.PDIPM_BATCHED, check_Q_spd=check_spd)(qm, qq, g, h, a, b)
        (z * dl).sum().backward()
        times.append(time.perf_counter() - start)
    dz = None
    if all("z" in c for c in cases):
        ours = torch.tensor([c["z"] for c in cases], dtype=torch.float64)
        dz = (z.detach() - ours).abs().max().item()
    return statistics.median(times[2:]), dz


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("path", nargs="?", default=os.path.join(tempfile.gettempdir(), "modeplan_diff_bench.json"))
    ap.add_argument("--repeats", type=int, default=30)
    args = ap.parse_args()
    torch.set_num_threads(1)
    with open(args.path) as f:
        doc = json.load(f)
    print(f"torch {torch.__version__}, threads {torch.get_num_threads()}, repeats {args.repeats}")
    for name, cases in doc.items():
        for check_spd in (True, False):
            med, dz = time_batch(cases, args.repeats, check_spd)
            extra = "" if dz is None else f", max |z_qpth - z_modeplan| {dz:.1e}"
            print(
                f"qpth {name:>14} check_Q_spd={str(check_spd):<5}: batch of {len(cases)}: "
                f"median {med * 1e3:.3f} ms (forward + backward){extra}"
            )


if __name__ == "__main__":
    main()

"""Sweep the load bearing's Coulomb level and plot each scheme's improvement
over No-Comp in the load and motor 2-norms.

    pip install ./crates/hafc-py[plot]
    python examples/sweep.py [--executions N] [--out sweep.png]
"""

from __future__ import annotations

import argparse
from concurrent.futures import ThreadPoolExecutor

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import hafc


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--executions", type=int, default=20)
    ap.add_argument("--out", default="sweep.png")
    args = ap.parse_args()
    levels = np.array([0.4, 0.8, 1.2, 1.6, 2.0])  # N m, load side

    def run(fc: float) -> dict:
        # both levels at once: setting one alone could leave Fs < Fc
        tb = hafc.Testbed().updated({"friction": {"load": {"fc": float(fc), "fs": 1.5 * float(fc)}}})
        return hafc.reproduce(tb, executions=args.executions)["table"]

    # reproduce releases the GIL: the sweep runs on every core
    with ThreadPoolExecutor() as pool:
        tables = list(pool.map(run, levels))

    fig, ax = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for scheme in ["FF-C", "FB-A", "FF-A", "Hybrid"]:
        for a, metric in zip(ax, ["load_2norm", "motor_2norm"]):
            a.plot(levels, [t[scheme][f"{metric}_improvement_percent"] for t in tables], "o-", label=scheme)
            a.set_title(metric)
            a.set_xlabel("load bearing Coulomb friction (N m)")
    ax[0].set_ylabel("improvement over No-Comp (%)")
    ax[1].legend()
    fig.tight_layout()
    fig.savefig(args.out)
    for fc, t in zip(levels, tables):
        print(f"Fc_l = {fc:.1f} N m: Hybrid load {t['Hybrid']['load_2norm_improvement_percent']:5.1f} %, "
              f"FF-A load {t['FF-A']['load_2norm_improvement_percent']:5.1f} %")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

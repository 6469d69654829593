"""Prints the drift table of a soak from its summary.json (scripts/soak-report)."""

import json
import sys
from pathlib import Path

BLOCK = 1000


def main(path: Path) -> None:
    s = json.loads(path.read_text())
    n = s["executions"]
    block = min(BLOCK, n)
    print(f"soak: {n} executions per scheme, seed {s['seed']}; values at the end of each block of {block}")
    head = f"{'scheme':<8} {'executions':>11} {'k0hat':>11} {'k1hat':>9} {'rhat_l':>8} {'offset (rad)':>13} {'load 2-norm':>12} {'switches':>9}"
    print(head)
    for name, r in s["schemes"].items():
        ex = r["per_execution"]
        if name not in ("FB-A", "FF-A", "Hybrid"):
            continue
        for b in range(0, n, block):
            chunk = ex[b : b + block]
            last = chunk[-1]
            l2 = sum(e["load_2norm"] for e in chunk) / len(chunk)
            switches = sum(e["mode"] != e["next_mode"] for e in chunk)
            print(
                f"{name:<8} {b + 1:>5}-{b + len(chunk):<5} {last['k_hat'][0]:>11.4e} "
                f"{last['k_hat'][1]:>9.1f} {last['r_hat_l']:>8.3f} {last['estimator_offset']:>13.3e} "
                f"{l2:>12.4e} {switches:>9}"
            )
        blocks = [ex[min(b + block, n) - 1] for b in range(0, n, block)]
        if len(blocks) > 2:
            # drift per block after the first (the first holds the convergence)
            steady = blocks[1:]
            span = len(steady) - 1
            if span > 0:
                d = lambda f: (f(steady[-1]) - f(steady[0])) / span
                rng = lambda f: f"{min(map(f, steady)):.4g}..{max(map(f, steady)):.4g}"
                print(
                    f"{name:<8} range over blocks 2-{len(blocks)}: k0hat {rng(lambda e: e['k_hat'][0])}, "
                    f"k1hat {rng(lambda e: e['k_hat'][1])}, rhat_l {rng(lambda e: e['r_hat_l'])}, "
                    f"offset {rng(lambda e: e['estimator_offset'])} rad"
                )
                print(
                    f"{name:<8} drift per {block} executions after the first block: "
                    f"k0hat {d(lambda e: e['k_hat'][0]):+.2e}, k1hat {d(lambda e: e['k_hat'][1]):+.2f}, "
                    f"rhat_l {d(lambda e: e['r_hat_l']):+.4f}, offset {d(lambda e: e['estimator_offset']):+.2e} rad"
                )


if __name__ == "__main__":
    main(Path(sys.argv[1]))

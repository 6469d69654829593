"""Prints the medians criterion stored under target/criterion as one table."""

import json
import sys
from pathlib import Path


def fmt(ns: float) -> str:
    for unit, scale in (("s", 1e9), ("ms", 1e6), ("us", 1e3)):
        if ns >= scale:
            return f"{ns / scale:.3g} {unit}"
    return f"{ns:.3g} ns"


def main(root: Path) -> None:
    rows = []
    for est in sorted(root.glob("**/new/estimates.json")):
        bench = est.parent.parent.relative_to(root).as_posix()
        median = json.loads(est.read_text())["median"]["point_estimate"]
        rows.append((bench, median))
    if not rows:
        sys.exit(f"{root}: no criterion results")
    print("| benchmark | median |")
    print("|---|---:|")
    for bench, median in rows:
        print(f"| {bench} | {fmt(median)} |")


if __name__ == "__main__":
    main(Path(sys.argv[1]))

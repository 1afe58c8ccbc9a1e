#!/usr/bin/env python3
"""Benchmark (not a test): mocap-seg against ruptures' KernelCPD on the same positions.

    python3 benches/ruptures_compare.py [--bin target/release/mocap-seg] [TAKE ...]

For each take, the positions at 30 fps come from `mocap-seg positions TAKE --fps 30
--fill-gaps` (frames x 3*points); ruptures' KernelCPD (rbf kernel, its C implementation,
penalty ln n, min_size 2) segments them, and `mocap-seg segment` segments the take with its
defaults and with `--method paper`. Times are the best of --repeat runs, each measured in this
one run: ruptures' fit + predict, mocap-seg's own `compute_seconds` (features, novelty, peaks,
kinds: what the library spends; loading the file is left out of both). ruptures is not a
dependency of the crate: `pip install ruptures numpy`.
"""
import argparse
import io
import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import ruptures as rpt

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_TAKES = [
    ROOT / "../shared/data/mendoza/man_heaven_six.tsv",
    ROOT / "assets/86_01.amc",
    ROOT / "assets/test_mocapbank.bvh",
]


def positions(binary, take):
    out = subprocess.run([binary, "positions", str(take), "--fps", "30", "--fill-gaps"],
                         check=True, capture_output=True, text=True).stdout
    data = np.loadtxt(io.StringIO(out), delimiter=",", skiprows=1)
    return np.ascontiguousarray(data[:, 1:])  # drop the time column


def mocap_seg_seconds(binary, take, extra, repeat):
    best, doc = math.inf, None
    for _ in range(repeat):
        out = subprocess.run([binary, "segment", str(take), *extra], check=True, capture_output=True, text=True).stdout
        doc = json.loads(out)
        best = min(best, doc["timing"]["compute_seconds"])
    level = doc["levels"][0] if "levels" in doc else doc
    return best, len(level["boundaries"])


def ruptures_seconds(x, repeat):
    best, bkps = math.inf, []
    for _ in range(repeat):
        t = time.perf_counter()
        bkps = rpt.KernelCPD(kernel="rbf", min_size=2).fit(x).predict(pen=math.log(len(x)))
        best = min(best, time.perf_counter() - t)
    return best, len(bkps) - 1  # the last "breakpoint" is the end


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=str(ROOT / "target/release/mocap-seg"))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("takes", nargs="*", type=Path)
    a = ap.parse_args()
    takes = a.takes or DEFAULT_TAKES
    print(f"{'take':24} {'frames':>6} {'ruptures s':>10} {'#b':>4} {'default s':>10} {'#b':>4} "
          f"{'paper s':>9} {'#b':>4} {'x default':>9} {'x paper':>8}")
    for take in takes:
        if not take.exists():
            sys.exit(f"{take}: no such file")
        x = positions(a.bin, take)
        r, rb = ruptures_seconds(x, a.repeat)
        d, db = mocap_seg_seconds(a.bin, take, [], a.repeat)
        p, pb = mocap_seg_seconds(a.bin, take, ["--method", "paper"], a.repeat)
        print(f"{take.name:24} {len(x):6} {r:10.4f} {rb:4} {d:10.4f} {db:4} {p:9.4f} {pb:4} {r / d:9.1f} {r / p:8.1f}")


if __name__ == "__main__":
    main()

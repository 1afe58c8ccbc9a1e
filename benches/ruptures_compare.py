#!/usr/bin/env python3
"""Benchmark (not a test): mocap-seg against ruptures' KernelCPD on the same positions.

    python3 benches/ruptures_compare.py [--bin target/release/mocap-seg] [TAKE ...]
    python3 benches/ruptures_compare.py --bin ... --batch LIBRARY_DIR


For each take, the positions at 30 fps come from `mocap-seg positions TAKE --fps 30
--fill-gaps` (frames x 3*points); ruptures' KernelCPD (rbf kernel, its C implementation,
penalty ln n, min_size 2) segments them, and `mocap-seg segment` segments the take with its
defaults and with `--method paper`. Times are the best of --repeat runs, each measured in this
one run: ruptures' fit + predict, mocap-seg's own `compute_seconds` (features, novelty, peaks,
kinds: what the library spends; loading the file is left out of both). ruptures is not a
dependency of the crate: `pip install ruptures numpy`.

With --batch, a whole library instead: `mocap-seg batch DIR` with the defaults on one and on
two threads (`--jobs`, a fresh output folder each; its own figure of mocap hours per minute of
wall time, loading, analysis and writing included), and ruptures over the positions of every
file `batch` segmented (fit + predict only, one thread; loading left out).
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
    """Best compute time and boundary count, or (None, its one-line error) when the take
    cannot be segmented so (the paper's 8 s window on a 3 s clip)."""
    best, doc = math.inf, None
    for _ in range(repeat):
        run = subprocess.run([binary, "segment", str(take), *extra], capture_output=True, text=True)
        if run.returncode != 0:
            return None, run.stderr.strip()
        doc = json.loads(run.stdout)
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


def batch_hours_per_minute(binary, library, jobs):
    """`mocap-seg batch`'s own figure (mocap hours per minute of wall time) and its summary rows."""
    import csv
    import re
    import tempfile
    with tempfile.TemporaryDirectory() as out:
        run = subprocess.run([binary, "batch", str(library), "--out", f"{out}/results", "--jobs", str(jobs)],
                             capture_output=True, text=True, check=True)
        m = re.search(r"([0-9.]+) mocap hours/min", run.stdout + run.stderr)
        with open(f"{out}/results/summary.csv") as f:
            rows = [r for r in csv.DictReader(f) if r["status"] == "ok"]
    return float(m.group(1)), rows


def library(a):
    for jobs in (1, 2):
        hpm, rows = batch_hours_per_minute(a.bin, a.batch, jobs)
        # each file's own computation (features, novelty, peaks, kinds), from its realtime factor
        compute = sum(float(r["duration_s"]) / float(r["realtime_factor"]) for r in rows)
        data_h = sum(float(r["duration_s"]) for r in rows) / 3600
        print(f"mocap-seg batch --jobs {jobs}: {len(rows)} files, {hpm:.1f} mocap h/min of wall time "
              f"(loading and writing included); their computation {compute:.2f} s, "
              f"{data_h / compute * 60:.1f} h/min per thread")
    seconds, frames = 0.0, 0
    for r in rows:
        x = positions(a.bin, a.batch / r["file"])
        t, _ = ruptures_seconds(x, 1)
        seconds += t
        frames += len(x)
    hours = frames / 30 / 3600
    print(f"ruptures KernelCPD on the same {len(rows)} files' positions: {seconds:.2f} s, "
          f"{hours / seconds * 60:.1f} mocap h/min (fit + predict, one thread)")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default=str(ROOT / "target/release/mocap-seg"))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--batch", type=Path, help="a library folder to run `batch` on instead")
    ap.add_argument("takes", nargs="*", type=Path)
    a = ap.parse_args()
    if a.batch:
        return library(a)
    takes = a.takes or DEFAULT_TAKES
    print(f"{'take':24} {'frames':>6} {'ruptures s':>10} {'#b':>4} {'default s':>10} {'#b':>4} "
          f"{'paper s':>9} {'#b':>4} {'x default':>9} {'x paper':>8}")
    total = {"frames": 0, "ruptures": 0.0, "default": 0.0}
    notes = []
    for take in takes:
        if not take.exists():
            sys.exit(f"{take}: no such file")
        x = positions(a.bin, take)
        r, rb = ruptures_seconds(x, a.repeat)
        d, db = mocap_seg_seconds(a.bin, take, [], a.repeat)
        p, pb = mocap_seg_seconds(a.bin, take, ["--method", "paper"], a.repeat)
        cell = lambda t, n, w: (f"{t:{w}.4f} {n:4}" if t is not None else f"{'-':>{w}} {'-':>4}")
        ratio = lambda t: f"{r / t:.1f}" if t else "-"
        for t, msg in ((d, db), (p, pb)):
            if t is None:
                notes.append(msg)
        print(f"{take.name:24} {len(x):6} {r:10.4f} {rb:4} {cell(d, db, 10)} {cell(p, pb, 9)} "
              f"{ratio(d):>9} {ratio(p):>8}")
        if d is not None:
            total["frames"] += len(x)
            total["ruptures"] += r
            total["default"] += d
    if total["default"] > 0:
        hours = total["frames"] / 30 / 3600
        print(f"all takes the default segments ({total['frames']} frames, {hours * 60:.1f} min of motion): "
              f"ruptures {total['ruptures']:.3f} s ({hours / total['ruptures'] * 60:.1f} h/min), "
              f"mocap-seg default {total['default']:.3f} s ({hours / total['default'] * 60:.1f} h/min), "
              f"one thread each for ruptures, every core for mocap-seg's novelty")
    for n in notes:
        print("note:", n)


if __name__ == "__main__":
    main()

# %% [markdown]
# # Segmenting a take from Python, and ruptures on the same array
#
# A notebook in the percent format: open it in Jupyter (with jupytext) or VS Code, or run it
# as a script. It needs the `mocap_seg` wheel (see the README), numpy, matplotlib and ruptures:
#
#     pip install mocap_seg-*.whl matplotlib ruptures
#     python examples/python/segment_and_compare.py [TAKE] [LABELS] [OUT.png]
#
# Without arguments it segments the bundled CMU take 86_01 (walk, jump, punch, kick) and, if
# the shared data folder is beside the checkout, scores both methods against its labels.

# %%
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # a file, not a window: this also runs headless
import matplotlib.pyplot as plt
import numpy as np
import ruptures as rpt

import mocap_seg

root = Path(__file__).resolve().parents[2]
take = Path(sys.argv[1]) if len(sys.argv) > 1 else root / "assets/86_01.amc"
labels = Path(sys.argv[2]) if len(sys.argv) > 2 else root.parent / "shared/data/cmu/labels_86_zhou.txt"

# %% [markdown]
# ## Load and segment
# `load` gives the world positions as a (frames, points, 3) array; `segment` gives the same
# document `mocap-seg segment` writes. `curves=True` keeps the smoothed novelty.

# %%
clip = mocap_seg.load(take)
print(clip, clip.positions.shape)
t0 = time.perf_counter()
doc = mocap_seg.segment(clip, curves=True)
ours_s = time.perf_counter() - t0
ours = [b["time"] for b in doc["boundaries"]]
print(f"mocap_seg: {len(ours)} boundaries in {ours_s * 1e3:.0f} ms:", [f"{t:.2f}" for t in ours])

# %% [markdown]
# ## ruptures on the same array
# KernelCPD with an rbf kernel and a penalty, on the positions at 30 fps, centred per point
# (the same frames our analysis sees, without its body-centric features).

# %%
step = max(1, round(clip.fps / 30))
x = clip.positions[::step].reshape(-1, clip.positions[0].size)
x = (x - x.mean(axis=0)) / (x.std(axis=0) + 1e-9)
t0 = time.perf_counter()
algo = rpt.KernelCPD(kernel="rbf", min_size=int(2 * 30)).fit(x)
ends = algo.predict(pen=np.log(len(x)))  # the BIC-like penalty ln n
theirs_s = time.perf_counter() - t0
theirs = [e * step / clip.fps for e in ends[:-1]]
print(f"ruptures:  {len(theirs)} boundaries in {theirs_s * 1e3:.0f} ms:", [f"{t:.2f}" for t in theirs])

# %% [markdown]
# ## Scores against the labels (docs/EVALUATION.md)

# %%
if labels.is_file():
    for name, found in [("mocap_seg", doc), ("ruptures", theirs)]:
        r = mocap_seg.eval(found, labels, take=clip.path and Path(clip.path).stem, duration=clip.frames / clip.fps)
        m = r["scores"]["matches"][-1]
        print(f"{name:10} F1@{m['tolerance']} s {m['f1']:.3f}  covering {r['scores']['covering']:.3f}")
    truth = mocap_seg.eval(doc, labels, take=Path(clip.path).stem)["scores"]["truth"]
else:
    truth = []
    print(f"no labels at {labels}: scores skipped")

# %% [markdown]
# ## The novelty curve, with both methods' boundaries

# %%
curve = np.array([np.nan if v is None else v for v in doc["curves"]["novelty_filtered"]])
fps = doc["analysis"]["fps"]
fig, ax = plt.subplots(figsize=(10, 3.2))
ax.plot(np.arange(len(curve)) / fps, curve, color="black", lw=1, label="smoothed novelty (mocap_seg)")
for k, t in enumerate(ours):
    ax.axvline(t, color="tab:blue", lw=2, label="mocap_seg" if k == 0 else None)
for k, t in enumerate(theirs):
    ax.axvline(t, color="tab:orange", ls="--", lw=1.5, label="ruptures KernelCPD" if k == 0 else None)
for k, t in enumerate(truth):
    ax.axvline(t, color="tab:green", ls=":", lw=1.5, label="labels" if k == 0 else None)
ax.set_xlabel("seconds")
ax.set_title(f"{Path(clip.path).name}: {len(ours)} boundaries (mocap_seg), {len(theirs)} (ruptures)")
ax.legend(loc="upper right", fontsize=8)
fig.tight_layout()
out = Path(sys.argv[3]) if len(sys.argv) > 3 else Path("novelty.png")
fig.savefig(out, dpi=100)
print("wrote", out)

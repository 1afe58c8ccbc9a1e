"""The Python package against the `mocap-seg` command on the bundled and shared files: the
same documents (boundaries identical, novelty to 1e-12), the same errors, arrays that
round-trip, and a LiveSegmenter equal to `segment --mode online`.

Needs MOCAP_SEG_BIN (the command; .ci/run sets it) and the shared data folder
(../shared/data, or MOCAP_SEG_SHARED_DATA): without either the tests fail, never skip."""

import json
import math
import os
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import mocap_seg

ROOT = Path(__file__).resolve().parents[2]
BIN = os.environ.get("MOCAP_SEG_BIN")
SHARED = Path(os.environ.get("MOCAP_SEG_SHARED_DATA", ROOT.parent / "shared" / "data"))
ASSETS = ROOT / "assets"


def cli(*args, ok=True):
    assert BIN and Path(BIN).is_file(), f"MOCAP_SEG_BIN={BIN!r}: set it to the mocap-seg binary"
    r = subprocess.run([BIN, *map(str, args)], capture_output=True, text=True, cwd=ROOT)
    if ok:
        assert r.returncode == 0, r.stderr
    return r


def shared(rel):
    p = SHARED / rel
    assert p.is_file(), f"{p}: the shared data is needed (set MOCAP_SEG_SHARED_DATA)"
    return p


def cli_flags(options):
    out = []
    for k, v in options.items():
        flag = "--" + ("fps" if k == "analysis_fps" else k.replace("_", "-"))
        if v is True:
            out.append(flag)
        else:
            out += [flag, ",".join(map(str, v)) if isinstance(v, list) else str(v)]
    return out


def assert_same_document(ours, theirs):
    """Equal but for the timing; curves to 1e-12 (None where the curve is undefined)."""
    ours, theirs = dict(ours), dict(theirs)
    for d in (ours, theirs):
        d.pop("timing", None)
    oc = [lv.pop("curves", None) for lv in ours.get("levels", [ours])]
    tc = [lv.pop("curves", None) for lv in theirs.get("levels", [theirs])]
    assert ours == theirs
    for a, b in zip(oc, tc):
        assert (a is None) == (b is None)
        if a is not None:
            x, y = a["novelty_filtered"], b["novelty_filtered"]
            assert len(x) == len(y)
            assert all((u is None and v is None) or abs(u - v) <= 1e-12 * max(1.0, abs(v)) for u, v in zip(x, y))


FILES = [
    ASSETS / "test_mocapbank.bvh",
    ASSETS / "86_01.amc",
    "mendoza/man_heaven_six.tsv",
    "c3d/gait-pig.c3d",
    "c3d/vicon_trial.c3d",
    "fbx/samba_dancing.fbx",
    "gltf/CesiumMan.glb",
]
SETTINGS = [{}, {"method": "paper", "curves": True}, {"mode": "online", "window": 4, "curves": True}, {"levels": [10, 4]}]


@pytest.mark.parametrize("settings", SETTINGS, ids=lambda s: ",".join(s) or "defaults")
@pytest.mark.parametrize("file", FILES, ids=lambda f: Path(f).name)
def test_segment_is_the_commands_document(file, settings):
    path = file if isinstance(file, Path) else shared(file)
    r = cli("segment", path, *cli_flags(settings), ok=False)
    if r.returncode != 0:
        # a take the settings do not fit: the same one-line error
        with pytest.raises(mocap_seg.Error) as e:
            mocap_seg.segment(str(path), **settings)
        assert r.stderr.strip() == f"error: {e.value}"
        return
    ours = mocap_seg.segment(str(path), **settings)
    assert_same_document(ours, json.loads(r.stdout))
    levels = ours.get("levels", [ours])
    assert any(lv["boundaries"] for lv in levels), "something was found"


def test_positions_round_trip_and_segment_as_the_file():
    for path in [ASSETS / "test_mocapbank.bvh", shared("c3d/gait-pig.c3d")]:
        clip = mocap_seg.load(path)
        pos = clip.positions
        assert pos.shape == (clip.frames, len(clip.names), 3) and pos.dtype == np.float64
        # one read-only array: the clip cannot change under a later segment(clip)
        assert clip.positions is pos and not pos.flags.writeable
        with pytest.raises(ValueError):
            pos[0, 0, 0] = 1.0
        # the command's positions CSV holds the same numbers
        rows = cli("positions", path).stdout.splitlines()
        header = rows[0].split(",")
        assert header[1:] == [f"{n}.{a}" for n in clip.names for a in "xyz"]
        table = np.array([[float(v) if v else np.nan for v in r.split(",")] for r in rows[1:]])
        assert table.shape == (clip.frames, 1 + pos[0].size)
        np.testing.assert_allclose(table[:, 1:], pos.reshape(clip.frames, -1), rtol=1e-12, equal_nan=True)
        # the array back in gives the file's boundaries, as a Clip, flat, or as float32 lists
        want = mocap_seg.segment(path)["boundaries"]
        kw = dict(names=clip.names, parents=clip.parents)
        assert mocap_seg.segment_positions(pos, clip.fps, **kw)["boundaries"] == want
        assert mocap_seg.segment(clip)["boundaries"] == want
        flat = mocap_seg.segment(pos.reshape(clip.frames, -1), clip.fps, **kw)
        assert flat["boundaries"] == want and flat["source"]["format"] == "array"
        f32 = mocap_seg.segment_positions(pos.astype(np.float32).tolist(), clip.fps, **kw)
        assert want and [b["frame"] for b in f32["boundaries"]] == [b["frame"] for b in want]


def test_a_clip_segments_as_its_file():
    # a QTM TSV marks gaps with zeros: segment(clip) fills them as the file's format says
    path = shared("mendoza/man_heaven_six.tsv")
    clip = mocap_seg.load(path)
    assert (clip.positions == 0).any(), "the take has zero gaps"
    assert_same_document(mocap_seg.segment(clip), mocap_seg.segment(path))
    assert_same_document(mocap_seg.segment(clip, method="paper"), json.loads(cli("segment", path, "--method", "paper").stdout))
    with pytest.raises(mocap_seg.Error, match="carries its rate"):
        mocap_seg.segment(clip, 60.0)


def test_bad_input_raises_the_commands_message(tmp_path):
    missing = tmp_path / "missing.bvh"
    truncated = tmp_path / "truncated.bvh"
    truncated.write_bytes((ASSETS / "test_mocapbank.bvh").read_bytes()[:3000])
    for path in [missing, truncated]:
        r = cli("segment", path, ok=False)
        assert r.returncode == 2
        with pytest.raises(mocap_seg.Error) as e:
            mocap_seg.segment(path)
        assert r.stderr.strip() == f"error: {e.value}", (r.stderr, str(e.value))
        with pytest.raises(mocap_seg.Error):
            mocap_seg.load(path)
    bvh = ASSETS / "test_mocapbank.bvh"
    r = cli("segment", bvh, "--window", "-3", ok=False)
    with pytest.raises(mocap_seg.Error) as e:
        mocap_seg.segment(bvh, window=-3)
    assert r.stderr.strip() == f"error: {e.value}"
    with pytest.raises(mocap_seg.Error, match="unknown field `windw`"):
        mocap_seg.segment(bvh, windw=3)
    with pytest.raises(mocap_seg.Error, match="at most one of window"):
        mocap_seg.segment(bvh, window=3, levels=[2])
    for bad in [np.zeros((10, 4, 2)), np.zeros((0, 3, 3)), np.zeros(7), "not numbers"]:
        with pytest.raises(mocap_seg.Error):
            mocap_seg.segment_positions(bad, 30.0)
    ok = np.zeros((100, 2, 3))
    for kw in [dict(fps=float("nan")), dict(fps=30, names=["a"]), dict(fps=30, names=["a", "a"]),
               dict(fps=30, parents=[1, 0]), dict(fps=30, parents=[None, 5])]:
        with pytest.raises(mocap_seg.Error):
            mocap_seg.segment_positions(ok, **kw)
    with pytest.raises(mocap_seg.Error, match="frame rate"):
        mocap_seg.segment(ok)
    # how a file is read means nothing for an array: an error, not ignored
    with pytest.raises(mocap_seg.Error, match="how a file is read"):
        mocap_seg.segment_positions(ok, 30.0, source_fps=60)


def frames_of(clip):
    return [i / clip.fps for i in range(clip.frames)], clip.positions


@pytest.mark.parametrize("path,settings", [
    (ASSETS / "86_01.amc", {}),
    (ASSETS / "test_mocapbank.bvh", {"method": "paper"}),
    (ASSETS / "test_mocapbank.bvh", {"window": 4, "theta": 0.0}),
], ids=["86_01-defaults", "mocapbank-paper", "mocapbank-window4"])
def test_live_segmenter_is_segment_online(path, settings):
    clip = mocap_seg.load(path)
    want = json.loads(cli("segment", path, "--mode", "online", *cli_flags(settings)).stdout)["boundaries"]
    assert want, "the take has boundaries"
    live = mocap_seg.LiveSegmenter(clip.names, clip.parents, **settings)
    times, pos = frames_of(clip)
    got = []
    for t, frame in zip(times, pos):
        got += live.push(t, frame)
    got += live.finish()
    assert all(e["state"] == "confirmed" and e["stream"] == 1 for e in got)
    assert [(e["frame"], e["time"]) for e in got] == [(b["frame"], b["time"]) for b in want]
    assert [e["index"] for e in got] == list(range(1, len(got) + 1))
    assert live.faults == 0
    # all frames at once: the same, as a second stream
    again = live.push_frames(times, pos) + live.finish()
    assert [(e["frame"], e["stream"]) for e in again] == [(b["frame"], 2) for b in want]


@pytest.mark.parametrize("flags,kw", [([], {}), (["--provisional"], {"provisional": True}),
                                      (["--method", "paper"], {"method": "paper"})],
                         ids=["defaults", "provisional", "paper"])
def test_live_segmenter_events_are_the_live_commands_lines(flags, kw):
    # the bundled BVH streamed into `mocap-seg live`, and its frames pushed at the file's
    # frame times: every field of every line, latency and provisional ones included
    take = ASSETS / "test_mocapbank.bvh"
    text = take.read_text()
    frame_time = float(text.split("Frame Time:")[1].split()[0])
    r = subprocess.run([BIN, "live", *flags], input=text, capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    lines = [json.loads(line) for line in r.stdout.splitlines()]
    assert lines and all(line.pop("connection") == 1 for line in lines)
    clip = mocap_seg.load(take)
    live = mocap_seg.LiveSegmenter(clip.names, clip.parents, **kw)
    events = live.push_frames([k * frame_time for k in range(clip.frames)], clip.positions) + live.finish()
    assert events == lines
    if kw.get("provisional"):
        assert {e["state"] for e in events} >= {"provisional", "confirmed"}


def test_live_segmenter_reports_faults_and_refuses_bad_frames():
    clip = mocap_seg.load(ASSETS / "test_mocapbank.bvh")
    live = mocap_seg.LiveSegmenter(clip.names, clip.parents)
    live.push(0.0, clip.positions[0])
    live.push(0.0, clip.positions[1])  # time not after the last: skipped
    assert live.faults == 1 and "not after" in live.last_fault
    bad = clip.positions[2].copy()
    bad[0, 0] = np.nan
    live.push(1 / 30, bad)
    assert live.faults == 2 and "non-finite" in live.last_fault
    live.push(2 / 30, clip.positions[2][:5])  # too few values: a fault, not a crash
    assert live.faults == 3
    for parents in ([None], [None, 7], [1, 0]):  # too few, not a point, a cycle
        with pytest.raises(mocap_seg.Error, match="parents"):
            mocap_seg.LiveSegmenter(["a", "b"], parents)
    with pytest.raises(mocap_seg.Error, match="analysis_fps"):
        mocap_seg.LiveSegmenter(clip.names, clip.parents, fps=120)
    with pytest.raises(mocap_seg.Error):
        mocap_seg.LiveSegmenter(clip.names, clip.parents, window=-1)


def test_eval_is_the_commands(tmp_path):
    labels = shared("cmu/labels_86_zhou.txt")
    amc = ASSETS / "86_01.amc"
    doc = mocap_seg.segment(amc)
    result = tmp_path / "86_01.json"
    result.write_text(json.dumps(doc))
    want = json.loads(cli("eval", result, "--labels", labels, "--json").stdout)["takes"][0]
    for given in (doc, result):
        got = mocap_seg.eval(given, labels)
        assert got["take"] == "86_01" == want["take"]
        assert got["scores"] == want["scores"]
    # motion segmented now by the command, against the same labels
    motion = json.loads(cli("eval", amc, "--labels", labels, "--json", "--tolerance", "0.25,2").stdout)["takes"][0]
    assert mocap_seg.eval(doc, labels, tolerances=[0.25, 2])["scores"] == motion["scores"]
    # plain lists of times, hand-computed: one of two found within 0.5 s
    s = mocap_seg.eval([1.0, 5.2], [1.3, 3.0], duration=10, tolerances=[0.5])["scores"]
    assert s["matches"][0]["tp"] == 1 and s["matches"][0]["precision"] == 0.5 and s["matches"][0]["recall"] == 0.5
    with pytest.raises(mocap_seg.Error, match="duration"):
        mocap_seg.eval([1.0], [1.3])
    with pytest.raises(mocap_seg.Error, match="no labels for take"):
        mocap_seg.eval(doc, labels, take="99_99")
    with pytest.raises(mocap_seg.Error, match="label_rate"):
        mocap_seg.eval(doc, labels, label_rate=0)


def test_kinds_is_the_commands():
    files = [str(ASSETS / "86_01.amc"), str(shared("cmu/86_09.amc"))]
    want = json.loads(cli("kinds", *files, "--json").stdout)
    got = mocap_seg.kinds(files)
    assert got == want and len(got["kinds"]) >= 2
    with pytest.raises(mocap_seg.Error, match="body-centric"):
        mocap_seg.kinds(files, method="paper")
    with pytest.raises(mocap_seg.Error, match="analysis_fps"):
        mocap_seg.kinds(files, fps=120)
    with pytest.raises(mocap_seg.Error, match="no takes"):
        mocap_seg.kinds([])


def test_kinds_of_folders_and_libraries_is_the_commands(tmp_path):
    # a folder of takes, and the library `batch` writes of it: the command's documents
    takes = tmp_path / "takes"
    takes.mkdir()
    for f in [ASSETS / "86_01.amc", ASSETS / "86.asf", shared("cmu/86_09.amc")]:
        (takes / f.name).write_bytes(f.read_bytes())
    want = json.loads(cli("kinds", takes, "--json").stdout)
    assert mocap_seg.kinds([takes]) == want and len(want["kinds"]) >= 2
    out = tmp_path / "results"
    cli("batch", takes, "--out", out)
    want = json.loads(cli("kinds", out, "--json").stdout)
    assert mocap_seg.kinds([out]) == want
    # the library names the takes it was made from
    assert {s["file"] for k in want["kinds"] for s in k["segments"]} == {str(takes / "86_01.amc"), str(takes / "86_09.amc")}


def test_segments_where_and_kinds_by_locomotion_are_the_commands():
    takes = [str(shared(f"bandai2/dataset-2_{m}_normal_001.bvh")) for m in ("run", "walk", "wave-both-hands")]
    want = json.loads(cli("find", "--in", *takes, "--where", "gait=run", "--json").stdout)
    got = mocap_seg.segments_where(takes, "gait=run")
    assert got == want and got["results"] and all("_run_" in r["file"] for r in got["results"])
    assert all(r["locomotion"]["gait"] == "run" and "run" in r["auto_tags"] for r in got["results"])
    with pytest.raises(mocap_seg.Error, match="no key `pace`"):
        mocap_seg.segments_where(takes, "pace>1")
    want = json.loads(cli("kinds", *takes, "--by-locomotion", "--json").stdout)
    assert mocap_seg.kinds(takes, by_locomotion=True) == want


def test_the_gil_is_released_during_analysis():
    # 20 minutes of a moving marker set: long enough that a held GIL would stall this thread
    t = np.arange(20 * 60 * 30) / 30.0
    pos = np.stack([np.sin(t * (k + 1) / 7.0)[:, None] * np.ones(3) + k for k in range(20)], axis=1)
    took = {}

    def work():
        t0 = time.perf_counter()
        mocap_seg.segment_positions(pos, 30.0)
        took["s"] = time.perf_counter() - t0

    th = threading.Thread(target=work)
    th.start()
    last, gap = time.perf_counter(), 0.0
    while th.is_alive():
        now = time.perf_counter()
        gap, last = max(gap, now - last), now
    th.join()
    assert took["s"] > 0.2, f"the analysis took {took['s']:.3f} s: too short to tell"
    assert gap < took["s"] / 2, f"this thread stalled {gap:.3f} s of the analysis' {took['s']:.3f} s"

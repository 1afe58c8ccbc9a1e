"""The Blender add-on with the package in Blender's own process (Debian's Blender 3.4 on its
Python 3.11): the installed package copied into a folder the add-on's Blender script puts on
sys.path, and `integrations/blender/tests/test_inprocess.py` run headless. It checks that the
markers of the in-process path, on the file and on the armature's own animation, equal those
of the subprocess path. Fails (never skips) when MOCAP_SEG_REQUIRE_BLENDER is set."""

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

import mocap_seg

ROOT = Path(__file__).resolve().parents[2]


def test_the_add_on_segments_in_blenders_process(tmp_path):
    if shutil.which("blender") is None:
        if os.environ.get("MOCAP_SEG_REQUIRE_BLENDER"):
            pytest.fail("blender is not installed and MOCAP_SEG_REQUIRE_BLENDER is set")
        pytest.skip("blender is not installed")
    bin_path = os.environ.get("MOCAP_SEG_BIN")
    assert bin_path and Path(bin_path).is_file(), "set MOCAP_SEG_BIN to the mocap-seg binary"
    packages = tmp_path / "site-packages"
    shutil.copytree(Path(mocap_seg.__file__).parent, packages / "mocap_seg")
    env = dict(os.environ, PATH=f"{Path(bin_path).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    script = ROOT / "integrations/blender/tests/test_inprocess.py"
    take = ROOT / "assets/test_mocapbank.bvh"
    r = subprocess.run(
        ["blender", "-b", "--factory-startup", "--python-exit-code", "1", "--python", script, "--",
         packages, take, tmp_path],
        capture_output=True, text=True, env=env, timeout=600,
    )
    log = r.stdout + r.stderr
    assert r.returncode == 0 and "all checks passed" in log, log[-4000:]
    report = json.loads((tmp_path / "report.json").read_text())
    assert report["package"].startswith(str(packages))
    # the markers are the boundaries of the command's own document, in Blender's frames
    for label, flags in [("defaults", []), ("paper", ["--method", "paper"])]:
        doc = json.loads(subprocess.run([bin_path, "segment", take, *flags], capture_output=True, text=True,
                                        check=True).stdout)
        frames = [f for _, f in report[label]["armature"]]
        assert len(frames) == len(doc["boundaries"]) > 0
        scene_fps = 1 / 0.033333  # the take's Frame Time, as Blender's BVH importer sets the scene
        assert frames == [1 + round(b["time"] * scene_fps) for b in doc["boundaries"]], (frames, doc)

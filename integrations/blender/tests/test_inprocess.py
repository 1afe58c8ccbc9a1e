"""The add-on segmenting in Blender's own process through the `mocap_seg` package (the wheel),
in real Blender, headless:

    blender -b --factory-startup --python-exit-code 1 --python test_inprocess.py -- PACKAGES TAKE.bvh OUT_DIR

PACKAGES is a folder holding the installed `mocap_seg` package. For the defaults and for the
paper's method, the markers of the subprocess path (`mocap-seg` on PATH, run on the file) are
compared with those of the in-process path on the same file, and with those of the imported
armature's own animation sampled in Blender (`segment_armature`, no file). Writes
OUT_DIR/report.json; a failed check raises, which makes Blender exit with 1."""
import json
import os
import sys

import bpy

here = os.path.dirname(os.path.abspath(__file__))
args = sys.argv[sys.argv.index("--") + 1:]
packages, take, out = args[:3]
sys.path[:0] = [packages, here, os.path.dirname(here)]
import blender_take  # noqa: E402
import mocap_seg_blender as msb  # noqa: E402

module = msb.native()
assert module is not None, "the mocap_seg package does not import"
assert os.path.abspath(module.__file__).startswith(os.path.abspath(packages)), module.__file__
report = {"package": module.__file__, "version": module.__version__}
msb.register()


def fresh_take():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return blender_take.import_bvh(take)


# (a zero is an option too: the subprocess path must pass it as a flag)
for label, options in [("defaults", {}), ("paper", {"method": "paper"}),
                       ("window 4, no filter", {"window": 4, "filter": 0})]:
    arm = fresh_take()
    sub = msb.segment_file(bpy.context, take, armature=arm, actions=False, options=options, in_process=False)
    arm = fresh_take()
    inp = msb.segment_file(bpy.context, take, armature=arm, actions=False, options=options, in_process=True)
    assert inp["markers"] == sub["markers"], (label, inp["markers"], sub["markers"])
    arm = fresh_take()
    frames, names, parents, fps, first = msb.sample_armature(bpy.context, arm)
    # every frame of the take, every bone: as many as the BVH file declares
    declared = int(open(take).read().split("Frames:")[1].split()[0])
    assert len(names) == len(arm.pose.bones) and len(frames) == declared, (len(frames), declared)
    made = msb.segment_armature(bpy.context, arm, options=options, actions=True)
    assert made["markers"] == sub["markers"], (label, made["markers"], sub["markers"])
    assert len(made["actions"]) == len(made["markers"]) + 1, made["actions"]
    assert sub["markers"], f"{label}: the take has boundaries"
    report[label] = {"subprocess": sub["markers"], "in_process": inp["markers"], "armature": made["markers"],
                     "frames": len(frames), "bones": len(names), "fps": fps}

# the operator: the active armature, through the menu's path
arm = fresh_take()
bpy.context.view_layer.objects.active = arm
assert bpy.ops.mocap_seg.segment_armature(actions=False) == {"FINISHED"}
ops = sorted((m.frame, m.name) for m in bpy.context.scene.timeline_markers)
assert [f for f, _ in ops] == [f for _, f in report["defaults"]["subprocess"]], ops

with open(os.path.join(out, "report.json"), "w") as f:
    json.dump(report, f, indent=1)
print("mocap-seg in-process: all checks passed")

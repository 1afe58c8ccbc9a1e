"""The add-on in real Blender, headless:

    blender -b --factory-startup --python-exit-code 1 --python test_addon.py -- TAKE.bvh SEGMENTS.json OUT_DIR CONTACTS.json [CUT_INDEX.json [LOOP_TAKE.bvh LOOPS.json]]

imports the take, imports the segments (markers, one action per segment, NLA strips) through
the File > Import operator, checks marker frames and action ranges against the JSON, exports
FBX with all actions, re-imports it and checks one take per segment of the right length, and
runs `mocap-seg` itself (on PATH) through the add-on, for segments and for foot contacts
(markers against CONTACTS.json, `mocap-seg contacts`' own output), and imports the loops of a
walking take (LOOPS.json, `mocap-seg loops --out`' output): one cyclic action per loop holding
the clip mocap-seg wrote, seamless as Blender poses it. Writes OUT_DIR/report.json; any failed
check raises, which makes Blender exit with 1."""
import json
import os
import sys

import bpy

here = os.path.dirname(os.path.abspath(__file__))
sys.path[:0] = [here, os.path.dirname(here)]
import blender_take  # noqa: E402
import mocap_seg_blender as mocap_seg  # noqa: E402  (the add-on; the wheel is `mocap_seg`)

args = sys.argv[sys.argv.index("--") + 1:]
take, seg_path, out, contacts_path = args[:4]
cut_index = args[4] if len(args) > 4 else None
loop_take, loops_path = args[5:7] if len(args) > 6 else (None, None)
doc = json.load(open(seg_path))
report = {}


def fresh():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    # the factory settings keep registered classes: register once
    if not report.get("registered"):
        mocap_seg.register()
        report["registered"] = True


def import_take(path=take):
    return blender_take.import_bvh(path)


fresh()
arm = import_take()
scene = bpy.context.scene
fps = scene.render.fps / scene.render.fps_base
assert abs(fps / doc["source"]["fps"] - 1) < 1e-4, f"scene fps {fps} vs take {doc['source']['fps']}"
first = arm.animation_data.action.frame_range[0]
result = bpy.ops.import_scene.mocap_seg_segments(filepath=seg_path, markers=True, actions=True, nla=True)
assert result == {"FINISHED"}, result

# markers: one per boundary, at the boundary's time in scene frames
markers = sorted((m.frame, m.name) for m in scene.timeline_markers)
want = [(int(round(first + b["time"] * fps)), f"Segment {k + 1}") for k, b in enumerate(doc["boundaries"])]
assert markers == want, f"markers {markers} vs {want}"
report["markers"] = markers

# actions: one per segment, named like the cut pieces, their range the segment's
segs = doc["segments"]
acts = sorted((a for a in bpy.data.actions if a.use_frame_range), key=lambda a: a.frame_start)
assert len(acts) == len(segs), f"{len(acts)} actions for {len(segs)} segments"
stem = os.path.splitext(os.path.basename(take))[0]
for k, (a, s) in enumerate(zip(acts, segs)):
    src = doc["source"]["fps"]
    name = mocap_seg.piece_name(stem, k, len(segs), round(s["start_time"] * src), round(s["end_time"] * src))
    assert a.name == name, f"{a.name} vs {name}"
    assert a.frame_start == round(first + s["start_time"] * fps), (a.name, a.frame_start)
    assert a.frame_end == round(first + s["end_time"] * fps) - 1, (a.name, a.frame_end)
report["actions"] = [(a.name, a.frame_start, a.frame_end) for a in acts]
tracks = arm.animation_data.nla_tracks
assert len(tracks) == len(segs), f"{len(tracks)} NLA tracks"

# FBX with all actions: one take per segment (and the whole take)
fbx = os.path.join(out, "segments.fbx")
bpy.ops.export_scene.fbx(filepath=fbx, bake_anim=True, bake_anim_use_all_actions=True,
                         bake_anim_use_nla_strips=False, add_leaf_bones=False)
fresh()
bpy.ops.import_scene.fbx(filepath=fbx)
takes = {a.name: (a.frame_range[0], a.frame_range[1]) for a in bpy.data.actions}
report["fbx_takes"] = takes
for (name, start, end) in report["actions"]:
    hit = [k for k in takes if k.endswith(name) or name in k]
    assert hit, f"no take {name} in the exported FBX: {sorted(takes)}"
    a, b = takes[hit[0]]
    assert abs((b - a) - (end - start)) < 1.01, f"take {name}: {b - a} frames long, want {end - start}"
assert len(takes) == len(segs) + 1, f"{len(takes)} takes for {len(segs)} segments and the whole take"

# the add-on running mocap-seg itself: the same markers
fresh()
arm = import_take()
made = mocap_seg.segment_file(bpy.context, take, armature=arm, actions=False, in_process=False)
assert [f for f, _ in markers] == [f for _, f in made["markers"]], (markers, made["markers"])
report["segment_file_markers"] = made["markers"]

# foot contacts: a marker per Foot Strike / Foot Off, named by side, at its time
fresh()
arm = import_take()
contacts = json.load(open(contacts_path))
made = mocap_seg.contacts_file(bpy.context, take, armature=arm)
names = {("left", "Foot Strike"): "L strike", ("left", "Foot Off"): "L off",
         ("right", "Foot Strike"): "R strike", ("right", "Foot Off"): "R off"}
want = [(names[(e["side"], e["kind"])], int(round(first + e["time"] * fps))) for e in contacts["events"]]
assert made == want, f"contact markers {made} vs {want}"
report["contact_markers"] = made

# a cut's segments.json (the same boundaries) gives the same markers and actions
if cut_index:
    fresh()
    arm = import_take()
    made = mocap_seg.import_segments(bpy.context, cut_index, armature=arm, actions=True)
    assert [f for f, _ in markers] == [f for _, f in made["markers"]], (markers, made["markers"])
    assert [(n, a, b) for n, a, b in made["actions"]] == report["actions"], (made["actions"], report["actions"])
    report["cut_index_actions"] = made["actions"]

# loops: an action per loop, the clip mocap-seg wrote, repeating with the loop's period and
# seamless as Blender itself poses it (a third forward kinematics: the bones' world heads)
if loops_path:
    fresh()
    arm = import_take(loop_take)
    src = arm.animation_data.action
    first = src.frame_range[0]
    loops = json.load(open(loops_path))["loops"]
    made = mocap_seg.import_loops(bpy.context, loops_path, arm)
    assert len(made) == len(loops) > 0, (made, loops)
    stem = os.path.splitext(os.path.basename(loop_take))[0]
    count = max(lp["segment"] for lp in loops) + 1
    bones = arm.pose.bones
    root = next(b for b in bones if b.parent is None)
    while len(root.children) == 1:
        root = root.children[0]
    seams = []
    for (name, start, end), lp in zip(made, loops):
        a, b = lp["start_frame"], lp["end_frame"]
        assert name == mocap_seg.loop_name(stem, lp["segment"], count, a, b), name
        assert (start, end) == (first + a, first + b), (name, start, end, a, b)
        act = bpy.data.actions[name]
        assert len(act.fcurves) == len(src.fcurves)
        for fc in act.fcurves:
            assert [m.type for m in fc.modifiers] == ["CYCLES"], (name, fc.data_path)
            for k in (0, 1, (b - a) // 2, b - a - 1):
                v = fc.evaluate(start + k)
                assert abs(fc.evaluate(end + k) - v) < 1e-4, (name, fc.data_path, k, "not cyclic")
        assert abs(act["mocap_seg_root_forward"] - lp["root_motion"]["forward"]) < 1e-6, name
        arm.animation_data.action = act
        poses = []
        for f in range(int(start), int(end) + 1):
            bpy.context.scene.frame_set(f)
            w = arm.matrix_world
            poses.append([w @ pb.head for pb in bones] + [w @ root.head])

        def rel(i, j):
            p, q = poses[i], poses[j]
            return (sum(((x - p[-1]) - (y - q[-1])).length_squared for x, y in zip(p[:-1], q[:-1])) / len(bones)) ** 0.5

        steps = sorted(rel(i, i + 1) for i in range(len(poses) - 2))
        seam = rel(len(poses) - 2, len(poses) - 1) / steps[len(steps) // 2]
        seams.append(round(seam, 2))
        assert seam <= 1.5, (name, "the pose jumps where it wraps", seam)
    report["loop_seams"] = seams
    report["loop_actions"] = made
    # the add-on running `mocap-seg loops` itself: the same actions
    fresh()
    arm = import_take(loop_take)
    again = mocap_seg.loops_file(bpy.context, loop_take, arm)
    assert again == made, (again, made)

with open(os.path.join(out, "report.json"), "w") as f:
    json.dump(report, f, indent=1)
print("mocap-seg add-on: all checks passed")

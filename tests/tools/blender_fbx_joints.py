"""Blender's own FBX importer as an independent evaluation of FBX joint positions, for the tests:

    blender -b --python blender_fbx_joints.py -- FILE.fbx OUT.json FRAME [FRAME ...]

writes {"fps", "frame_start", "frame_end", "joints": {name: {frame: [x, y, z]}}}: the world
position of every bone's head (the joint) at each frame, in metres, converted from Blender's
Z-up to the project's Y-up (x, z, -y)."""
import json
import sys

import bpy

argv = sys.argv[sys.argv.index("--") + 1:]
path, out, frames = argv[0], argv[1], [int(f) for f in argv[2:]]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.fbx(filepath=path)
scene = bpy.context.scene
arm = next(o for o in scene.objects if o.type == "ARMATURE")
action = arm.animation_data.action if arm.animation_data else None
start = int(action.frame_range[0]) if action else scene.frame_start
result = {"fps": scene.render.fps / scene.render.fps_base, "frame_start": start,
          "frame_end": int(action.frame_range[1]) if action else scene.frame_end,
          "action": action.name if action else None, "joints": {}}
for f in frames:
    scene.frame_set(start + f)
    for pb in arm.pose.bones:
        p = arm.matrix_world @ pb.head
        result["joints"].setdefault(pb.name, {})[str(f)] = [p.x, p.z, -p.y]
with open(out, "w") as fh:
    json.dump(result, fh)

"""Writes small FBX files of the project's own making with Blender's exporter, for the tests
(no sample data copied):

    blender -b --python make_fbx.py -- OUTDIR

- `seed.fbx`: a three-bone arm (Root, Upper, Lower), 20 frames at 30 fps, the upper bone
  swinging 90 degrees and the root moving 1 m along X;
- `no_animation.fbx`: the same arm, not animated;
- `no_skeleton.fbx`: an animated empty and no armature."""
import math
import os
import sys

import bpy

out = sys.argv[sys.argv.index("--") + 1]


def reset():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.fps = 30
    scene.frame_start, scene.frame_end = 1, 20
    return scene


def arm(animated):
    scene = reset()
    data = bpy.data.armatures.new("Arm")
    obj = bpy.data.objects.new("Arm", data)
    scene.collection.objects.link(obj)
    bpy.context.view_layer.objects.active = obj
    bpy.ops.object.mode_set(mode="EDIT")
    prev = None
    for name, head, tail in [("Root", (0, 0, 0), (0, 0, 1)), ("Upper", (0, 0, 1), (0, 0, 1.5)),
                             ("Lower", (0, 0, 1.5), (0, 0, 2))]:
        b = data.edit_bones.new(name)
        b.head, b.tail = head, tail
        if prev:
            b.parent = b.parent = data.edit_bones[prev]
            b.use_connect = True
        prev = name
    bpy.ops.object.mode_set(mode="POSE")
    if animated:
        for f in range(1, 21):
            s = (f - 1) / 19
            root = obj.pose.bones["Root"]
            root.location = (s, 0, 0)
            root.keyframe_insert("location", frame=f)
            up = obj.pose.bones["Upper"]
            up.rotation_mode = "XYZ"
            up.rotation_euler = (s * math.pi / 2, 0, 0)
            up.keyframe_insert("rotation_euler", frame=f)
    bpy.ops.object.mode_set(mode="OBJECT")


def export(name):
    bpy.ops.export_scene.fbx(filepath=os.path.join(out, name), bake_anim=True, add_leaf_bones=False)


arm(True)
export("seed.fbx")
arm(False)
bpy.ops.export_scene.fbx(filepath=os.path.join(out, "no_animation.fbx"), bake_anim=False, add_leaf_bones=False)
scene = reset()
e = bpy.data.objects.new("Empty", None)
scene.collection.objects.link(e)
for f in (1, 20):
    e.location = (f, 0, 0)
    e.keyframe_insert("location", frame=f)
export("no_skeleton.fbx")

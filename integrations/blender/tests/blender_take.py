"""The take import the add-on's Blender tests share."""
import bpy


def import_bvh(path):
    """Imports a BVH take (scene rate and length from it) and returns its armature."""
    # Debian's Blender 3.4 runs on Python 3.11, where the BVH importer's open(path, 'rU')
    # fails: give that module an open() that drops the 'U' (Blender 3.5+ fixed the importer)
    import io_anim_bvh.import_bvh as importer
    importer.open = lambda p, mode="r", *a, **k: open(p, mode.replace("U", ""), *a, **k)
    bpy.ops.import_anim.bvh(filepath=path, update_scene_fps=True, update_scene_duration=True)
    arm = bpy.context.active_object
    assert arm is not None and arm.type == "ARMATURE", "the BVH import gives an armature"
    return arm

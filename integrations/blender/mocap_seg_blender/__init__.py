"""mocap-seg segments in Blender: a `segments.json` (from `mocap-seg segment`, `mocap-seg cut`
or the viewer's export) becomes timeline markers, one Action per segment and NLA strips on an
armature, so that Blender's FBX exporter ("All Actions") writes one take per segment.

File > Import > mocap-seg segments (.json), or from Python:

    import mocap_seg_blender as msb
    msb.import_segments(bpy.context, "take.segments.json", armature=obj, actions=True)
    msb.segment_file(bpy.context, "take.bvh", armature=obj)   # segments the take itself
    msb.segment_armature(bpy.context, obj)                    # the armature's own animation

Segmenting runs in Blender's own process when the `mocap_seg` Python package (the wheel) can be
imported, and otherwise runs the `mocap-seg` binary found on PATH.

Installs as a Blender 4.2+ extension (blender_manifest.toml) and as a legacy add-on in
Blender 3.x (bl_info)."""

import json
import math
import os
import shutil
import subprocess
import tempfile

import bpy
from bpy.props import BoolProperty, StringProperty
from bpy_extras.io_utils import ImportHelper

bl_info = {
    "name": "mocap-seg segments",
    "author": "bevy_mocap_seg contributors",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "File > Import > mocap-seg segments (.json)",
    "description": "Import mocap-seg segment boundaries as markers, actions and NLA strips",
    "category": "Import-Export",
}


class SegmentsError(Exception):
    """A segments file this add-on cannot use (the message says why)."""


def native():
    """The `mocap_seg` package (the wheel) when it can be imported, else None."""
    try:
        import mocap_seg
    except ImportError:
        return None
    return mocap_seg if hasattr(mocap_seg, "segment_positions") else None


def read_segments(path):
    """The boundaries (seconds from the take's first frame), the segments as (start, end)
    seconds, and the take's name, from any of mocap-seg's JSON documents."""
    with open(path, encoding="utf-8") as f:
        try:
            doc = json.load(f)
        except json.JSONDecodeError as e:
            raise SegmentsError(f"{path}: not valid JSON ({e})")
    return read_document(doc, path)


def read_document(doc, path):
    """As read_segments, for a document already parsed (`path` names it in messages)."""
    if not isinstance(doc, dict):
        raise SegmentsError(f"{path}: not a mocap-seg segments document")
    if doc.get("format", "mocap-seg segments") != "mocap-seg segments":
        raise SegmentsError(f"{path}: not a mocap-seg segments document (format {doc['format']!r})")
    if doc.get("version", 1) > 1:
        raise SegmentsError(f"{path}: version {doc['version']} is newer than this add-on reads (1)")
    level = doc["levels"][0] if "levels" in doc else doc
    source = doc.get("source", {})
    take = os.path.splitext(os.path.basename(source.get("path", path)))[0]
    if "segments" in level:
        segs = [(s["start_time"], s["end_time"]) for s in level["segments"]]
    elif "pieces" in doc:  # mocap-seg cut's segments.json: the segments without handles
        fps = source.get("fps") or doc.get("fps")
        segs = [(p["segment_start_frame"] / fps, p["segment_end_frame"] / fps) for p in doc["pieces"]]
    else:
        raise SegmentsError(f"{path}: no segments (expected 'segments' or 'pieces')")
    if not segs:
        raise SegmentsError(f"{path}: the document has no segments")
    bounds = [b["time"] for b in level.get("boundaries", doc.get("boundaries", []))]
    if not bounds:
        bounds = [a for a, _ in segs[1:]]
    return take, bounds, segs, source


def _scene_fps(scene):
    return scene.render.fps / scene.render.fps_base


def _start_frame(scene, armature):
    """The Blender frame of the take's first frame: its action's start, else the scene's."""
    ad = armature.animation_data if armature else None
    if ad and ad.action:
        return ad.action.frame_range[0]
    return scene.frame_start


def piece_name(take, index, count, start, end):
    """`<take>_<NN>_<first>-<last>` as `mocap-seg cut` names its pieces (source frames,
    last inclusive)."""
    width = max(2, len(str(count - 1)))
    return f"{take}_{index:0{width}d}_{start}-{end - 1}"


def import_segments(context, path, armature=None, markers=True, actions=True, nla=False, doc=None):
    """Imports a segments file (or `doc`, a document already in memory) onto `armature` (or
    the scene only): markers at the boundaries, and per segment an Action (a copy of the
    armature's, its frame range the segment's) and, if asked, an NLA strip. Returns what was
    made, for scripts and tests."""
    scene = context.scene
    take, bounds, segs, source = read_segments(path) if doc is None else read_document(doc, path)
    fps = _scene_fps(scene)
    first = _start_frame(scene, armature)
    frame = lambda t: first + t * fps  # noqa: E731
    made = {"markers": [], "actions": [], "strips": []}
    if markers:
        for k, t in enumerate(bounds):
            m = scene.timeline_markers.new(f"Segment {k + 1}", frame=int(round(frame(t))))
            made["markers"].append((m.name, m.frame))
    if armature is None or not (actions or nla):
        return made
    ad = armature.animation_data
    if not ad or not ad.action:
        raise SegmentsError(f"{armature.name} has no action to cut into segments")
    src = ad.action
    src_fps = source.get("fps") or fps
    for k, (a, b) in enumerate(segs):
        name = piece_name(take, k, len(segs), int(round(a * src_fps)), int(round(b * src_fps)))
        act = src.copy()
        act.name = name
        act.use_fake_user = True
        act.use_frame_range = True
        # whole frames; the last frame of a segment is the one before the next one's first
        act.frame_start = round(frame(a))
        act.frame_end = max(round(frame(a)), round(frame(b)) - 1)
        made["actions"].append((act.name, act.frame_start, act.frame_end))
        if nla:
            track = ad.nla_tracks.new()
            track.name = name
            strip = track.strips.new(name, int(math.floor(act.frame_start)), act)
            strip.action_frame_start, strip.action_frame_end = act.frame_start, act.frame_end
            made["strips"].append((strip.name, strip.frame_start, strip.frame_end))
    return made


def _flags(options):
    """Keyword options as `mocap-seg segment` flags (analysis_fps is its --fps)."""
    out = []
    for k, v in (options or {}).items():
        flag = "--" + ("fps" if k == "analysis_fps" else k.replace("_", "-"))
        if v is True:
            out.append(flag)
        elif v is not False and v is not None:  # (0 is a value: 0 == False in Python)
            out += [flag, ",".join(map(str, v)) if isinstance(v, (list, tuple)) else str(v)]
    return out


def segment_file(context, take_path, armature=None, binary="mocap-seg", extra_args=(), options=None,
                 in_process=None, **kw):
    """Segments a take file and imports the result. In Blender's process through the
    `mocap_seg` package when it imports (`in_process=None`: when it can; True: it must), else
    by running `mocap-seg segment` (the binary on PATH) with `options` as flags and
    `extra_args`."""
    module = native() if in_process is not False and not extra_args else None
    if in_process and module is None:
        raise SegmentsError("the mocap_seg package cannot be imported (pip install it into Blender's Python)")
    if module is not None:
        try:
            doc = module.segment(take_path, **(options or {}))
        except module.Error as e:
            raise SegmentsError(str(e))
        return import_segments(context, take_path, armature=armature, doc=doc, **kw)
    exe = shutil.which(binary)
    if exe is None:
        raise SegmentsError(f"{binary} is not on PATH (and the mocap_seg package cannot be imported)")
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "segments.json")
        args = [exe, "segment", take_path, "-o", out, *_flags(options), *extra_args]
        r = subprocess.run(args, capture_output=True, text=True)
        if r.returncode != 0:
            raise SegmentsError(r.stderr.strip() or f"mocap-seg exited with {r.returncode}")
        return import_segments(context, out, armature=armature, **kw)


def sample_armature(context, armature):
    """The world positions of the armature's bones (their heads) at every frame of its
    action's range, in mocap-seg's Y-up axes (Blender's Z-up turned as the glTF and BVH
    importers turn it): (positions as nested lists frames x bones x 3, bone names, parent
    indices, frames per second, first frame)."""
    ad = armature.animation_data
    if not ad or not ad.action:
        raise SegmentsError(f"{armature.name} has no action to segment")
    scene = context.scene
    bones = list(armature.pose.bones)
    index = {b.name: k for k, b in enumerate(bones)}
    parents = [index[b.parent.name] if b.parent else None for b in bones]
    # from the action's first frame, as the markers are placed (it may be a fraction)
    start, end = ad.action.frame_range
    world = armature.matrix_world
    keep = scene.frame_current, scene.frame_subframe
    frames = []
    try:
        for k in range(int(round(end - start)) + 1):
            t = start + k
            scene.frame_set(int(math.floor(t)), subframe=t - math.floor(t))
            row = []
            for b in bones:
                x, y, z = world @ b.head
                row.append((x, z, -y))
            frames.append(row)
    finally:
        scene.frame_set(keep[0], subframe=keep[1])
    # a rate within 0.01 % of a whole number is that number, as mocap-seg's loaders read a
    # printed frame time (Blender's BVH import sets 30.0003 fps for "Frame Time: 0.033333")
    fps = _scene_fps(scene)
    whole = round(fps)
    if whole > 0 and abs(fps - whole) < 1e-4 * whole:
        fps = float(whole)
    return frames, [b.name for b in bones], parents, fps, start


def segment_armature(context, armature, options=None, **kw):
    """Segments the armature's own animation in Blender's process (the `mocap_seg` package):
    its bones' world positions over its action's frame range, with no export to a file. Then
    imports the result as import_segments does (markers, actions, NLA strips as asked)."""
    module = native()
    if module is None:
        raise SegmentsError("the mocap_seg package cannot be imported (pip install it into Blender's Python)")
    positions, names, parents, fps, _ = sample_armature(context, armature)
    try:
        doc = module.segment_positions(positions, fps, names=names, parents=parents, name=armature.name,
                                       **(options or {}))
    except module.Error as e:
        raise SegmentsError(f"{armature.name}: {e}")
    return import_segments(context, armature.name, armature=armature, doc=doc, **kw)


CONTACT_MARKERS = {("left", "Foot Strike"): "L strike", ("left", "Foot Off"): "L off",
                   ("right", "Foot Strike"): "R strike", ("right", "Foot Off"): "R off"}


def import_contacts(context, path, armature=None):
    """Imports a `mocap-seg contacts` file: a timeline marker per Foot Strike and Foot Off
    (`L strike`, `L off`, `R strike`, `R off`). Returns the markers made."""
    with open(path) as f:
        doc = json.load(f)
    if not isinstance(doc, dict) or "events" not in doc:
        raise SegmentsError(f"{path}: not a contacts file (expected 'events')")
    scene = context.scene
    fps = _scene_fps(scene)
    first = _start_frame(scene, armature)
    made = []
    for e in doc["events"]:
        name = CONTACT_MARKERS.get((e.get("side"), e.get("kind")))
        if name is None:
            raise SegmentsError(f"{path}: an event of unknown side or kind: {e}")
        m = scene.timeline_markers.new(name, frame=int(round(first + e["time"] * fps)))
        made.append((m.name, m.frame))
    return made


def contacts_file(context, take_path, armature=None, binary="mocap-seg"):
    """Runs `mocap-seg contacts` on a take (the binary on PATH) and imports its markers."""
    exe = shutil.which(binary)
    if exe is None:
        raise SegmentsError(f"{binary} is not on PATH")
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "contacts.json")
        r = subprocess.run([exe, "contacts", take_path, "-o", out], capture_output=True, text=True)
        if r.returncode != 0:
            raise SegmentsError(r.stderr.strip() or f"mocap-seg exited with {r.returncode}")
        return import_contacts(context, out, armature=armature)


def loop_name(take, segment, count, start, end):
    """`<take>_<NN>_loop_<first>-<last>` as `mocap-seg loops --out` names its clips."""
    width = max(2, len(str(count - 1)))
    return f"{take}_{segment:0{width}d}_loop_{start}-{end - 1}"


def _clip_action(context, path):
    """The action Blender's BVH importer makes of a loop clip `mocap-seg loops --out` wrote
    (a temporary armature, removed again; the scene's rate and range left as they are)."""
    import io_anim_bvh.import_bvh as importer
    # Debian's Blender 3.4 on Python 3.11: the importer's open(path, 'rU') fails without this
    importer.open = lambda p, mode="r", *a, **k: open(p, mode.replace("U", ""), *a, **k)
    active = context.view_layer.objects.active
    before = set(bpy.data.objects)
    bpy.ops.import_anim.bvh(filepath=path, update_scene_fps=False, update_scene_duration=False, frame_start=1)
    made = [o for o in bpy.data.objects if o not in before]
    arm = next((o for o in made if o.type == "ARMATURE"), None)
    if arm is None or not arm.animation_data or not arm.animation_data.action:
        raise SegmentsError(f"{path}: Blender's BVH importer made no action of it")
    action = arm.animation_data.action
    # (the importer names it after the file, the name the loop's own action takes)
    action.name = "mocap_seg_clip"
    for o in made:
        data = o.data
        bpy.data.objects.remove(o)
        if data is not None and data.users == 0:
            bpy.data.armatures.remove(data)
    context.view_layer.objects.active = active
    return action


def import_loops(context, path, armature):
    """Imports a `mocap-seg loops --out DIR` file onto `armature`: per loop an Action holding
    the loop's clip as mocap-seg wrote it (seamless: in place, its turn taken out, its seam
    eased, so Blender plays what a game plays; `--raw` clips hold the take's own frames), its
    frame range the loop at the take's frames (the end is the frame where the next cycle
    starts, as Blender's cyclic actions count it), keyed again at that end with the first
    frame's values, and a Cycles modifier on every F-curve. The root motion taken out is kept
    on the action (`mocap_seg_root_forward`, `_left`, `_turn_deg`: per frame, in the
    character's frame, the file's units and degrees).
    Returns (name, frame_start, frame_end) of each action made."""
    with open(path) as f:
        doc = json.load(f)
    if not isinstance(doc, dict) or "loops" not in doc:
        raise SegmentsError(f"{path}: not a loops file (expected 'loops')")
    ad = armature.animation_data if armature else None
    if not ad or not ad.action:
        raise SegmentsError("the loops need an armature with the take's action")
    scene = context.scene
    src = ad.action
    scale = _scene_fps(scene) / (doc.get("fps") or _scene_fps(scene))
    first = src.frame_range[0]
    take = os.path.splitext(os.path.basename(doc.get("source") or path))[0]
    count = max((lp["segment"] for lp in doc["loops"]), default=0) + 1
    made = []
    for lp in doc["loops"]:
        a, b = lp["start_frame"], lp["end_frame"]
        if not lp.get("file"):
            raise SegmentsError(f"{path}: the loop {a}-{b - 1} has no clip (run `mocap-seg loops --out DIR`)")
        clip = _clip_action(context, lp["file"])
        start, end = first + a * scale, first + b * scale
        act = bpy.data.actions.new(loop_name(take, lp["segment"], count, a, b))
        act.use_fake_user = True
        frames = [start + k * scale for k in range(b - a)]
        for fc in clip.fcurves:
            new = act.fcurves.new(fc.data_path, index=fc.array_index, action_group=fc.group.name if fc.group else "")
            values = [fc.evaluate(1 + k) for k in range(b - a)] + [fc.evaluate(1)]
            new.keyframe_points.add(len(values))
            co = [c for t, v in zip(frames + [end], values) for c in (t, v)]
            new.keyframe_points.foreach_set("co", co)
            for k in new.keyframe_points:
                k.interpolation = "LINEAR"
            new.update()
            new.modifiers.new("CYCLES")
        bpy.data.actions.remove(clip)
        act.use_frame_range = True
        act.frame_start, act.frame_end = start, end
        if hasattr(act, "use_cyclic"):
            act.use_cyclic = True
        rm = lp.get("root_motion")
        if rm:
            for key in ("forward", "left", "turn_deg"):
                act[f"mocap_seg_root_{key}"] = rm[key]
        made.append((act.name, act.frame_start, act.frame_end))
    return made


def loops_file(context, take_path, armature, binary="mocap-seg", extra_args=()):
    """Runs `mocap-seg loops` on a take (the binary on PATH) and imports its loops."""
    exe = shutil.which(binary)
    if exe is None:
        raise SegmentsError(f"{binary} is not on PATH")
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, os.path.splitext(os.path.basename(take_path))[0] + ".json")
        clips = os.path.join(d, "clips")
        cmd = [exe, "loops", take_path, "-o", out, "--out", clips, *extra_args]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            raise SegmentsError(r.stderr.strip() or f"mocap-seg exited with {r.returncode}")
        return import_loops(context, out, armature)


def _armature(context):
    obj = context.active_object
    return obj if obj is not None and obj.type == "ARMATURE" else None


class IMPORT_OT_mocap_seg_segments(bpy.types.Operator, ImportHelper):
    """Import mocap-seg segments: markers at the boundaries, an action per segment"""

    bl_idname = "import_scene.mocap_seg_segments"
    bl_label = "Import mocap-seg segments"
    bl_options = {"REGISTER", "UNDO"}
    filename_ext = ".json"
    filter_glob: StringProperty(default="*.json", options={"HIDDEN"})
    markers: BoolProperty(name="Markers", description="A timeline marker per boundary", default=True)
    actions: BoolProperty(name="Actions", description="An action per segment (active armature)", default=True)
    nla: BoolProperty(name="NLA strips", description="An NLA strip per segment action", default=False)

    def execute(self, context):
        try:
            made = import_segments(context, self.filepath, _armature(context), self.markers, self.actions, self.nla)
        except (SegmentsError, KeyError, TypeError) as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        self.report({"INFO"}, f"{len(made['markers'])} markers, {len(made['actions'])} actions")
        return {"FINISHED"}


class MOCAPSEG_OT_segment_file(bpy.types.Operator, ImportHelper):
    """Segment a take file with mocap-seg (the mocap_seg package, else the binary on PATH) and import its segments"""

    bl_idname = "mocap_seg.segment_file"
    bl_label = "Segment a take with mocap-seg"
    bl_options = {"REGISTER", "UNDO"}
    filter_glob: StringProperty(default="*.bvh;*.fbx;*.amc;*.c3d;*.glb;*.gltf", options={"HIDDEN"})

    def execute(self, context):
        try:
            made = segment_file(context, self.filepath, _armature(context))
        except SegmentsError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        self.report({"INFO"}, f"{len(made['markers'])} markers, {len(made['actions'])} actions")
        return {"FINISHED"}


class MOCAPSEG_OT_segment_armature(bpy.types.Operator):
    """Segment the active armature's animation in Blender (the mocap_seg package) and import its segments"""

    bl_idname = "mocap_seg.segment_armature"
    bl_label = "Segment the active armature"
    bl_options = {"REGISTER", "UNDO"}
    actions: BoolProperty(name="Actions", description="An action per segment", default=True)

    @classmethod
    def poll(cls, context):
        return _armature(context) is not None and native() is not None

    def execute(self, context):
        try:
            made = segment_armature(context, _armature(context), actions=self.actions)
        except SegmentsError as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        self.report({"INFO"}, f"{len(made['markers'])} markers, {len(made['actions'])} actions")
        return {"FINISHED"}


def _menu(self, context):
    self.layout.operator(IMPORT_OT_mocap_seg_segments.bl_idname, text="mocap-seg segments (.json)")
    self.layout.operator(MOCAPSEG_OT_segment_file.bl_idname, text="Segment a take with mocap-seg")
    self.layout.operator(MOCAPSEG_OT_segment_armature.bl_idname, text="Segment the active armature (mocap-seg)")


_classes = (IMPORT_OT_mocap_seg_segments, MOCAPSEG_OT_segment_file, MOCAPSEG_OT_segment_armature)


def register():
    for c in _classes:
        bpy.utils.register_class(c)
    bpy.types.TOPBAR_MT_file_import.append(_menu)


def unregister():
    bpy.types.TOPBAR_MT_file_import.remove(_menu)
    for c in reversed(_classes):
        bpy.utils.unregister_class(c)

"""mocap-seg segments in Blender: a `segments.json` (from `mocap-seg segment`, `mocap-seg cut`
or the viewer's export) becomes timeline markers, one Action per segment and NLA strips on an
armature, so that Blender's FBX exporter ("All Actions") writes one take per segment.

File > Import > mocap-seg segments (.json), or from Python:

    import mocap_seg
    mocap_seg.import_segments(bpy.context, "take.segments.json", armature=obj, actions=True)
    mocap_seg.segment_file(bpy.context, "take.bvh", armature=obj)   # runs mocap-seg itself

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


def read_segments(path):
    """The boundaries (seconds from the take's first frame), the segments as (start, end)
    seconds, and the take's name, from any of mocap-seg's JSON documents."""
    with open(path, encoding="utf-8") as f:
        try:
            doc = json.load(f)
        except json.JSONDecodeError as e:
            raise SegmentsError(f"{path}: not valid JSON ({e})")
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


def import_segments(context, path, armature=None, markers=True, actions=True, nla=False):
    """Imports a segments file onto `armature` (or the scene only): markers at the
    boundaries, and per segment an Action (a copy of the armature's, its frame range the
    segment's) and, if asked, an NLA strip. Returns what was made, for scripts and tests."""
    scene = context.scene
    take, bounds, segs, source = read_segments(path)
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


def segment_file(context, take_path, armature=None, binary="mocap-seg", extra_args=(), **kw):
    """Runs `mocap-seg segment` on a take (the binary on PATH) and imports the result."""
    exe = shutil.which(binary)
    if exe is None:
        raise SegmentsError(f"{binary} is not on PATH")
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "segments.json")
        r = subprocess.run([exe, "segment", take_path, "-o", out, *extra_args], capture_output=True, text=True)
        if r.returncode != 0:
            raise SegmentsError(r.stderr.strip() or f"mocap-seg exited with {r.returncode}")
        return import_segments(context, out, armature=armature, **kw)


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


def import_loops(context, path, armature):
    """Imports a `mocap-seg loops` file onto `armature`: per loop an Action holding the loop's
    frames only, its frame range the loop (the end is the frame where the next cycle starts,
    as Blender's cyclic actions count it), keyed again at that end with the first frame's
    values, and a Cycles modifier on every F-curve, so it plays as a seamless loop.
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
        start, end = first + a * scale, first + b * scale
        act = bpy.data.actions.new(loop_name(take, lp["segment"], count, a, b))
        act.use_fake_user = True
        frames = [first + t * scale for t in range(a, b)]
        for fc in src.fcurves:
            new = act.fcurves.new(fc.data_path, index=fc.array_index, action_group=fc.group.name if fc.group else "")
            values = [fc.evaluate(t) for t in frames] + [fc.evaluate(start)]
            new.keyframe_points.add(len(values))
            co = [c for t, v in zip(frames + [end], values) for c in (t, v)]
            new.keyframe_points.foreach_set("co", co)
            for k in new.keyframe_points:
                k.interpolation = "LINEAR"
            new.update()
            new.modifiers.new("CYCLES")
        act.use_frame_range = True
        act.frame_start, act.frame_end = start, end
        if hasattr(act, "use_cyclic"):
            act.use_cyclic = True
        made.append((act.name, act.frame_start, act.frame_end))
    return made


def loops_file(context, take_path, armature, binary="mocap-seg", extra_args=()):
    """Runs `mocap-seg loops` on a take (the binary on PATH) and imports its loops."""
    exe = shutil.which(binary)
    if exe is None:
        raise SegmentsError(f"{binary} is not on PATH")
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, os.path.splitext(os.path.basename(take_path))[0] + ".json")
        r = subprocess.run([exe, "loops", take_path, "-o", out, *extra_args], capture_output=True, text=True)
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
    """Run mocap-seg (on PATH) on a take file and import its segments"""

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


def _menu(self, context):
    self.layout.operator(IMPORT_OT_mocap_seg_segments.bl_idname, text="mocap-seg segments (.json)")
    self.layout.operator(MOCAPSEG_OT_segment_file.bl_idname, text="Segment a take with mocap-seg")


_classes = (IMPORT_OT_mocap_seg_segments, MOCAPSEG_OT_segment_file)


def register():
    for c in _classes:
        bpy.utils.register_class(c)
    bpy.types.TOPBAR_MT_file_import.append(_menu)


def unregister():
    bpy.types.TOPBAR_MT_file_import.remove(_menu)
    for c in reversed(_classes):
        bpy.utils.unregister_class(c)

"""An independent reading of a C3D file for the tests: the `c3d` package (py-c3d) for the
points and labels, `ezc3d` for the events where it supports the file.

Usage: python3 c3d_read.py FILE  ->  JSON on stdout:
  {"rate", "first_frame", "labels", "model_outputs" (the labels POINT:ANGLES, FORCES, MOMENTS,
   POWERS, SCALARS, REACTIONS list), "units", "frames": [[[x, y, z, residual], ...], ...],
   "events": [{"context", "label", "time"}] (EVENT group, via ezc3d; null if unsupported),
   "header_events": [[label, time], ...] (via c3d)}
"""
import json
import sys
import warnings

import c3d

warnings.simplefilter("ignore")


def main(path):
    out = {}
    with open(path, "rb") as f:
        r = c3d.Reader(f)
        out["rate"] = float(r.point_rate)
        out["first_frame"] = int(r.first_frame)
        out["labels"] = [s.strip() for s in r.point_labels]
        # the gait model's outputs stored as points (angles, forces, moments, powers)
        model = set()
        for group in ("ANGLES", "FORCES", "MOMENTS", "POWERS", "SCALARS", "REACTIONS"):
            param = r.get("POINT:" + group)
            if param is not None:
                model.update(s.strip() for s in param.string_array if s.strip())
        out["model_outputs"] = sorted(model)
        units = r.get("POINT:UNITS")
        out["units"] = units.string_value.strip() if units is not None else None
        frames = []
        for _, points, _ in r.read_frames():
            frames.append([[float(v) for v in p[:4]] for p in points])
        out["frames"] = frames
        h = r.header
        n = int(getattr(h, "event_count", 0) or 0)
        labels = list(getattr(h, "event_labels", []))[:n]
        times = list(getattr(h, "event_timings", []))[:n]
        out["header_events"] = [[str(l).strip(), float(t)] for l, t in zip(labels, times)]
        # every parameter's stored bytes, to check that a copy keeps them
        out["params"] = {
            "%s:%s" % (gname, pname): bytes(param.bytes).hex()
            for gname, g in r.group_items()
            for pname, param in g.param_items()
            if isinstance(gname, str)
        }
    try:
        import ezc3d

        e = ezc3d.c3d(path)
        ev = e["parameters"].get("EVENT", {})
        if "LABELS" in ev:
            labels = ev["LABELS"]["value"]
            contexts = ev.get("CONTEXTS", {}).get("value", [""] * len(labels))
            times = ev["TIMES"]["value"]
            out["events"] = [
                {"context": contexts[i].strip(), "label": labels[i].strip(),
                 "time": float(times[0][i]) * 60.0 + float(times[1][i])}
                for i in range(len(labels))
            ]
        else:
            out["events"] = []
    except Exception as x:  # ezc3d reads no MIPS files
        out["events"] = None
        out["events_error"] = str(x)
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main(sys.argv[1])

"""A VMC sender made from a BVH take, independent of mocap-seg: its own BVH reader and
forward kinematics, python-osc to send. Each frame is one bundle of /VMC/Ext/Root/Pos,
/VMC/Ext/Bone/Pos for every humanoid bone (Unity names, local to the parent bone, Unity's
left-handed axes, metres) and /VMC/Ext/T, as VMC senders send them.

It also writes the frames it sent as a BVH of the humanoid bones (right-handed, offsets and
angles from the very float32 values sent), so `mocap-seg segment` can read the same frames.

usage: vmc_send.py TAKE.bvh HOST PORT OUT.bvh [--no-time] [--pace SECONDS] [--laps N]

--laps N plays the take forwards, backwards, forwards... N times in all (a longer stream).
"""
import math
import struct
import sys
import time

from pythonosc import udp_client
from pythonosc.osc_bundle_builder import IMMEDIATELY, OscBundleBuilder
from pythonosc.osc_message_builder import OscMessageBuilder

# the test take's joints (mocapbank naming) as Unity humanoid bones
HUMANOID = {
    "Hips": "Hips", "Chest": "Spine", "Chest2": "Chest", "Neck": "Neck", "Head": "Head",
    "LeftCollar": "LeftShoulder", "LeftShoulder": "LeftUpperArm", "LeftElbow": "LeftLowerArm",
    "LeftWrist": "LeftHand", "RightCollar": "RightShoulder", "RightShoulder": "RightUpperArm",
    "RightElbow": "RightLowerArm", "RightWrist": "RightHand", "LeftHip": "LeftUpperLeg",
    "LeftKnee": "LeftLowerLeg", "LeftAnkle": "LeftFoot", "RightHip": "RightUpperLeg",
    "RightKnee": "RightLowerLeg", "RightAnkle": "RightFoot",
}
SCALE = 0.01  # the take is in centimetres


def read_bvh(path):
    tokens = open(path).read().split()
    joints, stack, i = [], [], 0
    while tokens[i] != "MOTION":
        t = tokens[i]
        if t in ("ROOT", "JOINT"):
            joints.append({"name": tokens[i + 1], "parent": stack[-1] if stack else None, "channels": []})
            i += 2
        elif t == "End":
            depth = 0
            while True:
                i += 1
                if tokens[i] == "{":
                    depth += 1
                elif tokens[i] == "}":
                    depth -= 1
                    if depth == 0:
                        break
            i += 1
        elif t == "{":
            stack.append(len(joints) - 1)
            i += 1
        elif t == "}":
            stack.pop()
            i += 1
        elif t == "OFFSET":
            joints[-1]["offset"] = [float(v) for v in tokens[i + 1:i + 4]]
            i += 4
        elif t == "CHANNELS":
            n = int(tokens[i + 1])
            joints[-1]["channels"] = tokens[i + 2:i + 2 + n]
            i += 2 + n
        else:
            i += 1
    frames = int(tokens[i + 2])
    dt = float(tokens[i + 5])
    values = [float(v) for v in tokens[i + 6:]]
    width = sum(len(j["channels"]) for j in joints)
    return joints, dt, [values[f * width:(f + 1) * width] for f in range(frames)]


def matmul(a, b):
    return [[sum(a[r][k] * b[k][c] for k in range(3)) for c in range(3)] for r in range(3)]


def apply(m, v):
    return [sum(m[r][k] * v[k] for k in range(3)) for r in range(3)]


def transpose(m):
    return [[m[c][r] for c in range(3)] for r in range(3)]


def axis_rotation(axis, degrees):
    a = math.radians(degrees)
    c, s = math.cos(a), math.sin(a)
    return {
        "X": [[1, 0, 0], [0, c, -s], [0, s, c]],
        "Y": [[c, 0, s], [0, 1, 0], [-s, 0, c]],
        "Z": [[c, -s, 0], [s, c, 0], [0, 0, 1]],
    }[axis]


def world_poses(joints, row):
    """Each joint's world rotation and position (BVH: rotations in channel order)."""
    out, k = [], 0
    for j in joints:
        local_p = [v * SCALE for v in j["offset"]]
        rot = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
        for ch in j["channels"]:
            v = row[k]
            k += 1
            if ch.endswith("position"):
                local_p["XYZ".index(ch[0])] = v * SCALE
            else:
                rot = matmul(rot, axis_rotation(ch[0], v))
        if j["parent"] is None:
            out.append((rot, local_p))
        else:
            pr, pp = out[j["parent"]]
            out.append((matmul(pr, rot), [a + b for a, b in zip(pp, apply(pr, local_p))]))
    return out


def quaternion(m):
    """(x, y, z, w) of a rotation matrix."""
    tr = m[0][0] + m[1][1] + m[2][2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        return ((m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s, 0.25 * s)
    if m[0][0] > m[1][1] and m[0][0] > m[2][2]:
        s = math.sqrt(1.0 + m[0][0] - m[1][1] - m[2][2]) * 2
        return (0.25 * s, (m[0][1] + m[1][0]) / s, (m[0][2] + m[2][0]) / s, (m[2][1] - m[1][2]) / s)
    if m[1][1] > m[2][2]:
        s = math.sqrt(1.0 + m[1][1] - m[0][0] - m[2][2]) * 2
        return ((m[0][1] + m[1][0]) / s, 0.25 * s, (m[1][2] + m[2][1]) / s, (m[0][2] - m[2][0]) / s)
    s = math.sqrt(1.0 + m[2][2] - m[0][0] - m[1][1]) * 2
    return ((m[0][2] + m[2][0]) / s, (m[1][2] + m[2][1]) / s, 0.25 * s, (m[1][0] - m[0][1]) / s)


def matrix(q):
    x, y, z, w = q
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    return [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]


def f32(v):
    return struct.unpack("f", struct.pack("f", v))[0]


def zyx_degrees(m):
    """Angles (z, y, x) with m = Rz Ry Rx."""
    y = math.asin(max(-1.0, min(1.0, -m[2][0])))
    z = math.atan2(m[1][0], m[0][0])
    x = math.atan2(m[2][1], m[2][2])
    return [math.degrees(a) for a in (z, y, x)]


def main():
    take, host, port, out_path = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
    with_time = "--no-time" not in sys.argv
    pace = float(sys.argv[sys.argv.index("--pace") + 1]) if "--pace" in sys.argv else 0.0
    joints, dt, rows = read_bvh(take)
    laps = int(sys.argv[sys.argv.index("--laps") + 1]) if "--laps" in sys.argv else 1
    played = list(rows)
    for lap in range(1, laps):
        # each lap starts where the last ended (its first row is not repeated)
        played += (rows[::-1] if lap % 2 else rows)[1:]
    rows = played
    bones = [k for k, j in enumerate(joints) if j["name"] in HUMANOID]
    # a bone's humanoid parent: its nearest mapped ancestor
    parent = {}
    for k in bones:
        p = joints[k]["parent"]
        while p is not None and p not in bones:
            p = joints[p]["parent"]
        parent[k] = p
    client = udp_client.SimpleUDPClient(host, port)
    sent = []  # per frame, per bone: right-handed local position and rotation matrix
    for f, row in enumerate(rows):
        world = world_poses(joints, row)
        bundle = OscBundleBuilder(IMMEDIATELY)

        def message(addr, args):
            m = OscMessageBuilder(address=addr)
            for a in args:
                m.add_arg(a)
            bundle.add_content(m.build())

        message("/VMC/Ext/Root/Pos", ["root", 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
        frame = []
        for k in bones:
            rot, pos = world[k]
            if parent[k] is None:
                lr, lp = rot, pos
            else:
                pr, pp = world[parent[k]]
                lr = matmul(transpose(pr), rot)
                lp = apply(transpose(pr), [a - b for a, b in zip(pos, pp)])
            qx, qy, qz, qw = quaternion(lr)
            # to Unity's left-handed axes (x mirrored), as float32 on the wire
            unity = [f32(-lp[0]), f32(lp[1]), f32(lp[2]), f32(qx), f32(-qy), f32(-qz), f32(qw)]
            message("/VMC/Ext/Bone/Pos", [HUMANOID[joints[k]["name"]]] + unity)
            # what a receiver reads back, right-handed again
            frame.append(([-unity[0], unity[1], unity[2]], matrix((unity[3], -unity[4], -unity[5], unity[6]))))
        t = f32(f * dt)
        if with_time:
            message("/VMC/Ext/T", [t])
        message("/VMC/Ext/OK", [1])
        client.send(bundle.build())
        sent.append(frame)
        if pace:
            time.sleep(pace)
    write_bvh(out_path, joints, bones, parent, dt, sent)
    print(len(rows))


def write_bvh(path, joints, bones, parent, dt, sent):
    first = sent[0]
    lines = ["HIERARCHY"]

    def joint(k, depth):
        pad = "  " * depth
        i = bones.index(k)
        off = [0.0, 0.0, 0.0] if parent[k] is None else first[i][0]
        kind = "ROOT" if parent[k] is None else "JOINT"
        lines.append(f"{pad}{kind} {HUMANOID[joints[k]['name']]}")
        lines.append(pad + "{")
        lines.append(f"{pad}  OFFSET {off[0]!r} {off[1]!r} {off[2]!r}")
        if parent[k] is None:
            lines.append(f"{pad}  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation")
        else:
            lines.append(f"{pad}  CHANNELS 3 Zrotation Yrotation Xrotation")
        kids = [c for c in bones if parent[c] == k]
        for c in kids:
            joint(c, depth + 1)
        if not kids:
            lines.extend([f"{pad}  End Site", pad + "  {", f"{pad}    OFFSET 0 0 0", pad + "  }"])
        lines.append(pad + "}")

    joint(next(k for k in bones if parent[k] is None), 0)
    # joints in the order written (depth first), as the channels are
    order = []

    def walk(k):
        order.append(k)
        for c in [c for c in bones if parent[c] == k]:
            walk(c)

    walk(next(k for k in bones if parent[k] is None))
    lines += ["MOTION", f"Frames: {len(sent)}", f"Frame Time: {dt!r}"]
    for frame in sent:
        vals = []
        for k in order:
            p, r = frame[bones.index(k)]
            if parent[k] is None:
                vals += p
            vals += zyx_degrees(r)
        lines.append(" ".join(repr(v) for v in vals))
    open(path, "w").write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()

"""Writes small synthetic C3D files of the project's own making (no sample data copied), for
tests/bad_input and the fuzz seeds: `python3 make_c3d.py OUTDIR`.

A valid file: Intel processor, 3 points, 2 frames at 100 Hz, float storage, then broken
variants: truncated data, a wrong key byte, a parameter section past the end."""
import os
import struct
import sys


def param(name, gid, kind, dims, data, desc=b""):
    body = struct.pack("<bB", kind, len(dims)) + bytes(dims) + data + bytes([len(desc)]) + desc
    return bytes([len(name), gid]) + name + struct.pack("<h", 2 + len(body)) + body


def group(name, gid, desc=b""):
    body = bytes([len(desc)]) + desc
    return bytes([len(name), (-gid) & 0xFF]) + name + struct.pack("<h", 2 + len(body)) + body


def valid():
    labels = b"LA  LB  LC  "
    params = b"".join([
        group(b"POINT", 1),
        param(b"USED", 1, 2, [], struct.pack("<h", 3)),
        param(b"SCALE", 1, 4, [], struct.pack("<f", -1.0)),
        param(b"RATE", 1, 4, [], struct.pack("<f", 100.0)),
        param(b"DATA_START", 1, 2, [], struct.pack("<h", 3)),
        param(b"FRAMES", 1, 2, [], struct.pack("<h", 2)),
        param(b"LABELS", 1, -1, [4, 3], labels),
        param(b"UNITS", 1, -1, [2], b"mm"),
    ])
    section = bytes([1, 0x50, 1, 84]) + params + b"\0\0"
    section += bytes(512 - len(section))
    header = bytearray(512)
    struct.pack_into("<BBhhhhhfhhf", header, 0, 2, 0x50, 3, 0, 1, 2, 0, -1.0, 3, 0, 100.0)
    data = b""
    for f in range(2):
        for p in range(3):
            data += struct.pack("<ffff", 100.0 * p, 10.0 * f, 1000.0, 0.0)
    data += bytes(512 - len(data))
    return bytes(header) + section + data


def main(out):
    v = valid()
    files = {
        "small.c3d": v,
        "truncated.c3d": v[:1024 + 40],
        "wrong_key.c3d": v[:1] + b"\x51" + v[2:],
        "params_past_end.c3d": bytes([9]) + v[1:],
    }
    for name, b in files.items():
        with open(os.path.join(out, name), "wb") as f:
            f.write(b)


if __name__ == "__main__":
    main(sys.argv[1])

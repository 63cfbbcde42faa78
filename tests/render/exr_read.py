#!/usr/bin/python3
"""A small OpenEXR scanline reader written from the file format's definition (openexr.com,
"The OpenEXR File Layout"), independent of the OpenEXR library: the tests read back what
`gonio render --stokes` writes with it.

Usage: exr_read.py IN.exr OUT.raw
Prints one JSON line {"width", "height", "compression", "channels": [names in file order]} and
writes OUT.raw: each channel's plane as little-endian float32, rows top to bottom, in that order.
Supports single-part scanline files with FLOAT or HALF channels, compressed with NONE, ZIPS or ZIP.
"""
import json
import struct
import sys
import zlib

import numpy as np


def read_header(f):
    attrs = {}
    while True:
        name = b""
        while (c := f.read(1)) != b"\0":
            name += c
        if not name:
            return attrs
        kind = b""
        while (c := f.read(1)) != b"\0":
            kind += c
        (size,) = struct.unpack("<i", f.read(4))
        attrs[name.decode()] = (kind.decode(), f.read(size))


def channels(value):
    out, i = [], 0
    while value[i] != 0:
        j = value.index(b"\0", i)
        name = value[i:j].decode()
        pixel_type, _, xs, ys = struct.unpack("<iB3xii", value[j + 1 : j + 17])
        if xs != 1 or ys != 1:
            raise SystemExit(f"channel {name}: subsampled channels are not supported")
        out.append((name, pixel_type))
        i = j + 17
    return out


def unzip(data, expected):
    t = bytearray(zlib.decompress(data))
    if len(t) != expected:
        raise SystemExit(f"zip block: {len(t)} bytes, expected {expected}")
    for i in range(1, len(t)):  # undo the predictor
        t[i] = (t[i - 1] + t[i] - 128) & 0xFF
    half = (len(t) + 1) // 2  # undo the byte interleaving
    out = bytearray(len(t))
    out[0::2] = t[:half]
    out[1::2] = t[half:]
    return bytes(out)


def main():
    path, raw = sys.argv[1], sys.argv[2]
    with open(path, "rb") as f:
        magic, version = struct.unpack("<ii", f.read(8))
        if magic != 20000630:
            raise SystemExit(f"{path}: not an OpenEXR file")
        if version & 0x1200:
            raise SystemExit(f"{path}: tiled or multi-part files are not supported")
        attrs = read_header(f)
        chans = channels(attrs["channels"][1])
        compression = attrs["compression"][1][0]
        xmin, ymin, xmax, ymax = struct.unpack("<iiii", attrs["dataWindow"][1])
        w, h = xmax - xmin + 1, ymax - ymin + 1
        lines = {0: 1, 2: 1, 3: 16}.get(compression)
        if lines is None:
            raise SystemExit(f"{path}: compression {compression} is not supported")
        blocks = (h + lines - 1) // lines
        offsets = struct.unpack(f"<{blocks}Q", f.read(8 * blocks))
        sizes = [4 if t == 2 else 2 for _, t in chans]
        planes = [np.zeros((h, w), np.float32) for _ in chans]
        for off in offsets:
            f.seek(off)
            y, n = struct.unpack("<ii", f.read(8))
            data = f.read(n)
            rows = min(lines, ymax + 1 - y)
            expected = rows * w * sum(sizes)
            if compression != 0 and n < expected:
                data = unzip(data, expected)
            pos = 0
            for r in range(rows):
                for c, (_, t) in enumerate(chans):
                    dt = "<f4" if t == 2 else "<f2"
                    v = np.frombuffer(data, dt, w, pos)
                    planes[c][y - ymin + r, :] = v.astype(np.float32)
                    pos += w * sizes[c]
    with open(raw, "wb") as out:
        for p in planes:
            out.write(p.astype("<f4").tobytes())
    print(json.dumps({"width": w, "height": h, "compression": compression,
                      "channels": [n for n, _ in chans]}))


if __name__ == "__main__":
    main()

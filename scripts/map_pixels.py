#!/usr/bin/env python3
"""Counts the pixels of a screenshot that show the viewer's map, using only the standard
library (PNG decoded with zlib), and fails when there are too few.

The map's two class colours are exact RGB values that nothing else in the viewer uses
(src/app/colormap.rs): obstacle (45, 45, 48) and movable (246, 246, 242), movable indoor
(206, 226, 250). With the site fitted into the map view, the map covers a large part of the
window; a blank canvas, the loading indicator or a crash message has none of these pixels, and
a map that never got fused is all one class. So the check asks for at least MIN_SHARE of the
screenshot in map colours and at least MIN_CLASS_SHARE in each class.

With --changed, it compares two screenshots of the same size instead, and fails unless at
least MIN_CHANGED of their pixels differ: a drill opened in place of another redraws the map,
the panels and the plots, while a pointer hovering a button changes well under 1 %.

Usage: map_pixels.py SCREENSHOT.png
       map_pixels.py --changed BEFORE.png AFTER.png
"""
import struct
import sys
import zlib

# A fitted map covers well over a tenth of a 1280x800 or 800x1280 window (about 30 % in
# landscape: the panels take the rest); 5 % leaves room for small sites and narrow layouts.
MIN_SHARE = 0.05
# Each class must be visible: 0.3 % of the window is about 3000 pixels, a few dozen cells.
MIN_CLASS_SHARE = 0.003

# Share of the pixels that must differ between two screenshots for --changed.
MIN_CHANGED = 0.05

OBSTACLE = (45, 45, 48)
MOVABLE = (246, 246, 242)
MOVABLE_INDOOR = (206, 226, 250)


def decode(path):
    data = open(path, "rb").read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise SystemExit(f"{path}: not a PNG")
    at, idat, width, height, channels = 8, [], 0, 0, 0
    while at < len(data):
        (length,) = struct.unpack(">I", data[at:at + 4])
        kind, body = data[at + 4:at + 8], data[at + 8:at + 8 + length]
        if kind == b"IHDR":
            width, height, depth, colour, _, _, interlace = struct.unpack(">IIBBBBB", body)
            channels = {2: 3, 6: 4}.get(colour, 0)
            if depth != 8 or channels == 0 or interlace != 0:
                raise SystemExit(f"{path}: only 8-bit RGB/RGBA, non-interlaced PNGs are read here")
        elif kind == b"IDAT":
            idat.append(body)
        at += 12 + length
    raw = zlib.decompress(b"".join(idat))
    stride = width * channels
    rows, prev = [], bytearray(stride)
    for y in range(height):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        if f == 1:
            for i in range(channels, stride):
                line[i] = (line[i] + line[i - channels]) & 255
        elif f == 2:
            line = bytearray((a + b) & 255 for a, b in zip(line, prev))
        elif f == 3:
            for i in range(stride):
                left = line[i - channels] if i >= channels else 0
                line[i] = (line[i] + ((left + prev[i]) >> 1)) & 255
        elif f == 4:
            for i in range(stride):
                a = line[i - channels] if i >= channels else 0
                b = prev[i]
                c = prev[i - channels] if i >= channels else 0
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(line)
        prev = line
    return width, height, channels, rows


def changed(before_path, after_path):
    w0, h0, c0, before = decode(before_path)
    w1, h1, c1, after = decode(after_path)
    if (w0, h0) != (w1, h1):
        raise SystemExit(f"{after_path}: {w1}x{h1}, but {before_path} is {w0}x{h0}")
    differ = 0
    for a, b in zip(before, after):
        for x in range(w0):
            if a[x * c0:x * c0 + 3] != b[x * c1:x * c1 + 3]:
                differ += 1
    share = differ / (w0 * h0)
    print(f"{after_path}: {differ} of {w0 * h0} pixels ({100 * share:.1f} %) differ from {before_path}")
    if share < MIN_CHANGED:
        print(f"FAIL: the view did not change (need {100 * MIN_CHANGED:.0f} % of the pixels)")
        sys.exit(1)
    print("ok: the view changed")


def main():
    if len(sys.argv) == 4 and sys.argv[1] == "--changed":
        changed(sys.argv[2], sys.argv[3])
        return
    if len(sys.argv) != 2:
        raise SystemExit(__doc__)
    width, height, channels, rows = decode(sys.argv[1])
    counts = {OBSTACLE: 0, MOVABLE: 0, MOVABLE_INDOOR: 0}
    for line in rows:
        for x in range(0, width * channels, channels):
            px = (line[x], line[x + 1], line[x + 2])
            if px in counts:
                counts[px] += 1
    total = width * height
    obstacle, movable = counts[OBSTACLE], counts[MOVABLE] + counts[MOVABLE_INDOOR]
    share = (obstacle + movable) / total
    print(f"{sys.argv[1]}: {width}x{height}, map pixels {obstacle + movable} ({100 * share:.1f} %): "
          f"obstacle {obstacle}, movable {counts[MOVABLE]}, movable indoor {counts[MOVABLE_INDOOR]}")
    if share < MIN_SHARE or obstacle < MIN_CLASS_SHARE * total or movable < MIN_CLASS_SHARE * total:
        print(f"FAIL: the screenshot shows no fused map (need {100 * MIN_SHARE:.0f} % map pixels and "
              f"{100 * MIN_CLASS_SHARE:.1f} % of each class)")
        sys.exit(1)
    print("ok: the map is on screen")


if __name__ == "__main__":
    main()

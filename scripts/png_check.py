#!/usr/bin/env python3
"""Checks two screenshots of the 3D view (scripts/browser-test.sh): each is non-blank (many
pixels differ from the background, several colours) and the two differ. Standard library only:
a minimal PNG decoder for the 8-bit RGB/RGBA non-interlaced files Chromium writes."""
import collections
import struct
import sys
import zlib


def decode(path):
    data = open(path, "rb").read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        sys.exit(f"{path}: not a PNG")
    pos, idat, width, height, channels = 8, b"", 0, 0, 0
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + length]
        pos += 12 + length
        if kind == b"IHDR":
            width, height, depth, colour, _, _, interlace = struct.unpack(">IIBBBBB", body)
            if depth != 8 or colour not in (2, 6) or interlace:
                sys.exit(f"{path}: unsupported PNG (depth {depth}, colour {colour})")
            channels = 3 if colour == 2 else 4
        elif kind == b"IDAT":
            idat += body
    raw, stride = zlib.decompress(idat), width * channels
    rows, prev = [], bytearray(stride)
    for y in range(height):
        kind, line = raw[y * (stride + 1)], bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for x in range(stride):
            a = line[x - channels] if x >= channels else 0
            b, c = prev[x], prev[x - channels] if x >= channels else 0
            if kind == 1:
                line[x] = (line[x] + a) & 255
            elif kind == 2:
                line[x] = (line[x] + b) & 255
            elif kind == 3:
                line[x] = (line[x] + (a + b) // 2) & 255
            elif kind == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(bytes(line))
        prev = line
    return [tuple(r[x:x + 3]) for r in rows for x in range(0, stride, channels)]


def main():
    a, b = decode(sys.argv[1]), decode(sys.argv[2])
    for name, pixels in (("first", a), ("second", b)):
        counts = collections.Counter(pixels)
        background, count = counts.most_common(1)[0]
        drawn = 1 - count / len(pixels)
        colours = len(counts)
        print(f"png_check: {name} frame: {drawn:.1%} of pixels drawn, {colours} colours")
        if drawn < 0.005 or colours < 8:
            sys.exit(f"png_check: the {name} screenshot is blank")
    changed = sum(p != q for p, q in zip(a, b)) / len(a)
    print(f"png_check: {changed:.2%} of pixels differ between the two frames")
    if len(a) != len(b) or changed < 0.001:
        sys.exit("png_check: the two frames are the same picture")


if __name__ == "__main__":
    main()

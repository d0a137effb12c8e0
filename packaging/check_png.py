"""Check that a file is a PNG screenshot with something drawn on it (standard library only).

    python3 packaging/check_png.py OUT.png [--min-colors N] [--min-size WxH]

Decodes the image (8-bit grey, grey+alpha, RGB or RGBA, not interlaced: what Qt writes),
undoes the PNG row filters and counts the distinct pixel values. A blank or single-colour
image has one; a laid-out window has hundreds (text antialiasing alone gives dozens).
Exit 0 and one summary line when the image passes, 1 and the reason when it does not.
"""

from __future__ import annotations

import argparse
import struct
import sys
import zlib

SIGNATURE = b"\x89PNG\r\n\x1a\n"
CHANNELS = {0: 1, 2: 3, 4: 2, 6: 4}  # colour type -> samples per pixel


class PngError(Exception):
    """The file is not a PNG this checker can read."""


def read_chunks(data: bytes):
    """(type, payload) of every chunk, in file order."""
    if not data.startswith(SIGNATURE):
        raise PngError("not a PNG file (bad signature)")
    pos = len(SIGNATURE)
    while pos + 8 <= len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        payload = data[pos + 8:pos + 8 + length]
        if len(payload) != length:
            raise PngError(f"chunk {kind!r} is cut short")
        yield kind, payload
        pos += 12 + length


def paeth(a: int, b: int, c: int) -> int:
    p = a + b - c
    pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
    if pa <= pb and pa <= pc:
        return a
    return b if pb <= pc else c


def unfilter(raw: bytes, width: int, height: int, bpp: int) -> list:
    """The image rows (bytes) with the PNG filters undone (PNG spec, section 9)."""
    stride = width * bpp
    if len(raw) != height * (stride + 1):
        raise PngError(f"image data is {len(raw)} bytes, expected {height * (stride + 1)}")
    rows = []
    prev = bytearray(stride)
    for y in range(height):
        start = y * (stride + 1)
        ftype = raw[start]
        row = bytearray(raw[start + 1:start + 1 + stride])
        if ftype == 1:  # Sub
            for i in range(bpp, stride):
                row[i] = (row[i] + row[i - bpp]) & 0xFF
        elif ftype == 2:  # Up
            row = bytearray((r + p) & 0xFF for r, p in zip(row, prev))
        elif ftype == 3:  # Average
            for i in range(stride):
                left = row[i - bpp] if i >= bpp else 0
                row[i] = (row[i] + ((left + prev[i]) >> 1)) & 0xFF
        elif ftype == 4:  # Paeth
            for i in range(stride):
                left = row[i - bpp] if i >= bpp else 0
                upleft = prev[i - bpp] if i >= bpp else 0
                row[i] = (row[i] + paeth(left, prev[i], upleft)) & 0xFF
        elif ftype != 0:
            raise PngError(f"row {y} has an unknown filter type {ftype}")
        rows.append(bytes(row))
        prev = row
    return rows


def png_summary(path: str):
    """(width, height, number of distinct pixel values) of a PNG file."""
    with open(path, "rb") as fh:
        data = fh.read()
    header = None
    idat = []
    for kind, payload in read_chunks(data):
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", payload)
        elif kind == b"IDAT":
            idat.append(payload)
        elif kind == b"IEND":
            break
    if header is None:
        raise PngError("no IHDR chunk")
    width, height, depth, colour, _, _, interlace = header
    if depth != 8 or colour not in CHANNELS or interlace != 0:
        raise PngError(f"unsupported PNG (bit depth {depth}, colour type {colour}, interlace {interlace})")
    if not idat:
        raise PngError("no image data")
    bpp = CHANNELS[colour]
    rows = unfilter(zlib.decompress(b"".join(idat)), width, height, bpp)
    colours = set()
    for row in rows:
        colours.update(row[i:i + bpp] for i in range(0, len(row), bpp))
    return width, height, len(colours)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="Check that a PNG screenshot is not blank.")
    parser.add_argument("png")
    parser.add_argument("--min-colors", type=int, default=16, help="distinct pixel values needed (default 16)")
    parser.add_argument("--min-size", default="320x200", help="smallest WIDTHxHEIGHT accepted (default 320x200)")
    args = parser.parse_args(argv)
    min_w, min_h = (int(v) for v in args.min_size.lower().split("x"))
    try:
        width, height, colours = png_summary(args.png)
    except (OSError, PngError, zlib.error) as exc:
        print(f"{args.png}: {exc}", file=sys.stderr)
        return 1
    summary = f"{args.png}: {width}x{height}, {colours} distinct colours"
    if width < min_w or height < min_h:
        print(f"{summary}: smaller than {min_w}x{min_h}", file=sys.stderr)
        return 1
    if colours < args.min_colors:
        print(f"{summary}: blank (fewer than {args.min_colors})", file=sys.stderr)
        return 1
    print(summary)
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Writes scenes/relief_waves.bmp, the bundled relief image: 8-bit paletted (grayscale) BMP,
240 x 120 px, bottom-up rows with 4-byte row padding as the format has them. A smooth pattern of
concentric waves, a raised disc and a groove, so the relief has gentle and steep stretches.
With --steps it writes scenes/relief_steps.bmp instead: 80 x 60 px of three gray levels that
change from one pixel to the next (blocks of 2 x 3 px, one-pixel lines and dots), the hardest
case for a gouge-free wrap (scenes/relief_cylinder_steps.json).

    python3 scenes/make_relief_image.py [--steps] [OUT.bmp]
"""
import math
import struct
import sys

W, H = 240, 120


def gray(x, y):
    u, v = x / W, y / H
    r = math.hypot(u - 0.3, (v - 0.5) * H / W)
    waves = 0.5 + 0.5 * math.cos(2 * math.pi * r * 9)
    disc = 1.0 / (1.0 + math.exp((math.hypot(u - 0.75, (v - 0.5) * H / W) - 0.12) * 60))
    groove = math.exp(-((v - 0.2) / 0.04) ** 2) * (u > 0.55)
    g = 0.15 + 0.5 * waves * math.exp(-r * 3) + 0.8 * disc - 0.4 * groove
    return max(0, min(255, int(round(255 * (1 - min(1, max(0, g)))))))


def steps(x, y):
    if x % 7 == 3 or (y % 5 == 2 and x % 3 == 0):
        return 255
    return (((x // 2) + (y // 3)) % 3) * 127


def main():
    args = [a for a in sys.argv[1:] if a != "--steps"]
    use_steps = len(args) != len(sys.argv) - 1
    global W, H
    if use_steps:
        W, H = 80, 60
    out = args[0] if args else ("scenes/relief_steps.bmp" if use_steps else "scenes/relief_waves.bmp")
    fn = steps if use_steps else gray
    row = (W + 3) // 4 * 4
    pixels = bytearray()
    for y in range(H - 1, -1, -1):  # bottom-up
        line = bytes(fn(x, y) for x in range(W))
        pixels += line + b"\0" * (row - W)
    palette = b"".join(struct.pack("<4B", i, i, i, 0) for i in range(256))
    offset = 14 + 40 + len(palette)
    header = struct.pack("<2sIHHI", b"BM", offset + len(pixels), 0, 0, offset)
    info = struct.pack("<IiiHHIIiiII", 40, W, H, 1, 8, 0, len(pixels), 2835, 2835, 256, 0)
    with open(out, "wb") as f:
        f.write(header + info + palette + pixels)


if __name__ == "__main__":
    main()

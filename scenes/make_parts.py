#!/usr/bin/env python3
"""Generates the bundled scenes' part meshes (binary STL) so no mesh is committed.

    scenes/make_parts.py OUTDIR

hemisphere_plate.stl: a hemisphere of radius 20 mm standing on a 60 x 60 x 10 mm plate, centre
(30, 30, 10); top z = 30. A closed height-field solid (top surface z = f(x, y) sampled on a grid,
vertical side walls, flat bottom at z = 0), outward-oriented.
"""
import math
import os
import struct
import sys


def height_field(f, x0, x1, y0, y1, n, m, zb):
    xs = [x0 + (x1 - x0) * i / n for i in range(n + 1)]
    ys = [y0 + (y1 - y0) * j / m for j in range(m + 1)]
    z = [[f(x, y) for x in xs] for y in ys]
    tris = []
    for j in range(m):
        for i in range(n):
            a = (xs[i], ys[j], z[j][i])
            b = (xs[i + 1], ys[j], z[j][i + 1])
            c = (xs[i + 1], ys[j + 1], z[j + 1][i + 1])
            d = (xs[i], ys[j + 1], z[j + 1][i])
            tris += [(a, b, c), (a, c, d)]                       # top, normal +z
            tris += [((a[0], a[1], zb), (c[0], c[1], zb), (b[0], b[1], zb)),
                     ((a[0], a[1], zb), (d[0], d[1], zb), (c[0], c[1], zb))]  # bottom, -z
    def wall(p, q):  # p -> q along the boundary, counter-clockwise seen from +z
        tris.append(((p[0], p[1], zb), (q[0], q[1], zb), q))
        tris.append(((p[0], p[1], zb), q, p))
    for i in range(n):
        wall((xs[i], ys[0], z[0][i]), (xs[i + 1], ys[0], z[0][i + 1]))
        wall((xs[i + 1], ys[m], z[m][i + 1]), (xs[i], ys[m], z[m][i]))
    for j in range(m):
        wall((xs[n], ys[j], z[j][n]), (xs[n], ys[j + 1], z[j + 1][n]))
        wall((xs[0], ys[j + 1], z[j + 1][0]), (xs[0], ys[j], z[j][0]))
    return tris


def write_stl(path, tris):
    tmp = path + ".tmp"
    with open(tmp, "wb") as fh:
        fh.write(b"voxcam generated part".ljust(80, b" "))
        fh.write(struct.pack("<I", len(tris)))
        for t in tris:
            fh.write(struct.pack("<3f", 0, 0, 0))
            for v in t:
                fh.write(struct.pack("<3f", *v))
            fh.write(b"\0\0")
    os.replace(tmp, path)


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "."
    os.makedirs(out, exist_ok=True)
    R, cx, cy, plate = 20.0, 30.0, 30.0, 10.0
    def hemi(x, y):
        r2 = (x - cx) ** 2 + (y - cy) ** 2
        return plate + math.sqrt(R * R - r2) if r2 < R * R else plate
    write_stl(os.path.join(out, "hemisphere_plate.stl"), height_field(hemi, 0, 60, 0, 60, 150, 150, 0))


if __name__ == "__main__":
    main()

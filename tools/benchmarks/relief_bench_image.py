#!/usr/bin/python3
"""Writes the relief benchmark image (bench_relief.cpp's formula) as an 8-bit gray PNG.
Usage: relief_bench_image.py OUT.png [PIXELS]   (default 2000: 0.05 mm/pixel over 100 mm)"""
import math, sys
import numpy as np
from PIL import Image

n = int(sys.argv[2]) if len(sys.argv) > 2 else 2000
px = 100.0 / n
c = (np.arange(n) + 0.5) * px
x, y = np.meshgrid(c, c)  # y: rows from the image top
g = 0.55 + 0.3 * np.sin(2 * math.pi * x / 23) * np.cos(2 * math.pi * y / 17) + 0.15 * np.sin(2 * math.pi * (x + y) / 9)
g[np.hypot(x - 30, y - 30) < 12] = 0.1
g[np.hypot(x - 70, y - 60) < 8] = 1.0
g = np.clip(g, 0, 1)
Image.fromarray(np.round(255 * g).astype(np.uint8), "L").save(sys.argv[1])

"""PNG plots without matplotlib: heat maps drawn with numpy + Pillow."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw

from .files import atomic_write_png


def _colormap(v: np.ndarray) -> np.ndarray:
    """Values in [0, 1] -> RGB uint8 (dark blue -> yellow); NaN -> grey."""
    stops = np.array([[20, 20, 80], [30, 110, 160], [60, 180, 110], [250, 230, 60]], float)
    v = np.clip(np.nan_to_num(v, nan=-1), -1, 1)
    t = np.clip(v, 0, 1) * (len(stops) - 1)
    i = np.minimum(t.astype(int), len(stops) - 2)
    f = (t - i)[..., None]
    rgb = stops[i] * (1 - f) + stops[i + 1] * f
    rgb[v < 0] = [128, 128, 128]
    return rgb.astype(np.uint8)


def heatmap_png(path, xs, ys, values, table, base_xy, title: str = "", px_per_m: int = 400) -> Path:
    """Top view (x up the image, y to the left, as seen from behind the robot) of ``values`` (nx, ny)."""
    x_lo = min(table.centre_x - table.size_x / 2, base_xy[0]) - 0.15
    x_hi = table.centre_x + table.size_x / 2 + 0.05
    y_lo, y_hi = table.centre_y - table.size_y / 2 - 0.05, table.centre_y + table.size_y / 2 + 0.05
    W, H = int((y_hi - y_lo) * px_per_m), int((x_hi - x_lo) * px_per_m) + 30
    img = Image.new("RGB", (W, H), (255, 255, 255))
    draw = ImageDraw.Draw(img)

    def to_px(x, y):
        return (y_hi - y) * px_per_m, 30 + (x_hi - x) * px_per_m

    res = float(xs[1] - xs[0]) if len(xs) > 1 else 0.01
    colours = _colormap(np.asarray(values, float))
    for i, x in enumerate(xs):
        for j, y in enumerate(ys):
            a = to_px(x + res / 2, y + res / 2)
            b = to_px(x - res / 2, y - res / 2)
            draw.rectangle([a, b], fill=tuple(int(c) for c in colours[i, j]))
    a = to_px(table.centre_x + table.size_x / 2, table.centre_y + table.size_y / 2)
    b = to_px(table.centre_x - table.size_x / 2, table.centre_y - table.size_y / 2)
    draw.rectangle([a, b], outline=(0, 0, 0), width=2)
    bx, by = to_px(*base_xy)
    r = 0.08 * px_per_m
    draw.ellipse([bx - r, by - r, bx + r, by + r], outline=(200, 0, 0), width=3)
    draw.line([bx, by, bx, by - 2 * r], fill=(200, 0, 0), width=3)  # facing +x
    draw.text((5, 5), title + "  (colour: 0 dark blue .. 1 yellow; grey = none)", fill=(0, 0, 0))
    return atomic_write_png(path, img)

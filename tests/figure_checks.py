"""Checks of rendered figures shared by the figure tests: raster size and resolution read from
the file, legends that do not cover data, distinct line styles."""

from __future__ import annotations

import io
import struct
from pathlib import Path


def png_size_and_dpi(path: Path) -> tuple[int, int, float | None]:
    """Width and height [px] from the PNG's IHDR chunk and the resolution [dpi] from its pHYs
    chunk (None without one), read from the bytes (no image library involved)."""
    data = Path(path).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    pos, width, height, dpi = 8, None, None, None
    while pos < len(data):
        (length,), kind = struct.unpack(">I", data[pos:pos + 4]), data[pos + 4:pos + 8]
        body = data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            width, height = struct.unpack(">II", body[:8])
        elif kind == b"pHYs":
            ppu_x, _ppu_y, unit = struct.unpack(">IIB", body)
            if unit == 1:  # pixels per metre
                dpi = ppu_x * 0.0254
        pos += 12 + length
    return width, height, dpi


def rendered(fig):
    """Lay the figure out (constrained layout runs at draw time) and return its renderer."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    fig.savefig(io.BytesIO(), format="png")
    canvas.draw()
    return canvas.get_renderer()


def legend_overlaps(fig) -> list[str]:
    """Every (axes, line) whose drawn data (its extent inside the axes) intersects the axes'
    legend box, in display coordinates of the rendered figure."""
    from matplotlib.transforms import Bbox

    renderer = rendered(fig)
    found = []
    for k, ax in enumerate(fig.axes):
        leg = ax.get_legend()
        if leg is None:
            continue
        box = leg.get_window_extent(renderer)
        frame = ax.get_window_extent(renderer)
        for line in ax.get_lines():
            if len(line.get_xdata()) == 0:
                continue
            drawn = Bbox.intersection(line.get_window_extent(renderer), frame)
            if drawn is not None and box.overlaps(drawn):
                found.append(f"axes {k}: legend over {line.get_label()!r}")
    return found


def repeated_styles(fig) -> list[str]:
    """Labelled lines of one axes that share colour and line style (not told apart)."""
    from matplotlib.colors import to_rgba

    found = []
    for k, ax in enumerate(fig.axes):
        seen: dict[tuple, str] = {}
        for line in ax.get_lines():
            label = line.get_label()
            if label.startswith("_"):
                continue
            key = (to_rgba(line.get_color()), line.get_linestyle())
            if key in seen:
                found.append(f"axes {k}: {label!r} looks like {seen[key]!r}")
            seen[key] = label
    return found

"""Figure checker: the rules every saved figure follows, measured on the drawn figure.

:func:`problems` draws a matplotlib Figure and lists what breaks these rules (an empty list
when none):

- the figure has a title (a suptitle or an axes title);
- every visible axes labels x and y (3-D: z too) and each label names its unit in square
  brackets: ``"frequency [Hz]"``, ``"time [s]"``, ``"V [%]"``, and ``"[-]"`` for a dimensionless
  quantity (a ratio, a count, a damping ratio). An axis without visible tick labels (the upper
  panels of a shared x) or with text categories as ticks needs no label;
- no two text boxes overlap: titles, suptitle, axis labels, offset texts, tick labels,
  annotations and legend boxes, within one axes and across axes; a legend or a title does not
  lie on another axes' plotting area;
- no legend is wider than its axes;
- no two titles (or lines of one) say the same thing.

Boxes are the renderer's ``get_window_extent`` in display pixels; an overlap counts when it is
more than :data:`SLACK` pixels in both directions (glyph boxes carry a little padding).
"""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

SLACK = 1.0                      # px: overlaps up to this depth in either direction are padding
_UNIT = re.compile(r"\[[^\[\]]+\]")
_NUMBER = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?%?$")


@dataclass(frozen=True)
class _Box:
    owner: Any                   # the axes it belongs to, or None for the figure
    what: str                    # e.g. "title", "x tick label", "legend"
    text: str
    corners: np.ndarray          # (4, 2) display pixels, in order around the box


def problems(fig: Any) -> list[str]:
    """Draw `fig` and list how it breaks the figure rules (module docstring); [] when none."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    axes = [ax for ax in fig.axes if ax.get_visible() and (ax.axison or _is_3d(ax))]
    found = _title_problems(fig, axes)
    for ax in axes:
        found += _label_problems(ax)
        legend = ax.get_legend()
        if legend is not None and legend.get_visible() and not _is_3d(ax):
            width, room = legend.get_window_extent(renderer).width, ax.bbox.width
            if width > room + SLACK:
                found.append(f"{_name(ax)}: legend {width:.0f} px wide, wider than its axes "
                             f"({room:.0f} px)")
    boxes = _boxes(fig, axes, renderer)
    for a, b in itertools.combinations(boxes, 2):
        if _overlap(a.corners, b.corners):
            found.append(f"{_describe(a)} overlaps {_describe(b)}")
    for box in boxes:
        if box.what.endswith("tick label") or box.what in ("x label", "y label", "offset"):
            continue
        for ax in axes:
            if ax is not box.owner and not _is_3d(ax) and _overlap(box.corners,
                                                                   _rectangle(ax.bbox)):
                found.append(f"{_describe(box)} lies on the plotting area of {_name(ax)}")
    return found


def _is_3d(ax: Any) -> bool:
    return hasattr(ax, "get_zlim")


def _name(ax: Any) -> str:
    title = next((t for t in (ax.get_title(loc) for loc in ("center", "left", "right")) if t),
                 "")
    label = ax.get_ylabel() or ax.get_label()
    return f"axes '{(title or label)[:40]}'"


def _describe(box: _Box) -> str:
    where = "figure" if box.owner is None else _name(box.owner)
    return f"{box.what} '{box.text[:40]}' ({where})"


def _rectangle(bbox: Any, angle: float = 0.0, size: tuple[float, float] | None = None
               ) -> np.ndarray:
    """Corners of a `size` box (default: the bbox's) turned by `angle` degrees about its centre.

    The centre is the bbox's: the bounding box of a turned rectangle has the rectangle's centre.
    """
    w, h = size or (bbox.width, bbox.height)
    c, s = math.cos(math.radians(angle)), math.sin(math.radians(angle))
    half = np.array([[-w, -h], [w, -h], [w, h], [-w, h]]) / 2
    return np.array([(bbox.x0 + bbox.x1) / 2, (bbox.y0 + bbox.y1) / 2]) + half @ [[c, s],
                                                                                 [-s, c]]


def _overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two convex quadrilaterals overlap deeper than SLACK (separating axes)."""
    for poly in (a, b):
        edges = np.roll(poly, -1, axis=0) - poly
        for normal in np.column_stack([-edges[:, 1], edges[:, 0]]):
            n = normal / np.hypot(*normal)
            pa, pb = a @ n, b @ n
            if min(pa.max(), pb.max()) - max(pa.min(), pb.min()) <= SLACK:
                return False
    return True


def _plain(text: str) -> str:
    for token in ("$", r"\mathdefault", "{", "}", "\N{MINUS SIGN}", " "):
        text = text.replace(token, "-" if token == "\N{MINUS SIGN}" else "")
    return text


def _numeric(text: str) -> bool:
    """Whether a tick label is a number (1.5, -2, 1e-4, 10^{-3}, 2x10^1, 50%)."""
    t = _plain(text)
    for sep in (r"\times", "\N{MULTIPLICATION SIGN}", r"\cdot"):
        t = t.replace(sep, "*")
    parts = re.split(r"[*^]", t)
    return all(_NUMBER.match(p) for p in parts if p) and any(parts)


def _axis_ticks(ax: Any, axis: Any) -> list[Any]:
    """The visible, non-empty tick label texts of `axis` inside the view."""
    lo, hi = sorted(axis.get_view_interval())
    out = []
    for locs, ticks in ((axis.get_majorticklocs(), axis.get_major_ticks),
                        (axis.get_minorticklocs(), axis.get_minor_ticks)):
        for loc, tick in zip(locs, ticks(len(locs)), strict=True):
            if not lo - 1e-9 * (hi - lo) <= loc <= hi + 1e-9 * (hi - lo):
                continue
            out += [lab for lab in (tick.label1, tick.label2)
                    if lab.get_visible() and lab.get_text().strip()]
    return out


def _axes_of(ax: Any) -> list[tuple[str, Any]]:
    names = [("x", ax.xaxis), ("y", ax.yaxis)]
    if _is_3d(ax):
        names.append(("z", ax.zaxis))
    return names


def _label_problems(ax: Any) -> list[str]:
    found = []
    for letter, axis in _axes_of(ax):
        ticks = _axis_ticks(ax, axis)
        if not ticks or not all(_numeric(t.get_text()) for t in ticks):
            continue                                # no numbers shown: nothing to name
        label = axis.label.get_text() if axis.label.get_visible() else ""
        if not label.strip():
            found.append(f"{_name(ax)}: no {letter} label")
        elif not _UNIT.search(label):
            found.append(f"{_name(ax)}: {letter} label '{label}' names no unit in [...] "
                         "('[-]' when dimensionless)")
    return found


def _title_problems(fig: Any, axes: list[Any]) -> list[str]:
    titles = []
    if getattr(fig, "_suptitle", None) is not None and fig._suptitle.get_text():
        titles.append(fig._suptitle.get_text())
    for ax in axes:
        titles += [t for t in (ax.get_title(loc) for loc in ("center", "left", "right")) if t]
    if not titles:
        return ["no title (neither a suptitle nor an axes title)"]
    lines = [re.sub(r"\s+", " ", line.replace("$", "")).strip().lower()
             for title in titles for line in title.splitlines()]
    lines = [line for line in lines if line]
    return [f"titles say the same: '{a}' and '{b}'" for a, b in itertools.combinations(lines, 2)
            if a == b or (min(len(a), len(b)) >= 8 and (a in b or b in a))]


def _boxes(fig: Any, axes: list[Any], renderer: Any) -> list[_Box]:
    def add(owner: Any, what: str, artist: Any) -> None:
        if artist is None or not artist.get_visible():
            return
        text = artist.get_text() if hasattr(artist, "get_text") else what
        if hasattr(artist, "get_text") and not text.strip():
            return
        if not isinstance(artist, Text):
            bbox = artist.get_window_extent(renderer)
            if bbox.width > 0 and bbox.height > 0:
                out.append(_Box(owner, what, text, _rectangle(bbox)))
            return
        # an annotation's own extent includes its arrow: the text alone; a turned text is the
        # turned rectangle of its upright extent, not the bounding box of that
        bbox = Text.get_window_extent(artist, renderer)
        angle, size = artist.get_rotation() % 360, None
        if angle % 90:
            artist.set_rotation(0)
            upright = Text.get_window_extent(artist, renderer)
            artist.set_rotation(angle)
            size = (upright.width, upright.height)
        if bbox.width > 0 and bbox.height > 0:
            out.append(_Box(owner, what, text,
                            _rectangle(bbox) if size is None else _rectangle(bbox, angle, size)))

    from matplotlib.text import Text

    out: list[_Box] = []
    add(None, "suptitle", getattr(fig, "_suptitle", None))
    for t in fig.texts:
        add(None, "figure text", t)
    for legend in fig.legends:
        add(None, "legend", legend)
    for ax in axes:
        for loc in ("title", "_left_title", "_right_title"):
            add(ax, "title", getattr(ax, loc, None))
        for letter, axis in _axes_of(ax):
            add(ax, f"{letter} label", axis.label)
            add(ax, "offset", axis.get_offset_text())
            for tick in _axis_ticks(ax, axis):
                add(ax, f"{letter} tick label", tick)
        for t in ax.texts:
            add(ax, "annotation", t)
        add(ax, "legend", ax.get_legend())
    return out

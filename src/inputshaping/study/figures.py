"""Figures of a study: empirical distributions (matplotlib, imported here only)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray


def cdf(values: NDArray[np.float64], ax: Any = None, *, xlabel: str = "",
        **kwargs: Any) -> Any:
    """Draw the empirical CDF of `values` (at most 2000 points, every quantile kept)."""
    from inputshaping.plot import axes

    ax = axes(ax)
    x = np.sort(np.asarray(values, dtype=float))
    # a 10^6-point step line draws slowly and looks the same as its 2000 evenly spaced ranks
    keep = np.unique(np.linspace(0, x.size - 1, min(x.size, 2000)).round().astype(int))
    lines = ax.plot(x[keep], (keep + 1) / x.size, drawstyle="steps-post", **kwargs)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("fraction of scenarios")
    ax.grid(True, alpha=0.3)
    return lines

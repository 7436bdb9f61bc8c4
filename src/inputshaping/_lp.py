"""Linear programs through HiGHS' own Python binding, ``highspy``: the one home of both LP users.

:func:`inputshaping.robust` and the spectrum programs of :mod:`inputshaping.calibrate.spectral`
solve many small dense programs. scipy's ``linprog`` drives the same solver (it vendors this
binding), but it always runs HiGHS' presolve, which costs more than the solve on these
programs, converts every matrix to its own sparse format, and cannot add rows to a solved
program; ``highspy`` does neither and can (the spectral programs grow their active set).
Imported here, on first use, so a program that never solves one never loads the solver.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

Rows = tuple[NDArray[np.int32], NDArray[np.int32], NDArray[np.float64]]
Bounds = tuple[NDArray[np.float64], NDArray[np.float64]]


def sparse_rows(dense: NDArray[np.float64]) -> Rows:
    """Row-wise (starts, indices, values) of the nonzero entries of a 2-D array."""
    rows, cols = np.nonzero(dense)
    starts = np.searchsorted(rows, np.arange(dense.shape[0])).astype(np.int32)
    return starts, cols.astype(np.int32), dense[rows, cols]


def program(cost: NDArray[np.float64], columns: Bounds, rows: Rows, row_bounds: Bounds) -> Any:
    """A HiGHS program ``min cost x`` with bounds on x and on the rows, presolve off.

    Parameters
    ----------
    cost : ndarray
        One entry per variable.
    columns : (ndarray, ndarray)
        Lower and upper bounds of the variables (``numpy.inf`` for none).
    rows : (ndarray, ndarray, ndarray)
        The constraint matrix row-wise: (starts, column indices, values), as
        :func:`sparse_rows` gives.
    row_bounds : (ndarray, ndarray)
        Lower and upper bounds of the rows.

    Returns
    -------
    highspy.Highs
        Ready to :func:`solve`; more rows may be added (``addRows``) and it solved again from
        its last basis.
    """
    import highspy

    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("presolve", "off")
    # addCols / addRows take the arrays as they are (HighsLp's fields copy them element-wise)
    none = np.zeros(0, dtype=np.int32)
    (col_lower, col_upper), (row_lower, row_upper) = columns, row_bounds
    h.addCols(cost.size, np.asarray(cost, dtype=float), np.asarray(col_lower, dtype=float),
              np.asarray(col_upper, dtype=float), 0, none, none, np.zeros(0))
    starts, index, value = rows
    h.addRows(len(row_lower), np.asarray(row_lower, dtype=float),
              np.asarray(row_upper, dtype=float), index.size, starts, index, value)
    return h


def solve(h: Any) -> NDArray[np.float64] | None:
    """Solve `h` (from its last basis, if any): the optimal x, or None if not found optimal."""
    import highspy

    h.run()
    if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
        return None
    return np.asarray(h.getSolution().col_value)

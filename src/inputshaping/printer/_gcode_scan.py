"""Vectorized reading of a block of G-code: its lines, commands, words and numbers.

A block is scanned as one byte array: a handful of passes over the bytes (line ends, comment
marks, the letters wanted), then work per line or per word only, never a Python loop over
lines (a block of about 256 KiB keeps every array in the cache and the calls few).

What is read (the post-processor's module docstring says what it means):

- a line's command is its first word, after any blanks: a letter (either case) and a number;
- a word is a letter (either case) and a number: an optional sign, digits and at most one
  point, ending at the first other character (a second point ends it too, as strtod reads);
  ``;`` starts a comment;
- the first such word of a letter on a line counts.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from inputshaping import _validation as check

#: longest number read (digits and at most one point, after an optional sign)
LONGEST = 19
#: bytes of newlines after a block: a number read from inside it ends inside
PAD = LONGEST + 2
_POW10 = 10.0 ** np.arange(LONGEST + 1)
_NL, _SEMI, _SPACE, _TAB, _DOT, _MINUS, _PLUS = 10, 59, 32, 9, 46, 45, 43
# command kinds
MOVE, G90, G91, G92, M82, M83 = 0, 1, 2, 3, 4, 5


def numbers(a: NDArray[np.uint8], begin: NDArray[np.int64]) -> NDArray[np.float64]:
    """The numbers starting at `begin` in `a` (nan where no digit), as ``float()`` reads them.

    A number is an optional sign, digits and at most one point; it ends at the first other
    character (a second point ends it too, as strtod reads). The numbers are read one column
    at a time, all together: Horner's rule on an integer mantissa (at most 18 digits), masked
    where a number has ended (no gathering of the ones still going), then the mantissa divided
    by a power of ten: one correctly rounded division for up to 15 digits.
    """
    c = a[begin]
    neg = c == _MINUS
    at = begin + (neg | (c == _PLUS))
    n = begin.size
    mantissa = np.zeros(n, dtype=np.int64)
    decimals = np.zeros(n, dtype=np.int8)
    digits = np.zeros(n, dtype=np.int8)
    point = np.zeros(n, dtype=bool)
    going = np.ones(n, dtype=bool)
    digit = np.empty(n, dtype=bool)
    for _ in range(LONGEST + 1):
        c = a[at]
        d = c - np.uint8(48)
        np.less_equal(d, 9, out=digit)
        dot = c == _DOT
        dot &= ~point
        going &= digit | dot
        if not going.any():
            break
        digit &= going
        np.multiply(mantissa, 10, out=mantissa, where=digit)
        np.add(mantissa, d, out=mantissa, where=digit)
        digits += digit
        decimals += digit & point
        point |= dot & going
        at += 1
    else:
        raise check.ParameterError(f"G-code: a number longer than {LONGEST} characters")
    if np.any(digits > 18):
        raise check.ParameterError("G-code: a number of more than 18 digits")
    value = mantissa / _POW10[decimals]
    value[digits == 0] = np.nan
    return np.where(neg, -value, value)


def lines(a: NDArray[np.uint8], size: int) -> tuple[NDArray[np.int64], NDArray[np.int64],
                                                       NDArray[np.int64]]:
    """Start, end (its newline) and first non-blank byte of every line.

    `a` is the block (`size` bytes) with one newline before it and :data:`PAD` after it.
    """
    nl = np.flatnonzero(a == _NL)
    count = int(np.searchsorted(nl, size))
    starts = nl[:count] + 1
    ends = nl[1:count + 1]
    lead = a[starts]
    if np.any((lead == _SPACE) | (lead == _TAB)):
        filled = np.flatnonzero((a != _SPACE) & (a != _TAB))
        return starts, ends, filled[np.searchsorted(filled, starts)]
    return starts, ends, starts


def commands(a: NDArray[np.uint8], first: NDArray[np.int64]) -> NDArray[np.int64]:
    """Each line's kind (MOVE for G0-G3, G90, G91, G92, M82, M83; -1 for anything else)."""
    c0 = a[first] | np.uint8(32)
    c1, c2, c3 = a[first + 1], a[first + 2], a[first + 3]

    def ends_word(c: NDArray[np.uint8]) -> NDArray[np.bool_]:
        return ((c - np.uint8(48)) > 9) & (c != 46)

    g, m = c0 == ord("g"), c0 == ord("m")
    kind = np.full(first.size, -1)
    kind[g & (c1 >= 48) & (c1 <= 51) & ends_word(c2)] = MOVE
    g9 = g & (c1 == 57) & ends_word(c3)
    kind[g9 & (c2 == 48)], kind[g9 & (c2 == 49)], kind[g9 & (c2 == 50)] = G90, G91, G92
    m8 = m & (c1 == 56) & ends_word(c3)
    kind[m8 & (c2 == 50)], kind[m8 & (c2 == 51)] = M82, M83
    return kind


def code_ends(a: NDArray[np.uint8], first: NDArray[np.int64], ends: NDArray[np.int64]
              ) -> NDArray[np.int64]:
    """Where each line's code ends: its first ``;`` or its newline (lines sorted)."""
    semis = np.flatnonzero(a == _SEMI)
    # a comment line's own mark is not inside any code: keep the marks after some code
    semis = semis[a[semis - 1] != _NL]
    return np.minimum(ends, first_hit(semis, first, ends, fill=ends))


def first_hit(hits: NDArray[np.int64], begin: NDArray[np.int64], stop: NDArray[np.int64],
              fill: NDArray[np.int64] | None = None) -> NDArray[np.int64]:
    """Per line, the first of the sorted positions `hits` in ``[begin, stop)``.

    Lines without one get `fill` (default -1). Lines are sorted and disjoint. Each line looks
    up its first hit, or, when the hits are fewer than the lines, each hit its line: the cost
    follows the smaller.
    """
    out = np.full(begin.size, -1) if fill is None else fill.copy()
    if hits.size == 0 or begin.size == 0:
        return out
    if hits.size >= begin.size:
        i = np.searchsorted(hits, begin)
        p = hits[np.minimum(i, hits.size - 1)]
        found = (i < hits.size) & (p < stop)
        out[found] = p[found]
        return out
    line = np.searchsorted(begin, hits, side="right") - 1
    ok = line >= 0
    ok[ok] = hits[ok] < stop[line[ok]]
    line, hits = line[ok], hits[ok]
    first = np.ones(line.size, dtype=bool)
    first[1:] = line[1:] != line[:-1]
    out[line[first]] = hits[first]
    return out


def first_numbers(a: NDArray[np.uint8], hits: list[NDArray[np.int64]], begin: NDArray[np.int64],
                  stop: NDArray[np.int64]) -> list[NDArray[np.float64]]:
    """Per line, the number after the first of each letter's positions `hits` (nan if none).

    All the letters' numbers are read by one call of :func:`numbers` (its cost is mostly per
    column, whatever the count).
    """
    at = [first_hit(h, begin, stop) for h in hits]
    found = [p >= 0 for p in at]
    parsed = numbers(a, np.concatenate([p[k] for p, k in zip(at, found, strict=True)]) + 1)
    out, used = [], 0
    for k in found:
        w = np.full(begin.size, np.nan)
        count = int(np.count_nonzero(k))
        w[k] = parsed[used:used + count]
        used += count
        out.append(w)
    return out


def letters(a: NDArray[np.uint8], which: str) -> NDArray[np.int64]:
    """Positions of a letter, or of ``"xy"`` or ``"xyz"``, in either case.

    ``"xy"`` is looked for in the block `a`; a letter (``"e"``, ``"z"``) and ``"xyz"`` in
    ``a | 32``, the block in lower case.
    """
    if which == "xy":
        return np.flatnonzero(is_xy(a))
    if which == "xyz":
        return np.flatnonzero((a - np.uint8(ord("x"))) < 3)
    return np.flatnonzero(a == ord(which))


def is_xy(c: NDArray[np.uint8]) -> NDArray[np.bool_]:
    """Whether each byte is X, Y, x or y."""
    # those four and nothing else have all the bits of 0x58 within 0x79
    return (c | np.uint8(0x21)) == 0x79

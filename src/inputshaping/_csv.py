"""A strict reader of numeric CSV bodies that names the line of every error.

The fast path is numpy's C parser (``numpy.loadtxt``), then a check that every value is finite.
When it refuses a body, a vectorized strict parser locates the first bad line and says why (an
empty field, a letter, a wrong number of fields), since loadtxt's own messages differ between numpy
versions. The strict parser accepts only plain decimals (``-12.5``, ``3``, ``1.5e-3``): it builds
each field's integer mantissa exactly and scales it by one division, so values with at most 18
significant digits come out correctly rounded, equal to loadtxt's.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from inputshaping._validation import ParameterError

# byte classes
_OTHER, _DIGIT, _DOT, _SIGN, _EXP, _SEP, _NL, _SPACE = range(8)
_CLASS = np.full(256, _OTHER, dtype=np.uint8)
_CLASS[ord("0"):ord("9") + 1] = _DIGIT
_CLASS[ord(".")] = _DOT
_CLASS[[ord("-"), ord("+")]] = _SIGN
_CLASS[[ord("e"), ord("E")]] = _EXP
_CLASS[ord(",")] = _SEP
_CLASS[ord("\n")] = _NL
_CLASS[[ord(" "), ord("\r"), ord("\t")]] = _SPACE

_MAX_DIGITS = 18  # an int64 holds 18 decimal digits exactly
_POW10_INT = 10 ** np.arange(_MAX_DIGITS + 1, dtype=np.int64)


def parse_rows(path: Path, data: bytes, ncols: int, first_line: int, *,
               in_memory: bool = False) -> NDArray[np.float64]:
    """Parse the comma-separated rows of `path` after its header into ``(n, ncols)`` floats.

    `data` is the file's content (already read to check the header: here only to count lines
    and, on an error, to locate it); `first_line` is the line number of the first data row.
    numpy parses the file from its path, which is faster than from a bytes buffer; with
    `in_memory` (an upload, which has no file) from `data`, and `path` only names it.
    """
    where = str(path)
    text = data.rstrip(b" \t\r\n")
    lines = text.count(b"\n") + 1 - (first_line - 1)
    if lines < 1:
        raise ParameterError(f"{where}: no data rows")

    def body() -> bytes:
        return text.split(b"\n", first_line - 1)[-1]

    try:
        rows = np.loadtxt(io.BytesIO(data) if in_memory else path, delimiter=",", dtype=float,
                          ndmin=2, comments=None, skiprows=first_line - 1, encoding="utf-8")
    except (ValueError, UnicodeDecodeError) as exc:
        strict_rows(body(), ncols, where, first_line)
        raise ParameterError(f"{where}: {exc}") from None
    if rows.shape[0] != lines:  # loadtxt skips blank lines: name the first
        strict_rows(body(), ncols, where, first_line)
    if rows.shape[1] != ncols:
        raise ParameterError(f"{where}, line {first_line}: expected {ncols} comma-separated "
                             f"values, got {rows.shape[1]}")
    finite = np.isfinite(rows).all(axis=1)
    if not finite.all():
        bad = int(np.argmin(finite))
        raise ParameterError(f"{where}, line {first_line + bad}: NaN or infinite value")
    return rows


def strict_rows(body: bytes, ncols: int, where: str, first_line: int) -> NDArray[np.float64]:
    """Parse plain decimals like :func:`parse_rows`, refusing anything else with its line."""
    body = body.rstrip(b" \t\r\n")
    if not body:
        raise ParameterError(f"{where}: no data rows")
    b = np.frombuffer(body + b"\n", dtype=np.uint8)
    cls = _CLASS[b]

    def line_of(pos: int) -> int:
        return first_line + int(np.count_nonzero(b[:pos] == 10))

    def fail(pos: int, what: str) -> None:
        raise ParameterError(f"{where}, line {line_of(pos)}: {what}")

    bad = np.flatnonzero(cls == _OTHER)
    if bad.size:
        fail(int(bad[0]), f"non-numeric value (byte {bytes(b[bad[0]:bad[0] + 1])!r})")
    is_sep = (cls == _SEP) | (cls == _NL)
    sep_pos = np.flatnonzero(is_sep)
    nfields = sep_pos.size
    fid = np.cumsum(is_sep, dtype=np.int64)
    fid -= is_sep  # a separator belongs to the field it ends
    nl_field = fid[cls == _NL]
    per_row = np.diff(nl_field, prepend=-1)
    wrong = np.flatnonzero(per_row != ncols)
    if wrong.size:
        row = int(wrong[0])
        fail(int(sep_pos[nl_field[row]]),
             f"expected {ncols} comma-separated values, got {int(per_row[row])}")
    nrows = nl_field.size

    starts = np.empty(nfields, dtype=np.int64)
    starts[0] = 0
    starts[1:] = sep_pos[:-1] + 1
    # the exponent marker and the decimal point of each field (at most one of each)
    e_pos = sep_pos.copy()
    for kind, name in ((_EXP, "exponent"), (_DOT, "decimal point")):
        idx = np.flatnonzero(cls == kind)
        counts = np.bincount(fid[idx], minlength=nfields)
        if np.any(counts > 1):
            fail(int(starts[np.argmax(counts > 1)]), f"more than one {name} in a value")
        if kind == _EXP:
            e_pos[fid[idx]] = idx
        else:
            dot_pos = e_pos.copy()
            dot_pos[fid[idx]] = idx
            if np.any(idx > e_pos[fid[idx]]):
                fail(int(idx[np.argmax(idx > e_pos[fid[idx]])]), "decimal point in an exponent")
    # blanks may pad a value but not split it: its non-blank bytes must be contiguous
    tok = np.flatnonzero((cls != _SPACE) & ~is_sep)
    n_tok = np.bincount(fid[tok], minlength=nfields)
    if np.any(n_tok == 0):
        fail(int(starts[np.argmax(n_tok == 0)]), "empty value")
    first = np.concatenate(([0], np.cumsum(n_tok)[:-1]))
    tok_start = tok[first]
    split = tok[first + n_tok - 1] - tok_start + 1 != n_tok
    if np.any(split):
        fail(int(tok_start[np.argmax(split)]), "blank inside a value")
    # a sign is allowed first in the value or first after the exponent marker
    sign_idx = np.flatnonzero(cls == _SIGN)
    sf = fid[sign_idx]
    mant_sign = sign_idx == tok_start[sf]
    exp_sign = sign_idx == e_pos[sf] + 1
    if not np.all(mant_sign | exp_sign):
        fail(int(sign_idx[np.argmin(mant_sign | exp_sign)]), "misplaced sign")

    dig = np.flatnonzero(cls == _DIGIT)
    df = fid[dig]
    in_mant = dig < e_pos[df]
    md, mf = dig[in_mant], df[in_mant]
    n_frac = np.bincount(mf, weights=md > dot_pos[mf], minlength=nfields)
    # leading zeros carry no significant digit: drop them so "0.000012345" is 5 digits
    nonzero = b[md] != ord("0")
    seen = np.cumsum(nonzero)
    field_start = np.searchsorted(mf, mf)  # first mantissa digit of each digit's field
    before = seen[field_start] - nonzero[field_start]
    keep = (seen - before) > 0
    keep |= np.r_[mf[1:] != mf[:-1], True] & ~keep  # a field of zeros keeps its last "0"
    md, mf = md[keep], mf[keep]
    n_mant = np.bincount(mf, minlength=nfields)
    if np.any(n_mant == 0):
        fail(int(starts[np.argmax(n_mant == 0)]), "empty or non-numeric value")
    if np.any(n_mant > _MAX_DIGITS):
        fail(int(starts[np.argmax(n_mant > _MAX_DIGITS)]),
             f"more than {_MAX_DIGITS} significant digits")
    last = np.cumsum(n_mant) - 1
    rank = last[mf] - np.arange(md.size)
    terms = (b[md] - 48).astype(np.int64) * _POW10_INT[rank]
    mant = np.add.reduceat(terms, np.concatenate(([0], np.cumsum(n_mant)[:-1]))).astype(float)

    ed, ef = dig[~in_mant], df[~in_mant]
    has_e = e_pos < sep_pos
    if np.any(np.bincount(ef, minlength=nfields)[has_e] == 0):
        fail(int(e_pos[has_e][np.argmax(np.bincount(ef, minlength=nfields)[has_e] == 0)]),
             "exponent without digits")
    n_exp = np.bincount(ef, minlength=nfields)
    erank = (np.cumsum(n_exp) - 1)[ef] - np.arange(ed.size)
    exponent = np.bincount(ef, weights=(b[ed] - 48) * 10.0 ** erank, minlength=nfields)
    neg_exp = np.zeros(nfields, dtype=bool)
    neg_exp[sf[exp_sign]] = b[sign_idx[exp_sign]] == ord("-")
    exponent[neg_exp] *= -1
    scale = exponent - n_frac
    with np.errstate(over="ignore"):
        value = np.where(scale >= 0, mant * 10.0 ** np.maximum(scale, 0),
                         mant / 10.0 ** np.maximum(-scale, 0))
    neg = np.zeros(nfields, dtype=bool)
    neg[sf[mant_sign]] = b[sign_idx[mant_sign]] == ord("-")
    value[neg] *= -1
    big = np.flatnonzero(~np.isfinite(value))
    if big.size:
        fail(int(starts[big[0]]), "value out of the double-precision range")
    return value.reshape(nrows, ncols)

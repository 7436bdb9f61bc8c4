"""Strict readers of numeric CSV files that name the line of every error.

A file is read whole (at most :data:`MAX_FILE_BYTES`, refused before reading; a UTF-8 byte order
mark, as Excel writes it, is dropped). The fast path for the rows is numpy's C parser
(``numpy.loadtxt``), then a check that every value is finite. When it refuses a body, a vectorized
strict parser locates the first bad line and says why (an empty field, a letter, a wrong number of
fields), since loadtxt's own messages differ between numpy versions. The strict parser accepts only
plain decimals (``-12.5``, ``3``, ``1.5e-3``): it builds each field's integer mantissa exactly and
scales it by one division, so values with at most 18 significant digits come out correctly
rounded, equal to loadtxt's.
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from inputshaping._validation import ParameterError

#: Largest file any reader opens (256 MB, about 13 minutes of 3-axis data at 3200 Hz).
MAX_FILE_BYTES = 256 * 2**20

#: Largest step between samples, relative to the median step, still called uniform sampling.
#: Klipper stamps each sample with 6 decimals (1 µs at 3200 Hz is 0.3 % of a step); a dropped
#: sample doubles a step.
SAMPLING_TOLERANCE = 0.25

BOM = b"\xef\xbb\xbf"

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


def read_bytes(path: str | os.PathLike[str]) -> tuple[Path, bytes]:
    """The path and content of a file (UTF-8 byte order mark dropped), refused when unreadable."""
    p = Path(path)
    try:
        size = p.stat().st_size
    except OSError as exc:
        raise ParameterError(f"{p}: cannot read ({exc.strerror})") from None
    if p.is_dir():
        raise ParameterError(f"{p}: is a folder, not a file")
    if size > MAX_FILE_BYTES:
        raise ParameterError(f"{p}: {size / 2**20:.0f} MB is larger than the "
                             f"{MAX_FILE_BYTES // 2**20} MB a reader opens")
    if size == 0:
        raise ParameterError(f"{p}: empty file")
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise ParameterError(f"{p}: cannot read ({exc.strerror})") from None
    return p, data.removeprefix(BOM)


def split_header(p: Path, data: bytes) -> list[str]:
    """The column names of the first line (a leading ``#`` dropped; CSV quoting as Klipper's)."""
    end = data.find(b"\n")
    head = data if end < 0 else data[:end]
    try:
        text = head.decode("utf-8").strip()
    except UnicodeDecodeError:
        raise ParameterError(f"{p}, line 1: not a text header") from None
    try:
        names = next(csv.reader([text.lstrip("#")]), [])
    except csv.Error as e:  # e.g. a bare carriage return inside the line (no \n line ends)
        raise ParameterError(f"{p}, line 1: not a CSV header ({e})") from None
    return [c.strip() for c in names]


def check_time(p: Path, time: NDArray[np.float64], first_line: int, unit: str = "line") -> None:
    """Refuse time that does not increase or is not uniformly sampled, naming the line."""
    if time.size < 2:
        raise ParameterError(f"{p}: at least 2 samples are needed, got {time.size}")
    dt = np.diff(time)
    bad = np.flatnonzero(dt <= 0)
    if bad.size:
        raise ParameterError(f"{p}, {unit} {first_line + int(bad[0]) + 1}: time does not increase "
                             f"({time[bad[0]]:.9g} then {time[bad[0] + 1]:.9g})")
    step = float(np.median(dt))
    off = np.flatnonzero(np.abs(dt - step) > SAMPLING_TOLERANCE * step)
    if off.size:
        i = int(off[0])
        raise ParameterError(f"{p}, {unit} {first_line + i + 1}: sampling is not uniform (step "
                             f"{dt[i]:.6g} s, median {step:.6g} s)")


def parse_rows(path: Path, data: bytes, ncols: int, first_line: int, *,
               in_memory: bool = False, usecols: Sequence[int] | None = None
               ) -> NDArray[np.float64]:
    """Parse the comma-separated rows of `path` after its header into ``(n, ncols)`` floats.

    `data` is the file's content (already read to check the header: here only to count lines
    and, on an error, to locate it); `first_line` is the line number of the first data row.
    numpy parses the file from its path, which is faster than from a bytes buffer; with
    `in_memory` (an upload, which has no file) from `data`, and `path` only names it. With
    `usecols`, only those columns are read and returned (the others, e.g. the empty column under
    Klipper's ``shapers:``, may hold anything); every row must still have `ncols` fields.
    """
    where = str(path)
    if usecols is None:  # Klipper's raw CSVs, several times faster than loadtxt
        start = 0
        for _ in range(first_line - 1):
            start = data.find(b"\n", start) + 1
        if start:  # the body as it is when it ends in one line end (Klipper's), else trimmed
            ends_clean = data[-1:] == b"\n" and data[-2:-1] not in (b"\n", b"\r", b" ", b"\t")
            rows = fixed_rows(data if ends_clean else data.rstrip(b" \t\r\n") + b"\n", ncols,
                              start)
            if rows is not None:
                return rows
    text = data.rstrip(b" \t\r\n")
    lines = text.count(b"\n") + 1 - (first_line - 1)
    if lines < 1:
        raise ParameterError(f"{where}: no data rows")
    width = ncols if usecols is None else len(usecols)

    def locate() -> None:
        body = text.split(b"\n", first_line - 1)[-1]
        if usecols is not None:
            body = _columns(body, ncols, usecols, where, first_line)
        strict_rows(body, width, where, first_line)

    try:
        rows = np.loadtxt(io.BytesIO(data) if in_memory else path, delimiter=",", dtype=float,
                          ndmin=2, comments=None, skiprows=first_line - 1, encoding="utf-8",
                          usecols=usecols)
    except (ValueError, UnicodeDecodeError) as exc:
        locate()
        raise ParameterError(f"{where}: {exc}") from None
    if rows.shape[0] != lines:  # loadtxt skips blank lines: name the first
        locate()
    if usecols is not None:  # loadtxt ignores the fields after the last used column
        start = 0
        for _ in range(first_line - 1):
            start = text.index(b"\n", start) + 1
        if text.count(b",", start) != rows.shape[0] * (ncols - 1):
            locate()
    if rows.shape[1] != width:
        raise ParameterError(f"{where}, line {first_line}: expected {ncols} comma-separated "
                             f"values, got {rows.shape[1]}")
    finite = np.isfinite(rows).all(axis=1)
    if not finite.all():
        bad = int(np.argmin(finite))
        raise ParameterError(f"{where}, line {first_line + bad}: NaN or infinite value")
    return rows


_MAX_INT_DIGITS = 9  # with up to 6 decimals the integer N = value * 10^d stays below 2^53
_PAD = 16  # bytes before a body's first field that an 8-byte load ending in it may touch
_BLOCK = 2**18  # bytes of lines :func:`fixed_rows` reads at once


def _digits(words: NDArray[np.uint64], keep: NDArray[np.uint64] | np.uint64
            ) -> NDArray[np.uint64]:
    """The integer of the top `keep` bytes of each little-endian 8-byte word, all ASCII digits.

    The masked bytes become leading zeros; three multiply-shift steps combine the digit bytes
    pairwise (the first byte in memory is the most significant digit): 8 digits in 6 passes.
    """
    v = words & keep
    v -= np.uint64(0x3030303030303030) & keep
    v = v * np.uint64(10) + (v >> np.uint64(8))
    v &= np.uint64(0x00FF00FF00FF00FF)
    v = v * np.uint64(100) + (v >> np.uint64(16))
    v &= np.uint64(0x0000FFFF0000FFFF)
    v = v * np.uint64(10000) + (v >> np.uint64(32))
    v &= np.uint64(0xFFFFFFFF)
    return v


def fixed_rows(data: bytes, ncols: int, start: int = 0) -> NDArray[np.float64] | None:
    r"""Rows of ``data[start:]`` written with one ``%.Nf`` format (Klipper's raw CSVs), or None.

    Every field must be ``[-]digits.digits`` with the same number of decimals N <= 6 and at most
    9 integer digits, every line `ncols` fields, each ending in ``\n``. A field's value is the
    exact integer of its digits divided by 10^N: one correctly rounded division, equal to what
    strtod (and so loadtxt) gives. Anything else returns None (the general reader takes it),
    so this path is only ever a faster way to the same numbers. The body is read in blocks of
    whole lines (:data:`_BLOCK` bytes) into one output array: the temporaries stay a few times
    a block whatever the file's size.
    """
    if start < _PAD:  # room for the words that end in the first field
        data, start = bytes(_PAD) + data[start:], _PAD
    if len(data) == start or not data.endswith(b"\n"):
        return None
    buf = np.frombuffer(data, dtype=np.uint8)
    # every byte as the first of an 8-byte word (unaligned loads)
    words = np.ndarray((buf.size - 7,), dtype="<u8", buffer=buf, strides=(1,))
    bounds, lo = [], start
    while lo < buf.size:
        hi = data.find(b"\n", min(lo + _BLOCK, buf.size - 1)) + 1
        bounds.append((lo, hi, int(np.count_nonzero(buf[lo:hi] == 10)) * ncols))
        lo = hi
    out = np.empty(sum(n for _, _, n in bounds))
    n_dec, at = None, 0
    for lo, hi, n in bounds:
        n_dec = _fixed_block(buf, words, lo, hi, out=out[at:at + n], ncols=ncols, n_dec=n_dec)
        if n_dec is None:
            return None
        at += n
    return out.reshape(-1, ncols)


def _fixed_block(buf: NDArray[np.uint8], words: NDArray[np.uint64], lo: int, hi: int, *,
                 out: NDArray[np.float64], ncols: int, n_dec: int | None) -> int | None:
    """Parse the whole lines ``buf[lo:hi]`` into `out` (one value per field); their decimals.

    None when the lines are not in the fixed format (of `n_dec` decimals, when given) or do not
    hold ``out.size`` fields. Only whole-array comparisons and counts touch every byte; the
    digits are read as the 8-byte words ending at each field's separator and decimal point
    (:func:`_digits`).
    """
    b = buf[lo:hi]
    newline = b == 10
    n_rows = int(np.count_nonzero(newline))
    # bytes allowed: \n , - . 0-9 (44..57 but not "/"); then only the separators are <= 44
    if (np.count_nonzero((b < 44) | (b > 57)) != n_rows or np.count_nonzero(b == 47)):
        return None
    sep = np.flatnonzero(b <= 44)
    nfields = sep.size
    if nfields != out.size or nfields != n_rows * ncols or not newline[sep[ncols - 1::ncols]].all():
        return None
    first = np.empty(nfields, dtype=np.int64)
    first[0] = 0
    first[1:] = sep[:-1] + 1
    if n_dec is None:
        n_dec = int(sep[0] - 1 - np.argmax(b[:sep[0]] == 46)) if 46 in b[:sep[0]] else -1
    dots = sep - n_dec - 1
    if not 0 <= n_dec <= 6 or np.count_nonzero(b == 46) != nfields or np.any(
            dots <= first) or not (b[dots] == 46).all():
        return None
    neg = b[first] == 45
    n_int = dots - first - neg
    if (np.count_nonzero(b == 45) != np.count_nonzero(neg) or np.any(n_int < 1)
            or np.any(n_int > _MAX_INT_DIGITS)):
        return None  # a sign inside the digits, or no or too many integer digits
    decimals = (1 << 64) - (1 << (64 - 8 * n_dec)) if n_dec else 0  # the top n_dec bytes
    value = _digits(words[sep + (lo - 8)], np.uint64(decimals))
    low = np.minimum(n_int, 8).astype(np.uint64)  # integer digits in the word before the dot
    ints = _digits(words[dots + (lo - 8)],
                   ~((np.uint64(1) << (np.uint64(64) - np.uint64(8) * low)) - np.uint64(1)))
    ninth = np.flatnonzero(n_int > 8)
    ints[ninth] += (b[dots[ninth] - 9] - np.uint64(48)) * np.uint64(10**8)
    value += ints * np.uint64(10**n_dec)
    np.divide(value, 10.0**n_dec, out=out)
    np.negative(out, out=out, where=neg)
    return n_dec


def _columns(body: bytes, ncols: int, usecols: Sequence[int], where: str, first_line: int
             ) -> bytes:
    """`body` with only `usecols` kept, each line checked to hold `ncols` fields (slow path)."""
    out = []
    for i, line in enumerate(body.rstrip(b" \t\r\n").split(b"\n")):
        fields = line.split(b",")
        if len(fields) != ncols:
            raise ParameterError(f"{where}, line {first_line + i}: expected {ncols} "
                                 f"comma-separated values, got {len(fields)}")
        out.append(b",".join(fields[c] for c in usecols))
    return b"\n".join(out)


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

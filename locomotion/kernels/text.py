"""Bulk parsing of a BVH motion block: decimal numbers in rows of a fixed width.

`parse_rows_into` reads ASCII bytes once, writing each number where it belongs and checking
every row's width as it goes. A number is parsed exactly as Python's float() reads it when
its significand has at most 15 digits and its decimal exponent is within +-22 (then one
IEEE multiplication or division of two exact values rounds it correctly); anything else
(longer numbers, nan, inf, stray characters) stops the parse with a status, and the caller
takes its slow, line-exact path instead. BVH exporters write 6-10 significant digits.
"""
import numpy as np
from numba import njit

OK = 0
BAD_ROW = 1      # a row with the wrong number of values (status[1] = its line)
BAD_NUMBER = 2   # something that is not a plain decimal number (status[1] = its line)
SHORT = 3        # fewer rows than asked for (status[2] = rows found)

_P10 = np.array([10.0 ** k for k in range(23)])


@njit(cache=True)
def _is_space(c):
    return c == 32 or (9 <= c <= 13) or (28 <= c <= 31)


@njit(cache=True)
def _digits(buf, i, n, mant, digits):
    """Decimal digits from buf[i] onto mant: (mant, significant digits, digits read, index)."""
    start = i
    while i < n and 48 <= buf[i] <= 57:
        d = buf[i] - 48
        if mant != 0 or d != 0:
            digits += 1
        if digits <= 18:
            mant = mant * 10 + d
        i += 1
    return mant, digits, i - start, i


@njit(cache=True)
def _number(buf, i, n, p10, out, k):
    """Parse the token at buf[i]; write it to out[k]. Returns the index after it, or -1."""
    neg = False
    c = buf[i]
    if c == 45 or c == 43:          # - +
        neg = c == 45
        i += 1
    mant, digits, seen, i = _digits(buf, i, n, 0, 0)
    frac = 0
    if i < n and buf[i] == 46:      # .
        mant, digits, more, j = _digits(buf, i + 1, n, mant, digits)
        frac = j - (i + 1)
        seen += more
        i = j
    if seen == 0 or digits > 15:
        return -1
    e = 0
    if i < n and (buf[i] == 101 or buf[i] == 69):   # e E
        i += 1
        eneg = False
        if i < n and (buf[i] == 45 or buf[i] == 43):
            eneg = buf[i] == 45
            i += 1
        ed = 0
        while i < n and 48 <= buf[i] <= 57:
            if e < 10000:
                e = e * 10 + (buf[i] - 48)
            ed += 1
            i += 1
        if ed == 0:
            return -1
        if eneg:
            e = -e
    if i < n and not _is_space(buf[i]):
        return -1
    e10 = e - frac
    if mant == 0:
        v = 0.0
    elif 0 <= e10 <= 22:
        v = float(mant) * p10[e10]
    elif -22 <= e10 < 0:
        v = float(mant) / p10[-e10]
    else:
        return -1
    out[k] = -v if neg else v
    return i


@njit(cache=True)
def parse_rows_into(out, status, buf, rows, cols, p10):
    """out (rows * cols,) float64 <- the first `rows` non-blank lines of `buf` (uint8), each
    holding exactly `cols` numbers; status (3,) int64 <- (code, 0-based line, rows found).
    Lines after the last row are not read."""
    n = buf.shape[0]
    i = 0
    line = 0
    row = 0
    col = 0
    while i < n and row < rows:
        c = buf[i]
        if c == 10:
            if col != 0:
                if col != cols:
                    status[0], status[1], status[2] = BAD_ROW, line, row
                    return
                row += 1
                col = 0
            line += 1
            i += 1
        elif _is_space(c):
            i += 1
        else:
            if col >= cols:
                status[0], status[1], status[2] = BAD_ROW, line, row
                return
            i = _number(buf, i, n, p10, out, row * cols + col)
            if i < 0:
                status[0], status[1], status[2] = BAD_NUMBER, line, row
                return
            col += 1
    if col != 0 and row < rows:
        if col != cols:
            status[0], status[1], status[2] = BAD_ROW, line, row
            return
        row += 1
    status[0] = OK if row == rows else SHORT
    status[1], status[2] = line, row


def parse_rows(text_bytes, rows, cols):
    """(data (rows, cols) float64 or None, status (code, line, rows found))."""
    buf = np.frombuffer(text_bytes, np.uint8)
    out = np.empty(rows * cols)
    status = np.zeros(3, np.int64)
    parse_rows_into(out, status, buf, rows, cols, _P10)
    if status[0] != OK:
        return None, tuple(int(s) for s in status)
    return out.reshape(rows, cols), (OK, int(status[1]), rows)

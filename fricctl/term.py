"""Terminal output within the terminal's width: the width, wrapped prose lines and fitted tables.

Every line a command prints on stdout fits :func:`width` columns: the terminal's width (``COLUMNS`` when
set, else the size of the terminal on stdout), or :data:`PIPE_WIDTH` when stdout is not a terminal (a
file, a pipe, a test). Prose is wrapped at spaces (a word longer than the line, e.g. a path, is kept
whole); a table too wide for the line first wraps its longest text cells inside their columns, then, if
still too wide, is printed as several tables of fewer columns, each repeating the first column. The full
tables (every column, every digit) are in the report's files.
"""

from __future__ import annotations

import os
import sys
import textwrap

#: Width of the output when stdout is not a terminal (and ``COLUMNS`` is not set).
PIPE_WIDTH = 100
#: No narrower than this, whatever the terminal says.
MIN_WIDTH = 40
#: A column is not wrapped narrower than this (or its longest word).
MIN_COLUMN = 12
GAP = "  "


def width(stream=None) -> int:
    """Columns available on ``stream`` (default ``sys.stdout``): ``COLUMNS``, the terminal's width, or
    :data:`PIPE_WIDTH` when it is not a terminal."""
    env = os.environ.get("COLUMNS", "")
    if env.strip().isdigit() and int(env) > 0:
        return max(MIN_WIDTH, int(env))
    stream = sys.stdout if stream is None else stream
    try:
        if stream.isatty():
            return max(MIN_WIDTH, os.get_terminal_size(stream.fileno()).columns)
    except (AttributeError, OSError, ValueError):
        pass
    return PIPE_WIDTH


def wrap(text: str, limit: int | None = None, start: int = 0) -> str:
    """``text`` with every line longer than ``limit`` (default :func:`width`) wrapped at spaces; the
    continuation lines are indented two more than the line's own indent. ``start``: columns already used
    on the first line (output of an earlier ``nl=False``)."""
    limit = width() if limit is None else limit
    out = []
    for i, line in enumerate(str(text).split("\n")):
        used = start if i == 0 else 0
        if used + len(line) <= limit:
            out.append(line)
            continue
        indent = " " * (len(line) - len(line.lstrip(" ")))
        pad = "\x00" * used  # stands for what is already on the line
        lines = textwrap.wrap(pad + line, limit, subsequent_indent=indent + "  ", break_long_words=False,
                              break_on_hyphens=False, drop_whitespace=True, replace_whitespace=False)
        if lines and used:
            lines[0] = lines[0][used:] if lines[0].startswith(pad) else lines[0].replace("\x00", "")
            if not lines[0].strip():  # the text did not fit after what was there: start below
                lines = lines[1:]
                lines[0:0] = [""]
        out.append("\n".join(lines) if lines else line)
    return "\n".join(out)


_column = 0  # characters already printed on stdout's current line (after echo(..., nl=False))


def echo(text: str = "", nl: bool = True, err: bool = False) -> None:
    """``typer.echo`` with the text wrapped to :func:`width` (stdout only: a one-line error on stderr
    stays one line)."""
    import typer

    global _column
    if err:
        typer.echo(text, nl=nl, err=True)
        return
    s = wrap(text, start=_column)
    typer.echo(s, nl=nl)
    last = s.rsplit("\n", 1)[-1]
    _column = 0 if nl else (len(last) if "\n" in s else _column + len(last))


def fit_columns(headers, rows, limit: int, max_width: int | None = None) -> list[int]:
    """Widths of the columns of a table within ``limit`` characters (gaps included) when the longest text
    cells are wrapped; a column is not made narrower than its longest word or :data:`MIN_COLUMN`. May
    exceed ``limit`` (then the caller splits the table)."""
    cells = [[str(h)] + [str(r[i]) for r in rows] for i, h in enumerate(headers)]
    natural = [max(len(c) for c in col) for col in cells]
    if max_width is not None:
        natural = [min(w, max(max_width, _longest_word(col))) for w, col in zip(natural, cells)]
    floor = [min(w, max(MIN_COLUMN, _longest_word(col))) for w, col in zip(natural, cells)]
    room = limit - len(GAP) * (len(natural) - 1)
    if sum(natural) <= room:
        return natural
    # the widest columns are narrowed to one common cap (water filling): the largest cap that fits
    lo, hi = 1, max(natural)
    while lo < hi:
        cap = (lo + hi + 1) // 2
        if sum(max(f, min(n, cap)) for n, f in zip(natural, floor)) <= room:
            lo = cap
        else:
            hi = cap - 1
    return [max(f, min(n, lo)) for n, f in zip(natural, floor)]


def _balanced(groups, w, first, limit):
    """The same number of column groups as ``groups`` (a greedy split), with their widths evened out (no
    last group of one column), when every group still fits ``limit``."""
    k = len(groups)
    cols = [i for g in groups for i in g]
    target = sum(len(GAP) + w[i] for i in cols) / k
    out, cur, used = [], [], 0.0
    for n, i in enumerate(cols):
        left = len(cols) - n  # columns not yet placed, this one included
        if cur and (used + (len(GAP) + w[i]) / 2 > target) and len(out) < k - 1 and left >= k - len(out) - 1:
            out.append(cur)
            cur, used = [], 0.0
        cur.append(i)
        used += len(GAP) + w[i]
    out.append(cur)
    if len(out) == k and all(first + sum(len(GAP) + w[i] for i in g) <= limit for g in out):
        return out
    return groups


def _longest_word(col) -> int:
    return max((len(word) for c in col for word in c.split()), default=1)


def _render(headers, rows, w) -> list[str]:
    def cell_lines(s, n):
        s = str(s)
        if len(s) <= n:
            return [s]
        return textwrap.wrap(s, n, break_long_words=True, break_on_hyphens=False) or [""]

    def block(cells):
        parts = [cell_lines(c, n) for c, n in zip(cells, w)]
        height = max(len(p) for p in parts)
        return [GAP.join((p[k] if k < len(p) else "").ljust(n) for p, n in zip(parts, w)).rstrip()
                for k in range(height)]

    out = block(headers)
    out.append(GAP.join("-" * n for n in w))
    for r in rows:
        out += block(r)
    return out


def table(headers, rows, max_width: int | None = None, limit: int | None = None) -> str:
    """A fixed-width table within ``limit`` columns (default :func:`width`): long text cells wrapped in
    their column (``max_width``: wrap any cell longer than this), and, when the columns still do not fit,
    split into several tables that each repeat the first column (a table of one row: one line per column)."""
    limit = width() if limit is None else limit
    headers = [str(h) for h in headers]
    rows = [[str(c) for c in r] for r in rows]
    w = fit_columns(headers, rows, limit, max_width)
    if sum(w) + len(GAP) * (len(w) - 1) <= limit or len(headers) <= 2:
        return "\n".join(_render(headers, rows, w))
    if len(rows) == 1:  # one row (a report on one run): one line per column, header then value
        return table([headers[0], rows[0][0]], [[h, c] for h, c in zip(headers[1:], rows[0][1:])],
                     max_width=max_width, limit=limit)
    # too many columns: groups of columns, each with the first (the row's name)
    first = min(w[0], max(MIN_COLUMN, limit // 3))
    groups, cur, used = [], [], first
    for i in range(1, len(headers)):
        need = len(GAP) + w[i]
        if cur and used + need > limit:
            groups.append(cur)
            cur, used = [], first
        cur.append(i)
        used += need
    groups.append(cur)
    groups = _balanced(groups, w, first, limit)
    blocks = []
    for g in groups:
        idx = [0] + g
        hs = [headers[i] for i in idx]
        rs = [[r[i] for i in idx] for r in rows]
        blocks.append("\n".join(_render(hs, rs, fit_columns(hs, rs, limit, max_width))))
    return "\n\n".join(blocks)


__all__ = ["PIPE_WIDTH", "echo", "table", "width", "wrap"]

"""The package's one CSV writer and reader.

Two shapes of table:

- **rows**: a list of dicts (one per row) under a header of field names, numbers and text
  mixed (benchmark rows, the validation report): :func:`write_rows`, :func:`read_rows`;
- **arrays**: a 2-d array of numbers under a header (a run's diagram, cross-sections, velocity
  and tracer record): :func:`write_array`, :func:`read_array`.

Floats are written with ``repr``, the shortest text that reads back to the same float, so a
table re-read with these functions (or ``float()``) gives back exactly the values written.
Integers are written as integers, booleans as ``True``/``False``, ``None`` (or a missing key)
as an empty field. Lines end in ``\\n``; text with commas or quotes is quoted as the ``csv``
module does. An array table may carry ``# text`` comment lines above its header (a record's
metadata); :func:`read_array` reads an empty field as nan and skips a byte-order mark.
"""

from __future__ import annotations

import csv
import numbers
from pathlib import Path

import numpy as np

__all__ = ["write_rows", "read_rows", "write_array", "read_array", "cell"]


def cell(value) -> str:
    """The text of one CSV field (see the module docstring for the rules)."""
    if value is None:
        return ""
    if isinstance(value, (bool, np.bool_)):
        return str(bool(value))
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        return repr(float(value))
    return str(value)


def write_rows(path, rows, fields) -> Path:
    """Write one line per dict of ``rows`` under the header ``fields``.

    Parameters
    ----------
    path : str or path-like
        The file; its folder is created if missing.
    rows : iterable of mapping
        Keys missing from a row are left empty; keys not in ``fields`` are not written.
    fields : sequence of str
        The header, in column order.

    Returns
    -------
    pathlib.Path
    """
    return _write(path, fields, ([cell(r.get(k)) for k in fields] for r in rows))


def _write(path, header, lines, comments=()) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="", encoding="utf-8") as fh:
        fh.writelines(f"# {c}\n" for c in comments)
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(header)
        w.writerows(lines)
    return path


def _parse(text: str):
    if text == "":
        return None
    if text in ("True", "False"):
        return text == "True"
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def read_rows(path, text=()) -> list[dict]:
    """The rows of a table written by :func:`write_rows`, numbers parsed.

    Parameters
    ----------
    path : str or path-like
    text : collection of str
        Fields kept as text even where a value looks like a number (names, notes).

    Returns
    -------
    list of dict
        One dict per line: an empty field is None, ``True``/``False`` a bool, an integer an
        int, any other number a float, anything else (and every field in ``text``) a str.
    """
    with Path(path).open(newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    return [{k: (v if k in text else _parse(v)) for k, v in r.items()} for r in rows]


def write_array(path, header, values, *, comments=()) -> Path:
    """Write a 2-d array of numbers under a header.

    Parameters
    ----------
    path : str or path-like
        The file; its folder is created if missing.
    header : sequence of str
        One name per column.
    values : array_like, shape (n_rows, len(header))
    comments : sequence of str, optional
        Lines written as ``# text`` above the header (metadata such as a record's time);
        :func:`read_array` gives them back with ``comments=True``.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    ValueError
        ``values`` is not 2-d with one column per header name.
    """
    values = np.asarray(values, dtype=float)
    if values.ndim != 2 or values.shape[1] != len(header):
        raise ValueError(f"values must have shape (n_rows, {len(header)}) for a header of "
                         f"{len(header)} names, got {values.shape}")
    # row by row: a long diagram is never held as text or Python floats all at once
    return _write(path, header, ([repr(v) for v in row.tolist()] for row in values),
                  comments)


def read_array(path, *, comments: bool = False):
    """The header and the values of a table written by :func:`write_array`.

    Lines starting with ``#`` above the header are comments; a byte-order mark (as Excel
    writes one) is skipped; an empty field reads as nan (a masked pixel).

    Parameters
    ----------
    path : str or path-like
    comments : bool
        Also return the comment lines (without their leading ``#`` and blanks).

    Returns
    -------
    header : list of str
    values : ndarray, shape (n_rows, len(header))
        ``(comment lines, header, values)`` with ``comments=True``.

    Raises
    ------
    ValueError
        Naming the file: not UTF-8 text, no header, a field that is not a number, or a row
        whose length differs from the header's.
    """
    path = Path(path)
    try:
        with path.open(newline="", encoding="utf-8-sig") as fh:
            text = fh.read().splitlines()
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start}); save it "
                         "as UTF-8 CSV") from None
    notes = []
    while text and text[0].startswith("#"):
        notes.append(text.pop(0)[1:].strip())
    lines = [row for row in csv.reader(text) if row]
    if not lines:
        raise ValueError(f"{path}: no header line")
    header, body = lines[0], lines[1:]
    try:
        rows = [[float(v) if v.strip() else np.nan for v in row] for row in body]
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
    if any(len(row) != len(header) for row in rows):
        raise ValueError(f"{path}: every row must hold {len(header)} fields, as the header")
    values = np.array(rows, dtype=float).reshape(len(rows), len(header))
    return (notes, header, values) if comments else (header, values)

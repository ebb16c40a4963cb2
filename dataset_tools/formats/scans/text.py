"""Scans in text files (.xyz, .txt, .pts, .csv): a point a line, separated by whitespace or
commas, x y z first (or where a header line of column names puts them), anything after them
ignored. Colours come from columns named r g b (or red green blue) or, without a header, from
columns 4-6 where they are integers 0..255 (5-7 of a PTS line: x y z intensity r g b). A PTS
file's point-count lines and lines starting with '#' are skipped."""

import re
from pathlib import Path

import numpy as np

from ...reading import read_text
from .scan import PointCloudError, Scan, eight_bit, finite_scan

FIX = "an XYZ file has x y z first on every line"
_NAME = re.compile(r"[A-Za-z_][\w.\[\]()/-]*")
_COLOURS = (("r", "g", "b"), ("red", "green", "blue"))


def read_text_scan(path: Path) -> Scan:
    """The points of a text scan, its colours where it has them."""
    lines = read_text(path, PointCloudError, FIX).splitlines()
    counts = path.suffix.lower() == ".pts"  # PTS: a line of one integer, the point count, before each scan
    start, header = _header(lines, counts)
    rows = [line for line in lines[start:] if _data(line, counts)]
    if not rows:
        raise PointCloudError(f"{path}: no points; {FIX}")
    if any("," in row for row in rows):
        rows = [row.replace(",", " ") for row in rows]
    xyz = _named(header, ("x", "y", "z")) or (0, 1, 2)
    try:
        table = np.loadtxt(rows, ndmin=2, comments=None)
    except ValueError:
        table = None  # rows of unequal length or not numbers: only x y z are read, from each row
    if table is None or table.shape[1] <= max(xyz):
        try:
            table = np.loadtxt(rows, usecols=xyz, ndmin=2, comments=None)
            xyz = (0, 1, 2)
        except ValueError:
            number, line = _first_bad(lines, start, counts, max(xyz) + 1)
            raise PointCloudError(f"{path}:{number}: '{line.strip()[:60]}' does not start with "
                                  f"{_count(max(xyz) + 1)} numbers; {FIX}") from None
    return finite_scan(path, table[:, list(xyz)], _colours(table, header, counts), None, "line of x y z")


def _colours(table: np.ndarray, header: list | None, counts: bool) -> np.ndarray | None:
    """(n, 3) uint8 of the named colour columns, or of the unnamed ones that hold 0..255 integers."""
    columns = next(filter(None, (_named(header, names) for names in _COLOURS)), None)
    if columns is None and header is None and table.shape[1] >= 6:
        columns = (4, 5, 6) if counts and table.shape[1] == 7 else (3, 4, 5)
        values = table[:, columns]
        if not ((values == np.round(values)) & (values >= 0) & (values <= 255)).all():
            columns = None
    if columns is None or max(columns) >= table.shape[1]:
        return None
    return eight_bit(table[:, columns])


def _named(header: list | None, names: tuple) -> tuple | None:
    """The columns of `names` in the header, or None when it lacks one of them."""
    if header is None or not set(names) <= set(header):
        return None
    return tuple(header.index(name) for name in names)


def _words(line: str) -> list[str]:
    return line.strip().lstrip("#/").replace(",", " ").replace('"', " ").replace("'", " ").split()


def _numbers(words: list[str]) -> bool:
    try:
        [float(word) for word in words]
    except ValueError:
        return False
    return bool(words)


def _header(lines: list[str], counts: bool) -> tuple[int, list | None]:
    """(index of the first data line, the header's lower-case column names or None): blank and
    comment lines, PTS counts and one header line of names may come before the points."""
    header = None
    for index, line in enumerate(lines):
        words = _words(line)
        if not line.strip() or (counts and _count_line(words)):
            continue
        if _numbers(words):
            return index, header
        names = [word.lower() for word in words]
        comment = line.lstrip().startswith(("#", "//"))
        if header is None and all(_NAME.fullmatch(word) for word in words) and (
                not comment or {"x", "y", "z"} <= set(names)):  # a comment is a header only if it names x y z
            header = names
        elif not comment:
            return index, header
    return len(lines), header


def _count_line(words: list[str]) -> bool:
    return len(words) == 1 and words[0].isdigit()


def _data(line: str, counts: bool) -> bool:
    stripped = line.strip()
    return bool(stripped) and not stripped.startswith("#") and not (counts and stripped.isdigit())


def _first_bad(lines: list[str], start: int, counts: bool, needed: int) -> tuple[int, str]:
    """(line number, line) of the first data line without `needed` leading numbers."""
    for number, line in enumerate(lines[start:], start=start + 1):
        words = line.replace(",", " ").split()
        if _data(line, counts) and (len(words) < needed or not _numbers(words[:needed])):
            return number, line
    return start + 1, lines[start] if start < len(lines) else ""


def _count(number: int) -> str:
    return {3: "three", 4: "four", 5: "five", 6: "six"}.get(number, str(number))

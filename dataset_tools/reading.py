"""Reading files safely, the checks every reader shares: bytes and text with the system's errors
turned into ours, JSON documents of a known format and version with typed keys and no NaN, arrays
of numbers of a shape and finite, and the arrays of an npz archive. Each raises the reader's own
InputError subclass, naming the file and the place in it (line, key, array) on one line."""

import json
import math
import struct
import zipfile
import zlib

import numpy as np

# What numpy's and zipfile's decoders raise on bytes that are not an archive of theirs
NPZ_ERRORS = (zipfile.BadZipFile, zlib.error, struct.error, OSError, EOFError, ValueError, KeyError,
              NotImplementedError, RuntimeError)
_KINDS = {int: "an integer", float: "a number", str: "a string", bool: "true or false", dict: "an object",
          list: "a list", type(None): "null"}


def first_line(error: BaseException, limit: int = 120) -> str:
    """An exception's message as one short line, for a message of ours that quotes it."""
    return (str(error).splitlines() or [type(error).__name__])[0][:limit]


def number_rows(path, lines: list[str], first: int, width: int, meaning: str, error) -> np.ndarray:
    """(len(lines), width) float64 of text lines of numbers, line `first` of `path` the first of
    them; `error` names the first line that does not hold `width` numbers (`meaning` says what they are)."""
    try:
        rows = np.loadtxt(lines, ndmin=2, comments=None) if lines else np.zeros((0, width))
    except ValueError:
        rows = np.zeros((len(lines), 0))
    if rows.shape != (len(lines), width):
        k = next((k for k, line in enumerate(lines) if not _holds_numbers(line, width)), 0)
        raise error(f"{path}:{first + k}: expected {width} numbers ({meaning}), found '{lines[k].strip()[:60]}'")
    return rows


def _holds_numbers(line: str, count: int) -> bool:
    try:
        return len([float(word) for word in line.split()]) == count
    except ValueError:
        return False


def read_bytes(path, error) -> bytes:
    """The file's bytes; a missing or unreadable file is refused as `error`, like bad content."""
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise error(f"{path}: no such file") from None
    except OSError as failure:
        raise error(f"{path}: cannot be read ({failure.strerror or first_line(failure)})") from None


def read_text(path, error, fix: str = "") -> str:
    """The file as UTF-8 text (ASCII is UTF-8)."""
    data = read_bytes(path, error)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as failure:
        line = data[:failure.start].count(b"\n") + 1
        raise error(f"{path}:{line}: not text (byte {failure.start} is not UTF-8){'; ' + fix if fix else ''}") from None


class _NonFinite:
    """What json reads NaN, Infinity and 1e999 as, found and refused after parsing."""


def _non_finite_float(text):
    value = float(text)
    return value if math.isfinite(value) else _NonFinite()


def _find_non_finite(value, place=""):
    """The key path of the first non-finite number in a parsed document, or None."""
    if isinstance(value, _NonFinite):
        return place or "the document"
    items = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, list) else ()
    for key, item in items:
        found = _find_non_finite(item, f"{place}.{key}" if isinstance(key, str) else f"{place}[{key}]")
        if found:
            return found.lstrip(".")
    return None


def read_json(path, error, fmt: str | None = None, versions: tuple = (1,), unversioned: int | None = None,
              fix: str = "", what: str = ""):
    """The JSON document at `path`, refused (`error`) when it is not valid JSON, holds NaN or an
    infinite number anywhere, or (with `fmt`) is not an object of that "format" (a `what`) whose
    "version" is one of `versions`; files written before versions were written read as
    `unversioned`."""
    return parse_json(read_text(path, error, fix), path, error, fmt, versions, unversioned, fix, what)


def parse_json(text: str, path, error, fmt: str | None = None, versions: tuple = (1,),
               unversioned: int | None = None, fix: str = "", what: str = ""):
    """read_json of a text read elsewhere (a JSON header inside an archive); `path` names it."""
    fix = f"; {fix}" if fix else ""
    try:
        document = json.loads(text, parse_constant=lambda token: _NonFinite(), parse_float=_non_finite_float)
    except json.JSONDecodeError as failure:
        raise error(f"{path}:{failure.lineno}: not valid JSON ({failure.msg}), the file is corrupt or "
                    f"truncated{fix}") from None
    except (ValueError, RecursionError) as failure:  # an integer of over 4300 digits, nesting too deep
        raise error(f"{path}: not JSON we read ({first_line(failure)}){fix}") from None
    place = _find_non_finite(document)
    if place:
        raise error(f"{path}: key '{place}' is NaN or infinite; every number must be finite{fix}")
    if fmt is None:
        return document
    found = document.get("format") if isinstance(document, dict) else None
    what = what or fmt
    if found != fmt:
        raise error(f"{path}: not a {what} (format {found!r}, expected {fmt!r}){fix}")
    version = document.get("version", unversioned)
    if version not in versions or isinstance(version, bool):
        readable = " or ".join(str(v) for v in versions)
        raise error(f"{path}: {what} of version {version!r}; this toolkit reads version {readable} of {fmt}{fix}")
    return document


def _kind(value) -> str:
    return "true or false" if isinstance(value, bool) else _KINDS.get(type(value), type(value).__name__)


def check(value, schema, path, error, place: str = "", fix: str = ""):
    """`value` (parsed JSON) against `schema`, refused naming the key: a type (int is not bool,
    float takes integers too), a dict of keys (a key ending in '?' may be absent), a one-item
    list (a list of such items) or a tuple of alternatives (None: null is allowed). Returns value."""
    fix = f"; {fix}" if fix else ""
    if isinstance(schema, tuple):
        if value is None and None in schema:
            return value
        schema = next(option for option in schema if option is not None)
    if isinstance(schema, dict):
        if not isinstance(value, dict):
            raise error(f"{path}: key '{place or 'the document'}' is {_kind(value)}, not an object{fix}")
        for key, item_schema in schema.items():
            name = key.rstrip("?")
            inner = f"{place}.{name}" if place else name
            if name in value:
                check(value[name], item_schema, path, error, inner, fix[2:])
            elif not key.endswith("?"):
                raise error(f"{path}: key '{inner}' is missing{fix}")
    elif isinstance(schema, list):
        if not isinstance(value, list):
            raise error(f"{path}: key '{place}' is {_kind(value)}, not a list{fix}")
        for index, item in enumerate(value):
            check(item, schema[0], path, error, f"{place}[{index}]", fix[2:])
    else:
        allowed = (int, float) if schema is float else schema
        if not isinstance(value, allowed) or (isinstance(value, bool) and schema is not bool):
            raise error(f"{path}: key '{place}' is {_kind(value)}, not {_KINDS[schema]}{fix}")
    return value


def numbers(value, shape: tuple, path, error, place: str, fix: str = "") -> np.ndarray:
    """A JSON array of numbers as float64 of `shape` (None: any length along that axis)."""
    fix = f"; {fix}" if fix else ""
    try:
        array = np.asarray(value)
    except (ValueError, OverflowError):
        array = np.asarray(None)
    if array.dtype.kind not in "iuf" or array.ndim != len(shape) or any(
            want is not None and size != want for size, want in zip(array.shape, shape)):
        wanted = " x ".join("n" if want is None else str(want) for want in shape)
        raise error(f"{path}: key '{place}' must be a {wanted} array of numbers{fix}")
    return array.astype(np.float64)


def finite(array, path, error, what: str, fix: str = "", rows: bool = True) -> None:
    """Refuse NaN or infinite values in a numeric array, naming the first one's row (`what` k:
    vertex 5, frame 3) or, with rows False, its index in `what` (array 'tsdf_2' at (i, j, k))."""
    if array.dtype.kind in "fc" and not np.isfinite(array).all():
        index = [int(i) for i in np.argwhere(~np.isfinite(array))[0]]
        where = (f"{what} {index[0]} has a NaN or infinite value" if rows
                 else f"{what} holds a NaN or infinite value at index {tuple(index)}")
        raise error(f"{path}: {where}; every value must be finite{'; ' + fix if fix else ''}")


def npz_arrays(path, error, keys=None, fix: str = "", what: str = "npz archive") -> dict:
    """The arrays named in `keys` (every array when None; a function of the archive's names: those
    it returns) of the .npz archive at `path`, refused when the file is missing, not an npz archive
    (a `what`), truncated, or lacks one of them."""
    fix = f"; {fix}" if fix else ""
    if not path.is_file():
        raise error(f"{path}: no such file{fix}")
    try:
        archive = np.load(path, allow_pickle=False)
    except NPZ_ERRORS as failure:
        raise error(f"{path}: not a readable {what}, or a truncated one ({first_line(failure)}){fix}") from None
    if not isinstance(archive, np.lib.npyio.NpzFile):
        raise error(f"{path}: a single .npy array, not a readable {what}{fix}")
    with archive:
        arrays = {}
        names = archive.files
        for key in names if keys is None else keys(names) if callable(keys) else keys:
            if key not in names:
                raise error(f"{path}: no array '{key}'; not a readable {what}{fix}")
            try:
                arrays[key] = archive[key]
            except NPZ_ERRORS as failure:
                raise error(f"{path}: array '{key}' cannot be read, the file is corrupt or truncated "
                            f"({first_line(failure)}){fix}") from None
    return arrays

"""Scans in LAS and LAZ files, read with laspy (LAZ through its lazrs backend): the scaled
coordinates, and the 16-bit RGB of the point formats that have it as 8 bits. Imported only
when such a file is read, so the add-on loads in Blender's Python, which lacks laspy."""

import struct
from pathlib import Path

import numpy as np

from ...reading import first_line
from .scan import PointCloudError, Scan, eight_bit, finite_scan

INSTALL = "pip install laspy==2.7.0 lazrs==0.8.2 (pinned in requirements.txt)"
# What laspy and lazrs raise on bytes that are not a LAS/LAZ file (lazrs.LazrsError is a RuntimeError)
LASPY_ERRORS = (ValueError, struct.error, EOFError, OSError, IndexError, KeyError, RuntimeError, OverflowError)
LAZ_CHUNK = 1_000_000  # points: the largest chunk a writer picks (laszip's default is 50,000)


def read_las_scan(path: Path) -> Scan:
    """The points of a LAS or LAZ file; refused when it is not one, is truncated, or holds fewer
    points than its header says."""
    laspy = _laspy(path)
    _check_header(path)
    try:
        with np.errstate(over="ignore", invalid="ignore"):  # absurd scales: infinite points, dropped
            # lazrs's sequential decoder: its parallel one panics on some corrupt chunk tables
            las = laspy.read(path, laz_backend=laspy.LazBackend.Lazrs)
            xyz = np.asarray(las.xyz, np.float64)
    except BaseException as failure:
        if not _refusable(failure, laspy.errors.LaspyException):
            raise
        raise PointCloudError(f"{path}: not a readable LAS/LAZ file, or a truncated one "
                              f"({first_line(failure)})") from None
    if len(las.points) != las.header.point_count:
        raise PointCloudError(f"{path}: {len(las.points)} points where its header promises "
                              f"{las.header.point_count}; the file is truncated")
    colors = None
    if {"red", "green", "blue"} <= set(las.point_format.dimension_names) and len(las.points):
        rgb = np.stack([np.asarray(las.red), np.asarray(las.green), np.asarray(las.blue)], axis=1).astype(np.uint16)
        # the standard says 16 bits; many writers store 8-bit values unscaled, so a file whose
        # values all lie in 0..255 is read as 8 bits (as CloudCompare does)
        colors = eight_bit(rgb) if rgb.max() > 255 else rgb.astype(np.uint8)
    return finite_scan(path, xyz, colors, None, "point record")


def _refusable(failure: BaseException, *more) -> bool:
    """Whether laspy or lazrs failed on the file's bytes (rather than on a bug or an interrupt):
    lazrs (Rust) panics on some corrupt data, as pyo3's PanicException, a BaseException."""
    return isinstance(failure, (*LASPY_ERRORS, *more)) or type(failure).__name__ == "PanicException"


def _laspy(path: Path):
    """The laspy module, with lazrs for a LAZ file; refused naming the packages when missing."""
    laz = path.suffix.lower() == ".laz"
    try:
        import laspy
        if laz:
            import lazrs  # noqa: F401  (laspy's LAZ backend, found by laspy itself)
    except ImportError:
        raise PointCloudError(f"{path}: reading {path.suffix.lower()} needs the laspy"
                              f"{' and lazrs packages' if laz else ' package'}; install them with {INSTALL}") from None
    return laspy


def _check_header(path: Path) -> None:
    """Refuse a header whose counts and offsets the file cannot hold, before laspy and lazrs
    allocate what it promises (a corrupt count asks for terabytes; lazrs aborts the process
    when an allocation fails). Offsets and sizes per the LAS 1.0-1.4 specifications."""
    try:
        _check_file(path)
    except OSError as failure:
        raise PointCloudError(f"{path}: cannot be read ({failure.strerror or first_line(failure)})") from None


def _check_file(path: Path) -> None:
    size = path.stat().st_size
    with open(path, "rb") as handle:
        head = handle.read(min(size, 1 << 16))
        offset, count, record = _check_counts(path, head, size)
        if count and head[104] & 0xC0:  # LAZ sets bit 7 (or 6) of the point format
            head += handle.read(max(0, offset - len(head)))  # the VLRs, before the points
            laszip = _check_laszip(path, head, struct.unpack_from("<H", head, 94)[0], record, count)
            _check_chunks(path, handle, size, offset, count, laszip)


def _check_chunks(path: Path, handle, size: int, offset: int, count: int, laszip: bytes) -> None:
    """Refuse a LAZ file whose chunk table does not fit it, or whose chunks hold fewer points than
    its header promises (laspy allocates them all before lazrs finds them missing)."""
    handle.seek(offset)
    table = struct.unpack("<q", handle.read(8).ljust(8, b"\0"))[0]
    if table == -1:  # a writer that could not seek back puts the offset at the end
        handle.seek(size - 8)
        table = struct.unpack("<q", handle.read(8))[0]
    handle.seek(max(0, min(table, size)))
    version, chunks = struct.unpack("<II", handle.read(8).ljust(8, b"\xff"))
    if not offset + 8 <= table <= size - 8 or version != 0 or chunks > size - offset:
        raise PointCloudError(f"{path}: its LAZ chunk table (at byte {table}: version {version}, {chunks} "
                              "chunks) does not fit the file; the file is truncated or corrupt")
    try:
        import lazrs
    except ImportError:
        raise PointCloudError(f"{path}: its points are LAZ-compressed, which needs the lazrs package; install it "
                              f"with {INSTALL}") from None
    handle.seek(offset)
    try:
        entries = lazrs.read_chunk_table(handle, lazrs.LazVlr(laszip)) or []
    except BaseException as failure:
        if not _refusable(failure):
            raise
        raise PointCloudError(f"{path}: its LAZ chunk table cannot be read ({first_line(failure)}); the file is "
                              "corrupt") from None
    held, stored = sum(points for points, _ in entries), sum(size for _, size in entries)
    if held < count or stored > table - offset - 8:
        raise PointCloudError(f"{path}: its LAZ chunks hold {held} points in {stored} bytes where its header promises "
                              f"{count} points in {table - offset - 8}; the file is truncated or corrupt")


def _check_counts(path: Path, head: bytes, size: int) -> tuple[int, int, int]:
    """(offset of the point data, point count, point record length) of a LAS header whose counts
    fit the file (for LAZ, _check_chunks checks the count)."""
    if len(head) < 227 or head[:4] != b"LASF":
        raise PointCloudError(f"{path}: not a LAS/LAZ file (no LASF signature and 227-byte header)")
    version, (header_size, offset, vlrs) = (head[24], head[25]), struct.unpack_from("<HII", head, 94)
    point_format, (record, count) = head[104], struct.unpack_from("<HI", head, 105)
    evlr_start, evlrs, least = 0, 0, {3: 235, 4: 375}.get(version[1], 227)
    if version[0] != 1 or version[1] > 4 or header_size < least:
        raise PointCloudError(f"{path}: LAS version {version[0]}.{version[1]} with a header of {header_size} bytes; "
                              "laspy reads LAS 1.0 to 1.4 (headers of 227, 235 and 375 bytes)")
    if version[1] == 4 and len(head) >= 375:
        evlr_start, evlrs = struct.unpack_from("<QI", head, 235)
        count = count or struct.unpack_from("<Q", head, 247)[0]
    if not header_size + 54 * vlrs <= offset <= size or evlr_start + 60 * evlrs > size:
        raise PointCloudError(f"{path}: its header puts {vlrs} VLRs and the points at byte {offset} and {evlrs} "
                              f"EVLRs at byte {evlr_start}, past the file's {size} bytes; the file is truncated or "
                              "corrupt")
    if not point_format & 0xC0 and count * record > size - offset:
        raise PointCloudError(f"{path}: its header promises {count} points of {record} bytes, more than its "
                              f"{size - offset} bytes of point data hold; the file is truncated")
    return offset, count, record


def _check_laszip(path: Path, head: bytes, at: int, record: int, count: int) -> bytes:
    """The payload of the laszip VLR of a LAZ file (the VLRs start at byte `at` of `head`), refused
    when missing, when its items do not add up to the header's point record length, or when its
    chunks are larger than the points (lazrs allocates a whole chunk first)."""
    for _ in range(struct.unpack_from("<I", head, 100)[0]):
        if at + 54 > len(head):
            break
        user, number, length = head[at + 2:at + 18].rstrip(b"\0"), *struct.unpack_from("<HH", head, at + 18)
        if user == b"laszip encoded" and number == 22204:
            payload = head[at + 54:at + 54 + length]  # compressor ... chunk size ... item count, items (type, size)
            items = struct.unpack_from("<H", payload, 32)[0] if len(payload) >= 34 else 0
            sizes = [struct.unpack_from("<H", payload, 36 + 6 * k)[0] for k in range(items)
                     if len(payload) >= 40 + 6 * k]
            if len(payload) < 34 or not items or len(sizes) != items or sum(sizes) != record:
                raise PointCloudError(f"{path}: its laszip VLR describes items of {sum(sizes)} bytes where a point "
                                      f"record has {record}; the file is corrupt")
            chunk = struct.unpack_from("<I", payload, 12)[0]
            if chunk != 0xFFFFFFFF and chunk > max(count, LAZ_CHUNK):  # 0xFFFFFFFF: chunks of varying size
                raise PointCloudError(f"{path}: its laszip VLR has chunks of {chunk} points, more than its {count} "
                                      "points; the file is corrupt")
            return payload
        at += 54 + length
    raise PointCloudError(f"{path}: LAZ-compressed points (point format {head[104]}) without the laszip VLR that "
                          "says how; the file is corrupt")

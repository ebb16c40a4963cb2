"""LZF decompression (liblzf's format, what PCL writes in a PCD's DATA binary_compressed), in
pure Python: liblzf's binding on PyPI comes without wheels (it needs a C compiler on every
machine) and cannot ship inside the Blender extension. A stream is a run of tokens, each a
control byte c: c < 32: the c + 1 bytes that follow, literally; else a back reference of length
(c >> 5) + 2 (c >> 5 == 7: plus the next byte) to the bytes ((c & 31) << 8) + the next byte + 1
back, which may run on into the bytes it writes."""

from pathlib import Path

from .scan import PointCloudError


def decompress(path: Path, data: bytes, size: int) -> bytearray:
    """The `size` bytes that the LZF stream `data` holds; refused (naming the file and the byte of
    the stream) when it is malformed or decompresses to any other size."""
    out, at, end, written = bytearray(size), 0, len(data), 0
    try:
        while at < end:
            token, control = at, data[at]
            at += 1
            if control < 32:  # a literal run
                length = control + 1
                if at + length > end or written + length > size:
                    raise _malformed(path, token, f"a literal run of {length} bytes", size)
                out[written:written + length] = data[at:at + length]
                at += length
                written += length
                continue
            length = control >> 5
            if length == 7:
                length += data[at]
                at += 1
            start = written - ((control & 31) << 8) - data[at] - 1
            at += 1
            length += 2
            if start < 0 or written + length > size:
                raise _malformed(path, token, f"a back reference of {length} bytes to output byte {start}", size)
            if written - start >= length:
                out[written:written + length] = out[start:start + length]
            else:  # it overlaps what it writes: the last `distance` bytes again and again
                distance = written - start
                out[written:written + length] = (out[start:written] * (length // distance + 1))[:length]
            written += length
    except IndexError:  # a back reference cut off after its control byte
        raise PointCloudError(f"{path}: its LZF data ends inside a back reference; the file is truncated or "
                              "corrupt") from None
    if written != size:
        raise PointCloudError(f"{path}: its LZF data decompresses to {written} bytes where the header promises "
                              f"{size}; the file is truncated or corrupt")
    return out


def _malformed(path: Path, at: int, what: str, size: int) -> PointCloudError:
    return PointCloudError(f"{path}: byte {at} of its LZF data starts {what}, past the data or the {size} bytes "
                           "it promises; the file is corrupt")

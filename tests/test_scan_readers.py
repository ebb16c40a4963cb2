"""read_scan_file against files of every format written by other tools (plyfile, laspy, pye57)
or by hand from the formats' specifications (PCD and its LZF): the points (to 1e-6),
colours and classes read back; E57 scans land where their poses put them; points with NaN
coordinates are dropped with their colours; files that are not what their suffix says, and a
missing package, are refused by name."""

import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scan_files import (
    CLASSES,
    COLOURS,
    POINTS,
    X_QUARTER_TURN,
    lzf_compress,
    rotated,
    write_e57,
    write_las,
    write_pcd,
    write_ply,
    write_spherical_e57,
    write_text,
)

from dataset_tools.errors import InputError
from dataset_tools.formats.scans import SCAN_SUFFIXES, PointCloudError, lzf, read_scan_file

ROOT = Path(__file__).resolve().parent.parent


def assert_scan(scan, points, colors=None, classes=None):
    assert scan.points.dtype == np.float64 and scan.points.shape == (len(points), 3)
    assert np.allclose(scan.points, points, atol=1e-6, rtol=0)
    assert (scan.colors is None) == (colors is None) and (colors is None or (
        scan.colors.dtype == np.uint8 and np.array_equal(scan.colors, colors)))
    assert (scan.classes is None) == (classes is None) and (classes is None or (
        scan.classes.dtype == np.uint8 and np.array_equal(scan.classes, classes)))


@pytest.mark.parametrize("text, byte_order, coordinate, colour", [
    (True, "=", "f4", "u1"), (False, "<", "f4", "u1"), (False, ">", "f8", "u1"), (False, "<", "f8", "u2"),
    (False, ">", "f4", "f4"), (True, "=", "f8", "f4")])
def test_ply_ascii_and_binary_float_and_double_with_colours_normals_and_classes(tmp_path, text, byte_order,
                                                                                 coordinate, colour):
    path = write_ply(tmp_path / "scan.ply", text=text, byte_order=byte_order, coordinate=coordinate, colour=colour)
    assert_scan(read_scan_file(path), POINTS, COLOURS, CLASSES)


def test_ply_without_colours_or_classes_has_none(tmp_path):
    scan = read_scan_file(write_ply(tmp_path / "plain.ply", colors=None, classes=None, text=True))
    assert_scan(scan, POINTS)
    assert np.array_equal(scan.class_ids(), np.zeros(len(POINTS), np.uint8))


def rows(points, *columns) -> list[str]:
    return [" ".join(f"{value:g}" for value in (*point, *(column[k] for column in columns)))
            for k, point in enumerate(points)]


def test_text_scans_with_headers_separators_counts_and_colours(tmp_path):
    csv = [line.replace(" ", ",") for line in rows(POINTS, *COLOURS.T)]
    assert_scan(read_scan_file(write_text(tmp_path / "a.csv", ["x,y,z,red,green,blue", *csv])), POINTS, COLOURS)
    assert_scan(read_scan_file(write_text(tmp_path / "b.txt", ["//X,Y,Z,R,G,B", *csv])), POINTS, COLOURS)
    reordered = [" ".join(line.split()[3:] + line.split()[:3]) for line in rows(POINTS, *COLOURS.T)]
    assert_scan(read_scan_file(write_text(tmp_path / "c.txt", ["r g b x y z", *reordered])), POINTS, COLOURS)
    # no header: columns 4-6 are colours when they are integers 0..255, not when they are normals
    assert_scan(read_scan_file(write_text(tmp_path / "d.xyz", rows(POINTS, *COLOURS.T))), POINTS, COLOURS)
    normals = np.full((len(POINTS), 3), 0.5)
    assert_scan(read_scan_file(write_text(tmp_path / "e.xyz", rows(POINTS, *normals.T))), POINTS)
    # PTS: a count line before each scan, x y z intensity r g b
    intensity = np.full(len(POINTS), -1200)
    lines = rows(POINTS, intensity, *COLOURS.T)
    assert_scan(read_scan_file(write_text(tmp_path / "f.pts", ["4", *lines[:4], "2", *lines[4:]])), POINTS, COLOURS)
    assert_scan(read_scan_file(write_text(tmp_path / "g.xyz", ["# exported by a scanner", *rows(POINTS)])), POINTS)


def test_text_lines_without_three_numbers_are_refused_naming_the_line(tmp_path):
    with pytest.raises(PointCloudError, match=r"h.csv:3: '1,2' does not start with three numbers"):
        read_scan_file(write_text(tmp_path / "h.csv", ["x,y,z", "0,0,0", "1,2"]))
    with pytest.raises(PointCloudError, match=r"i.xyz: no points; an XYZ file has x y z"):
        read_scan_file(write_text(tmp_path / "i.xyz", ["# nothing", ""]))


@pytest.mark.parametrize("suffix", [".las", ".laz"])
def test_las_and_laz_by_laspy_read_back_scaled_with_8_bit_colours(tmp_path, suffix):
    assert_scan(read_scan_file(write_las(tmp_path / f"scan{suffix}")), POINTS, COLOURS)
    assert_scan(read_scan_file(write_las(tmp_path / f"plain{suffix}", colors=None)), POINTS)


def test_las_truncated_at_a_point_is_refused(tmp_path):
    path = write_las(tmp_path / "cut.las")
    path.write_bytes(path.read_bytes()[:-34])  # one point record of format 3 fewer
    with pytest.raises(PointCloudError, match="cut.las: its header promises 6 points of 34 bytes, more than its 170 "
                                              "bytes of point data hold; the file is truncated"):
        read_scan_file(path)


def test_e57_scans_land_where_their_poses_put_them_and_invalid_points_are_skipped(tmp_path):
    first, second = POINTS[:4], POINTS[4:]
    invalid = np.array([0, 2, 0, 0])  # the second point of the first scan has no return
    path = write_e57(tmp_path / "two.e57", [(first, COLOURS[:4], X_QUARTER_TURN, [10.0, 0.0, 0.0], invalid),
                                            (second, COLOURS[4:], [1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -2.0], None)])
    keep = invalid == 0
    expected = np.concatenate([rotated(first[keep], X_QUARTER_TURN, [10.0, 0.0, 0.0]), second + [0.0, 0.0, -2.0]])
    assert_scan(read_scan_file(path), expected, np.concatenate([COLOURS[:4][keep], COLOURS[4:]]))
    assert np.allclose(expected[0], [10.5, -2.0, 1.25])  # x stays, y -> z, z -> -y: a quarter turn about x


def test_e57_in_spherical_coordinates_is_turned_into_cartesian(tmp_path):
    rae = np.array([[2.0, 0.0, 0.0], [1.0, np.pi / 2, 0.0], [3.0, 0.0, np.pi / 2]])
    path = write_spherical_e57(tmp_path / "sphere.e57", rae, [1.0, 2.0, 3.0])
    assert_scan(read_scan_file(path), [[3.0, 2.0, 3.0], [1.0, 3.0, 3.0], [1.0, 2.0, 6.0]])


@pytest.mark.parametrize("kind", ["ascii", "binary", "binary_compressed"])
@pytest.mark.parametrize("packed", [True, False])
def test_pcd_of_every_data_kind_with_packed_or_separate_colours(tmp_path, kind, packed):
    assert_scan(read_scan_file(write_pcd(tmp_path / "scan.pcd", kind, packed=packed)), POINTS, COLOURS)
    assert_scan(read_scan_file(write_pcd(tmp_path / "plain.pcd", kind, colors=None)), POINTS)


def test_points_with_nan_or_infinite_coordinates_are_dropped_with_their_colours(tmp_path):
    holes = POINTS.copy()
    holes[[1, 4], [0, 2]] = np.nan, np.inf  # an organized cloud's cells without a return
    keep = np.array([True, False, True, True, False, True])
    for kind in ("ascii", "binary", "binary_compressed"):
        assert_scan(read_scan_file(write_pcd(tmp_path / f"{kind}.pcd", kind, points=holes)), POINTS[keep],
                    COLOURS[keep])
    assert_scan(read_scan_file(write_ply(tmp_path / "holes.ply", points=holes)), POINTS[keep], COLOURS[keep],
                CLASSES[keep])
    lines = rows(holes, *COLOURS.T)
    assert_scan(read_scan_file(write_text(tmp_path / "holes.xyz", lines)), POINTS[keep], COLOURS[keep])
    with pytest.raises(PointCloudError, match="nothing.pcd: every one of its 6 points has a NaN or infinite"):
        read_scan_file(write_pcd(tmp_path / "nothing.pcd", "binary", points=np.full((6, 3), np.nan)))
    with pytest.raises(PointCloudError, match=r"empty.ply: no points \(the file holds no vertex\)"):
        read_scan_file(write_ply(tmp_path / "empty.ply", points=np.zeros((0, 3)), colors=None, classes=None))


def test_files_that_are_not_what_their_suffix_says_are_refused_naming_the_file(tmp_path):
    ply = write_ply(tmp_path / "scan.ply").read_bytes()
    for suffix in SCAN_SUFFIXES:
        if suffix != ".ply":
            (tmp_path / f"ply{suffix}").write_bytes(ply)
            with pytest.raises(PointCloudError, match=rf"ply{suffix}(:\d+)?: "):
                read_scan_file(tmp_path / f"ply{suffix}")
    messages = {".las": r"not a LAS/LAZ file \(no LASF signature", ".e57": "not a readable E57 file",
                ".pcd": "not a PCD file", ".xyz": "not text"}
    for suffix, message in messages.items():
        with pytest.raises(PointCloudError, match=message):
            read_scan_file(tmp_path / f"ply{suffix}")
    write_text(tmp_path / "scan.obj", ["v 0 0 0"])
    for path, message in ((tmp_path / "scan.obj", "'.obj' is not a scan format we read; give one of .ply, .las"),
                          (tmp_path / "missing.e57", "no such file"), (tmp_path, "a folder, not a point cloud")):
        with pytest.raises(InputError, match=message):
            read_scan_file(path)


def test_a_missing_package_is_named_with_the_format_that_needs_it(tmp_path):
    """In a Python without laspy, lazrs and pye57 (Blender's): the package is imported and
    everything else reads (a binary_compressed PCD too: its LZF is ours), and each of their
    formats is refused naming the package to install."""
    files = [write_las(tmp_path / "scan.laz"), write_e57(tmp_path / "scan.e57", [(POINTS, None, [1, 0, 0, 0],
                                                                                     [0, 0, 0], None)]),
             write_pcd(tmp_path / "scan.pcd", "binary_compressed"), write_pcd(tmp_path / "fine.pcd", "binary")]
    script = ("import sys\n"
              "for name in ('laspy', 'lazrs', 'pye57'):\n    sys.modules[name] = None  # as where no wheel exists\n"
              "from dataset_tools.formats.scans import read_scan_file, PointCloudError\n"
              "for path in sys.argv[1:]:\n"
              "    try:\n        print(len(read_scan_file(path).points))\n"
              "    except PointCloudError as error:\n        print(error)\n")
    result = subprocess.run([sys.executable, "-c", script, *map(str, files)], capture_output=True, text=True,
                            cwd=ROOT, check=True)
    laz, e57, compressed, fine = result.stdout.splitlines()
    assert laz.endswith("scan.laz: reading .laz needs the laspy and lazrs packages; install them with pip install "
                        "laspy==2.7.0 lazrs==0.8.2 (pinned in requirements.txt)")
    assert e57.endswith("scan.e57: reading .e57 needs the pye57 package, which has no wheel for this platform in "
                        "the extension; in a toolkit Python, install it with pip install pye57==0.4.19 "
                        "(pinned in requirements.txt)")
    assert compressed == fine == str(len(POINTS))


REAL = ROOT / "tests" / "data" / "real_scans"


@pytest.mark.parametrize("name, count, colours", [
    ("room_scan1.pcd", 112_586, False), ("room_scan2.pcd", 112_624, False), ("office1.pcd", 254_456, True),
    ("pumpAVisualReferenceImage.e57", 155_201, True)])
def test_real_scans_read_with_their_counts_and_colours(name, count, colours):
    """PCL's binary_compressed scans (office1: an organized 640 x 480 Kinect frame whose 52,744
    cells without a return are NaN) and a terrestrial laser scanner's E57, as their READMEs say."""
    scan = read_scan_file(REAL / name)
    assert scan.points.shape == (count, 3) and np.isfinite(scan.points).all() and scan.classes is None
    assert (scan.colors is not None) == colours and (not colours or scan.colors.std() > 10)


def test_real_room_scans_have_their_floor_and_ceiling_where_the_readme_puts_them():
    for name in ("room_scan1.pcd", "room_scan2.pcd"):
        heights = read_scan_file(REAL / name).points[:, 2]
        floor, ceiling = np.percentile(heights, [1, 99])
        assert -1.4 < floor < -1.2 and 1.6 < ceiling < 1.8, (name, floor, ceiling)


def test_lzf_back_references_long_and_overlapping_decompress_as_liblzf_defines():
    # a literal run of 3; a back reference of 2 + 2 bytes from 3 back (running on into what it writes);
    # the longest one, 7 + 255 + 2 bytes (c >> 5 == 7: plus the next byte), from 1 back
    stream = bytes([2]) + b"abc" + bytes([2 << 5, 2]) + bytes([7 << 5, 255, 0])
    assert lzf.decompress(Path("x.pcd"), stream, 3 + 4 + 264) == b"abc" + b"abca" + b"a" * 264
    for raw in (b"", bytes(10_000), bytes(range(256)) * 40, np.random.default_rng(0).bytes(5_000),
                b"xyz" * 3_000 + np.random.default_rng(1).bytes(700)):
        assert lzf.decompress(Path("x.pcd"), lzf_compress(raw), len(raw)) == raw


@pytest.mark.parametrize("stream, size, message", [
    (bytes([4]) + b"abc", 5, r"byte 0 of its LZF data starts a literal run of 5 bytes, past the data"),
    (bytes([2]) + b"abc", 2, r"byte 0 of its LZF data starts a literal run of 3 bytes, past the data or the 2 bytes"),
    (bytes([0]) + b"a" + bytes([1 << 5, 5]), 4, r"byte 2 of its LZF data starts a back reference of 3 bytes to output "
                                                r"byte -5"),
    (bytes([0]) + b"a" + bytes([7 << 5]), 300, r"its LZF data ends inside a back reference; the file is truncated"),
    (bytes([1]) + b"ab", 5, r"its LZF data decompresses to 2 bytes where the header promises 5; the file is truncated"),
])
def test_malformed_lzf_is_refused_naming_the_file_and_byte(stream, size, message):
    with pytest.raises(PointCloudError, match=r"^x.pcd: " + message):
        lzf.decompress(Path("x.pcd"), stream, size)


def test_las_and_laz_headers_that_promise_more_points_than_the_file_holds_are_refused(tmp_path):
    """Before laspy allocates what the header promises (a corrupt count asks for gigabytes)."""
    for suffix, message in ((".las", r"its header promises 4000000000 points of 34 bytes, more than its 204 bytes"),
                            (".laz", r"its LAZ chunks hold 50000 points in \d+ bytes where its header promises "
                                     r"4000000000 points")):
        data = bytearray(write_las(tmp_path / f"scan{suffix}").read_bytes())
        struct.pack_into("<I", data, 107, 4_000_000_000)
        (tmp_path / f"over{suffix}").write_bytes(data)
        with pytest.raises(PointCloudError, match=rf"^{tmp_path}/over{suffix}: {message}"):
            read_scan_file(tmp_path / f"over{suffix}")
    data = bytearray((tmp_path / "scan.laz").read_bytes())
    offset = struct.unpack_from("<I", data, 96)[0]
    struct.pack_into("<q", data, offset, len(data) + 100)  # the chunk table past the end
    (tmp_path / "table.laz").write_bytes(data)
    with pytest.raises(PointCloudError, match=r"table.laz: its LAZ chunk table \(at byte \d+: .*does not fit the file"):
        read_scan_file(tmp_path / "table.laz")
    data = (tmp_path / "scan.laz").read_bytes().replace(b"laszip encoded", b"laszip_encoded")
    (tmp_path / "novlr.laz").write_bytes(data)
    with pytest.raises(PointCloudError, match=r"novlr.laz: LAZ-compressed points \(point format 131\) without the "
                                              r"laszip VLR"):
        read_scan_file(tmp_path / "novlr.laz")

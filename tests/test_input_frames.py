"""The completion network's frames beside the box: "floor", channels that know the floor and the scan's own
voxels, never its box; and "none", no channels beside the scan's two."""

import subprocess
import sys

import numpy as np
from scipy import ndimage

from ml.completion.inputs import footprint_channels, model_inputs

FLOOR, OPEN_TOP, REACH = 1, 8, 3.0


def room(shape=(12, 10, 10), ceiling=7, l_shaped=False):
    """Occupied voxels of a room with its floor at layer FLOOR: floor, ceiling, the four walls and
    a wardrobe against one of them; with `l_shaped`, the corner x >= 8, y >= 6 is outside."""
    occupied = np.zeros(shape, bool)
    inside = np.ones(shape[:2], bool)
    if l_shaped:
        inside[8:, 6:] = False
    edge = inside & ~ndimage.binary_erosion(inside, border_value=0)
    occupied[..., FLOOR] = occupied[..., ceiling] = inside
    occupied[edge, FLOOR:ceiling + 1] = True
    occupied[3:5, 1:3, FLOOR:5] = True  # the wardrobe
    return occupied


def test_the_footprint_of_an_l_shaped_room_is_the_l_not_its_box():
    occupied = room(l_shaped=True)
    near_floor, height, inside, above, below, near, larger, smaller = footprint_channels(occupied, FLOOR, OPEN_TOP,
                                                                                           REACH)
    box = model_inputs([np.zeros((2, *occupied.shape))], occupied, REACH)[0]
    corner = (10, 8, 3)  # in the room's bounding box, outside the room
    assert np.isclose(inside[corner], 1 / (REACH + 1)) and box[4][corner] > 1 / (REACH + 1) + 0.1
    assert near[corner] < 1  # no scanned column there
    assert np.isclose(inside[4, 4, 3], 1.0) and np.isclose(inside[0, 4, 3], 1 / (REACH + 1))  # middle, wall
    # at (5, 8), halfway up: the x line runs through the L's narrow part, 8 voxels long, the y line
    # through the whole room, 10 long; each has its two walls scanned. The box's x line is 12 long.
    assert np.isclose(larger[5, 8, 3], 2 / 8) and np.isclose(smaller[5, 8, 3], 2 / 10)
    assert np.isclose(box[8][5, 8, 3], 2 / 10) and np.isclose(box[9][5, 8, 3], 2 / 12)


def test_a_scan_that_stops_below_the_ceiling_keeps_the_heights_it_has():
    whole = room()
    cut = whole.copy()
    cut[..., 5:] = False  # a handheld scan that stopped at layer 4
    channels = [np.zeros((2, *whole.shape))]
    floor_whole, floor_cut = (model_inputs(channels, o, REACH, frame="floor", voxel_size=2.6 / OPEN_TOP)[0]
                              for o in (whole, cut))
    box_whole, box_cut = (model_inputs(channels, o, REACH)[0] for o in (whole, cut))
    assert np.array_equal(floor_whole[2:4], floor_cut[2:4])  # above the floor and the height, from the floor alone
    assert np.array_equal(floor_whole[6][..., :5], floor_cut[6][..., :5])  # the share below, up to the cut
    assert not np.array_equal(box_whole[3], box_cut[3])  # the box's top comes down to the cut
    assert np.allclose(floor_whole[3][..., FLOOR + OPEN_TOP:], 1.0)
    assert np.isclose(floor_whole[3][0, 0, FLOOR], 1 / (OPEN_TOP + 1))


def test_quarter_turns_and_flips_keep_the_floor_channels():
    occupied = room(l_shaped=True)
    channels = footprint_channels(occupied, FLOOR, OPEN_TOP, REACH)
    turned = footprint_channels(np.rot90(occupied, 1, axes=(0, 1)), FLOOR, OPEN_TOP, REACH)
    assert np.allclose(turned, np.rot90(channels, 1, axes=(1, 2)))
    flipped = footprint_channels(occupied[::-1], FLOOR, OPEN_TOP, REACH)
    assert np.allclose(flipped, channels[:, ::-1])


def test_every_level_puts_the_floor_at_the_grids_margin():
    """Records and the real-scan front end put the floor 1.5 finest voxels above the grids' origin:
    layer 1 of the finest level, layer 0 of the coarser ones."""
    occupied = np.zeros((16, 16, 16), bool)
    levels = model_inputs([np.zeros((2, 4, 4, 4)), np.zeros((2, 8, 8, 8)), np.zeros((2, 16, 16, 16))], occupied,
                          REACH, frame="floor", voxel_size=0.05)
    for inputs, floor in zip(levels, (0, 0, 1)):
        assert np.allclose(inputs[2][0, 0, :floor + 1], 1 / (REACH + 1))
        assert np.isclose(inputs[2][0, 0, floor + 1], 2 / (REACH + 1))


def test_the_none_frame_keeps_the_scans_two_channels_and_zeroes_the_rest():
    occupied = np.zeros((16, 16, 16), bool)
    occupied[2:14, 2:14, 1] = True
    scans = [np.random.default_rng(level).random((2, n, n, n)).astype(np.float32) for level, n in enumerate((4, 8, 16))]
    for inputs, scan in zip(model_inputs(scans, occupied, REACH, frame="none"), scans):
        assert inputs.shape == (10, *scan.shape[1:]) and inputs.dtype == np.float32
        assert np.array_equal(inputs[:2], scan) and not inputs[2:].any()
    boxed = model_inputs(scans, occupied, REACH)  # the box frame's eight are not zero here
    assert all(level[2:].any() for level in boxed)


def test_the_voxel_cnn_without_a_frame_is_its_density_only_input(tmp_path):
    done = subprocess.run([sys.executable, "-m", "ml", "train", "--model", "voxelcnn", "--data", str(tmp_path),
                           "--frame", "none", "--out", str(tmp_path / "run")], capture_output=True, text=True)
    assert done.returncode != 0 and "the voxel CNN without a frame is --density-only" in done.stderr
    assert "Traceback" not in done.stderr and not (tmp_path / "run").exists()

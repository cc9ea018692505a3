"""What the TraX client offers per frame (hsuav.trax.frames): the stretch's rounding, and the
cube file a tracker may map once per sequence."""

from __future__ import annotations

import numpy as np
import pytest

from hsuav.frame import Frame
from hsuav.trax.frames import FrameFiles, FrameFilesError, NpyMaps, Stretch, load_frame


def test_colour_stretch_rounds_half_to_even_and_saturates():
    st = Stretch(lo=np.zeros(3, np.float32), hi=np.full(3, 255, np.float32))  # k = 1
    vals = np.array([0.5, 1.5, 2.5, 127.49, 127.51, 254.5, 255.5, -3.0, 300.0], np.float32)
    cube = np.zeros((1, len(vals), 5), np.float32)  # bands 1, p/2, p of p = 5: 0, 1, 4
    cube[0, :, 0], cube[0, :, 1], cube[0, :, 4] = vals, vals + 1, vals + 2
    bgr = st.bgr_of_cube(cube)[0]
    want = [0, 2, 2, 127, 128, 254, 255, 0, 255]  # np.rint: ties to even
    assert bgr[:, 0].tolist() == want  # B = band 1
    assert bgr[:, 1].tolist() == [2, 2, 4, 128, 129, 255, 255, 0, 255]  # G = band p/2
    assert bgr[:, 2].tolist() == [2, 4, 4, 129, 130, 255, 255, 0, 255]  # R = band p


def test_cube_file_is_rewritten_in_place_so_one_map_sees_every_frame(tmp_path):
    rng = np.random.default_rng(1)
    wl = np.linspace(688, 953, 25)
    frames = [
        Frame(cube=rng.uniform(0, 4000, (6, 7, 25)).astype(np.float32), wavelengths_nm=wl, index=t)
        for t in range(3)
    ]
    files = FrameFiles(tmp_path, ["color"], cube=True)
    images, props = files.write(frames[0])
    cube_map = np.load(props["hsuav.cube"], mmap_mode="r")  # what a tracker does once
    for f in frames[1:]:
        images, again = files.write(f)
        assert again["hsuav.cube"] == props["hsuav.cube"] and again["hsuav.frame"] == str(f.index)
        np.testing.assert_array_equal(cube_map, f.cube)
        np.testing.assert_array_equal(np.load(again["hsuav.pan"]), f.band_mean)  # no pan: mean
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "color-00000002.bmp",
        "cube.npy",
        "pan.npy",
    ]


def test_server_maps_the_cube_once_and_hands_the_tracker_its_own_copy(tmp_path):
    """hsuav trax-server's side (NpyMaps): one map per file for the sequence, every frame
    exact, each a fresh writable array the next frame does not change; a file replaced by
    another of another shape is mapped again."""
    rng = np.random.default_rng(2)
    wl = np.linspace(688, 953, 25)

    def frame(t, shape=(6, 7, 25)):
        cube = rng.uniform(0, 4000, shape).astype(np.float32)
        return Frame(cube=cube, wavelengths_nm=wl, pan=cube.mean(axis=2), index=t)

    files, maps = FrameFiles(tmp_path / "a", [], cube=True), NpyMaps()
    (tmp_path / "a").mkdir()
    info = {"wavelengths_nm": list(wl)}
    sent, got = [frame(t) for t in range(3)], []
    for f in sent:
        _, props = files.write(f)
        got.append(load_frame(None, props, info, f.index, maps))
    assert len(maps._maps) == 2  # cube and pan, mapped once each
    for f, g in zip(sent, got, strict=True):  # earlier frames kept their values
        np.testing.assert_array_equal(g.cube, f.cube)
        np.testing.assert_array_equal(g.pan, f.pan)
        assert g.cube.flags.writeable and g.cube.dtype == np.float32
    bigger = frame(3, (8, 9, 25))
    files.write(bigger)  # another shape: the client writes a new file under the same path
    g = load_frame(None, props, info, 3, maps)
    np.testing.assert_array_equal(g.cube, bigger.cube)
    (tmp_path / "a" / "cube.npy").unlink()
    with pytest.raises(FrameFilesError, match="cube.npy: missing"):
        load_frame(None, props, info, 4, maps)

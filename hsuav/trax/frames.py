"""How an hsuav frame is offered to an external tracker over TraX, and read back by a server.

TraX carries at most three image channels per frame (``color``, ``depth``, ``ir``), each a file
path here (``trax.Image.PATH``), so the views go as files in a per-sequence work folder:

- ``color``: the pseudo-colour view (bands p, p/2, 1 as R, G, B; Sun et al. 2024) as an 8-bit
  RGB image, what any RGB tracker expects;
- ``ir``: the pan frame as an 8-bit grey image (on the pan grid, ``hsuav.pan_scale`` times the
  cube grid);
- the cube itself as a ``.npy`` file (H, W, B) float32 in DN, ascending wavelength: exactly the
  array hsuav's own trackers get (:attr:`hsuav.frame.Frame.cube`), and the pan frame beside it
  (Hp, Wp) float32 DN. Their paths go in the frame properties ``hsuav.cube`` / ``hsuav.pan``;
  both paths stay the same for a whole sequence (the files are rewritten in place for each
  frame, after the tracker has answered the previous one), so a tracker maps them once and
  reads every frame from its map; the initialisation also sends ``hsuav.wavelengths`` (nm,
  comma-separated), ``hsuav.pan_scale`` and ``hsuav.bands``.

Why ``.npy``: it is exact (the float32 DN our trackers use, no quantisation or pedestal to undo),
a fixed header plus the raw array, so memory-mappable: in the work folder under /dev/shm the
file is shared memory, filled by one copy per frame and read by the tracker through its map,
with no codec and nothing through the pipe (benchmarks/bench_trax.py has the figures and the
alternatives: np.load per frame, multiprocessing.shared_memory, TraX memory images).
``numpy.load(path, mmap_mode="r")`` reads it in Python, and small readers exist for C/C++
(cnpy) and MATLAB (npy-matlab). A 16-bit multi-page TIFF would need a scale and offset to carry
DN, a TIFF library in the tracker, and 25 page encodes per frame.

The images are BMP by default (``images = bmp``; ``png`` on request): uncompressed, so a frame
costs about 0.1 ms to write where a PNG costs milliseconds, and every image reader (OpenCV,
PIL, MATLAB) reads it. Both are stretched with one linear scale per sequence (the 1st and
99th percentiles of the initialisation frame), so brightness changes between frames stay visible
to the tracker.

A VOT sequence exported by hsuav (:mod:`hsuav.interop`) keeps the same files side by side::

    <seq>/color/00000001.png   <seq>/cube/00000001.npy   <seq>/pan/00000001.npy   <seq>/hsuav.json

so :func:`load_frame` finds the cube of a colour image the VOT toolkit sends without any
hsuav property.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from hsuav.errors import InputError
from hsuav.frame import Frame
from hsuav.views import pseudo_colour_bands

PNG_FAST = [cv2.IMWRITE_PNG_COMPRESSION, 1]  # speed over size: files live for one frame
SEQUENCE_INFO = "hsuav.json"


class FrameFilesError(InputError):
    """A frame the server cannot read back (missing cube file, wrong shape); names the file."""


@dataclass
class Stretch:
    """Linear 8-bit stretch: out = clip((x - lo) * 255 / (hi - lo)), per channel."""

    lo: np.ndarray
    hi: np.ndarray

    @classmethod
    def of(cls, img: np.ndarray, lo_pct: float = 1.0, hi_pct: float = 99.0) -> Stretch:
        x = img.reshape(-1, img.shape[2] if img.ndim == 3 else 1)
        lo, hi = np.percentile(x, [lo_pct, hi_pct], axis=0)
        return cls(lo.astype(np.float32), np.maximum(hi, lo + 1e-6).astype(np.float32))

    @staticmethod
    def _channel(x: np.ndarray, lo: float, hi: float) -> np.ndarray:
        k = 255.0 / float(hi - lo)
        # below lo -> 0 (convertScaleAbs takes |.|, so clip first), above hi saturates at 255
        return cv2.convertScaleAbs(np.maximum(x, lo), alpha=k, beta=-float(lo) * k)

    def grey(self, img: np.ndarray) -> np.ndarray:
        """(H, W) -> (H, W) uint8 with the first channel's scale."""
        return self._channel(img, self.lo[0], self.hi[0])

    def bgr_of_cube(self, cube: np.ndarray) -> np.ndarray:
        """The pseudo-colour view of `cube`, stretched, as OpenCV's BGR uint8 (H, W, 3).

        This stretch's channels are the view's R, G, B = bands p, p/2, 1; each pixel is
        rint((x - lo) * 255 / (hi - lo)) clipped to [0, 255], in float32. One compiled pass
        over the cube reading the three bands of each pixel (no float pseudo-colour image or
        band copies in between): 1.6-2x faster than three OpenCV passes over band views
        (benchmarks/bench_trax.py), which every TraX tracker pays once per frame.
        """
        from hsuav.trackers.jit import compiled

        b1, bm, bp = pseudo_colour_bands(cube.shape[2])
        bgr = np.empty(cube.shape[:2] + (3,), np.uint8)
        lo = np.ascontiguousarray(self.lo[::-1], dtype=np.float32)  # B, G, R order
        k = (np.float32(255.0) / (self.hi[::-1] - self.lo[::-1])).astype(np.float32)
        compiled(_bgr_kernel)(np.asarray(cube, dtype=np.float32), b1, bm, bp, lo, k, bgr)
        return bgr


# float32 x + 1.5 * 2**23 - 1.5 * 2**23 is x rounded to the nearest integer, ties to even (IEEE
# 754 default rounding; |x| < 2**22), i.e. np.rint, without a libm call per value
_ROUND = np.float32(1.5 * 2**23)


def _bgr_kernel(cube, b_blue, b_green, b_red, lo, k, bgr):  # pragma: no cover - numba
    zero, top = np.float32(0.0), np.float32(255.0)
    for y in range(cube.shape[0]):
        for x in range(cube.shape[1]):
            vb = min(max((cube[y, x, b_blue] - lo[0]) * k[0], zero), top)
            vg = min(max((cube[y, x, b_green] - lo[1]) * k[1], zero), top)
            vr = min(max((cube[y, x, b_red] - lo[2]) * k[2], zero), top)
            bgr[y, x, 0] = np.uint8((vb + _ROUND) - _ROUND)
            bgr[y, x, 1] = np.uint8((vg + _ROUND) - _ROUND)
            bgr[y, x, 2] = np.uint8((vr + _ROUND) - _ROUND)


def write_png(path: Path, img: np.ndarray) -> None:
    """An 8-bit image file; PNG (fast compression) or, by the suffix, any format OpenCV writes."""
    if not cv2.imwrite(str(path), img, PNG_FAST if path.suffix == ".png" else []):
        raise OSError(f"{path}: could not write {path.suffix[1:].upper()}")


def write_npy(path: Path, arr: np.ndarray) -> None:
    """Raw .npy (no pickle); written under a temporary name first so a reader never sees half."""
    tmp = path.with_name(path.name + ".part")
    with open(tmp, "wb") as fh:
        np.lib.format.write_array(fh, np.ascontiguousarray(arr), allow_pickle=False)
    tmp.replace(path)


class FrameFiles:
    """Writes the files of one frame into `workdir` for the TraX client; see module docstring.

    channels: the TraX channels the tracker asked for in its hello; cube: also write the cube
    and pan ``.npy`` files. The files of the previous frame are removed when the next is written,
    so the work folder holds one frame whatever the sequence length.
    """

    def __init__(self, workdir: Path, channels: list[str], cube: bool, images: str = "bmp") -> None:
        self.workdir = Path(workdir)
        self.ext = images
        self.channels = list(channels)
        self.cube = cube
        self._colour: Stretch | None = None
        self._pan: Stretch | None = None
        self._previous: list[Path] = []
        self._maps: dict[str, np.memmap] = {}

    def write(self, frame: Frame) -> tuple[dict[str, Path], dict[str, str]]:
        """{channel: image path}, {property: value} for frame `frame`."""
        for p in self._previous:
            p.unlink(missing_ok=True)
        t = frame.index
        images: dict[str, Path] = {}
        props: dict[str, str] = {"hsuav.frame": str(t)}
        if "color" in self.channels:
            if self._colour is None:
                self._colour = Stretch.of(frame.pseudo_colour)
            images["color"] = self.workdir / f"color-{t:08d}.{self.ext}"
            write_png(images["color"], self._colour.bgr_of_cube(frame.cube))
        pan = frame.pan if frame.pan is not None else frame.band_mean
        if "ir" in self.channels or "depth" in self.channels:
            if self._pan is None:
                self._pan = Stretch.of(pan[..., None])
            img = self._pan.grey(pan)
            for ch in ("ir", "depth"):
                if ch in self.channels:
                    images[ch] = self.workdir / f"{ch}-{t:08d}.{self.ext}"
                    write_png(images[ch], img)
        if self.cube:
            props["hsuav.cube"] = str(self._in_place("cube", frame.cube))
            props["hsuav.pan"] = str(self._in_place("pan", pan))
        self._previous = list(images.values())
        return images, props

    def _in_place(self, name: str, arr: np.ndarray) -> Path:
        """Overwrite this sequence's one ``<name>.npy`` file with `arr` (float32).

        One file per sequence, rewritten in place through a memory map: TraX is synchronous (the
        tracker has answered before the next frame is written), so a tracker may map the file
        once and read every frame from the same map. Reusing the pages costs one copy, where a
        new 9 MB file per frame costs page allocation here and page faults in the tracker."""
        path = self.workdir / f"{name}.npy"
        mm = self._maps.get(name)
        if mm is None or mm.shape != arr.shape:
            mm = np.lib.format.open_memmap(path, mode="w+", dtype=np.float32, shape=arr.shape)
            self._maps[name] = mm
        np.copyto(mm, arr, casting="same_kind")
        return path


def init_properties(frame: Frame) -> dict[str, str]:
    """Properties sent with the initialisation: band wavelengths, pan grid scale."""
    return {
        "hsuav.wavelengths": ",".join(f"{w:.6g}" for w in frame.wavelengths_nm),
        "hsuav.bands": str(frame.cube.shape[2]),
        "hsuav.pan_scale": str(frame.pan_scale),
    }


def _load_npy(path: Path, ndim: int, mmap_mode: str | None = None) -> np.ndarray:
    """The ``.npy`` file at `path`, a `ndim`-D numeric array: read whole, or mapped (`mmap_mode`
    "r": as stored, no copy)."""
    if not path.is_file():
        raise FrameFilesError(f"{path}: missing")
    try:
        arr = np.load(path, mmap_mode=mmap_mode, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise FrameFilesError(f"{path}: not a readable .npy file ({exc})") from exc
    if arr.ndim != ndim or not np.issubdtype(arr.dtype, np.number):
        raise FrameFilesError(f"{path}: expected a {ndim}-D numeric array, got {arr.shape}")
    return arr if mmap_mode else arr.astype(np.float32, copy=False)


class NpyMaps:
    """A server's maps of the cube and pan files the client rewrites in place (FrameFiles): each
    path is mapped once per sequence, as docs/interop.md tells trackers to do, and every frame
    is copied out of the map into a fresh float32 array that the tracker owns (it may keep or
    modify it; the next frame overwrites the map). A file replaced or resized (its inode or size
    changed) is mapped again, so a map never reaches past the end of its file.

    A copy out of a kept map costs 1.3-1.7 ms per 409x217x25 cube in /dev/shm, ``np.load`` of
    the whole file every frame 2.2-2.8 ms (benchmarks/bench_trax.py, "server reads")."""

    def __init__(self) -> None:
        self._maps: dict[Path, tuple[tuple[int, int, int], np.ndarray]] = {}

    def read(self, path: Path, ndim: int) -> np.ndarray:
        try:
            st = path.stat()
        except OSError:
            raise FrameFilesError(f"{path}: missing") from None
        key = (st.st_dev, st.st_ino, st.st_size)
        got = self._maps.get(path)
        if got is None or got[0] != key:
            got = self._maps[path] = (key, _load_npy(path, ndim, mmap_mode="r"))
        return np.array(got[1], dtype=np.float32)


def load_frame(
    colour_path: str | None,
    props: dict[str, str],
    info: dict,
    index: int,
    maps: NpyMaps | None = None,
) -> Frame:
    """The Frame a server hands to an hsuav tracker.

    The cube comes from the ``hsuav.cube`` property when the client sent one (hsuav's client;
    read through `maps` when given: one map per sequence), else from the file beside the colour
    image (``<seq>/cube/<name>.npy`` of ``<seq>/color/<name>.png``, an hsuav VOT export: a file
    per frame, read whole). `info` holds the sequence's wavelengths and pan scale (from the
    initialisation properties, or ``<seq>/hsuav.json``).
    """
    cube_p, pan_p = props.get("hsuav.cube"), props.get("hsuav.pan")
    read = _load_npy
    if cube_p is not None and maps is not None:
        read = maps.read
    if cube_p is None:
        if colour_path is None:
            raise FrameFilesError("the client sent neither a colour image nor an hsuav.cube path")
        c = Path(colour_path)
        cube_p = str(c.parent.parent / "cube" / f"{c.stem}.npy")
        if not Path(cube_p).is_file():
            raise FrameFilesError(
                f"{cube_p}: no cube beside the colour frame {c} (the client sent no hsuav.cube; "
                "sequences from `hsuav export vot` carry one)"
            )
        sibling_pan = c.parent.parent / "pan" / f"{c.stem}.npy"
        pan_p = str(sibling_pan) if sibling_pan.is_file() else None
    cube = read(Path(cube_p), 3)
    wl = np.asarray(info.get("wavelengths_nm") or np.arange(cube.shape[2]), dtype=np.float64)
    if len(wl) != cube.shape[2]:
        raise FrameFilesError(f"{cube_p}: {cube.shape[2]} bands, the sequence has {len(wl)}")
    pan = read(Path(pan_p), 2) if pan_p else None
    return Frame(
        cube=cube, wavelengths_nm=wl, pan=pan, pan_scale=int(info.get("pan_scale", 1)), index=index
    )


def sequence_info(colour_path: str | None, props: dict[str, str]) -> dict:
    """Wavelengths and pan scale: initialisation properties first, else ``<seq>/hsuav.json``."""
    if "hsuav.wavelengths" in props:
        return {
            "wavelengths_nm": [float(v) for v in props["hsuav.wavelengths"].split(",")],
            "pan_scale": int(props.get("hsuav.pan_scale", "1")),
        }
    if colour_path is not None:
        p = Path(colour_path).parent.parent / SEQUENCE_INFO
        if p.is_file():
            try:
                return json.loads(p.read_text())
            except json.JSONDecodeError as exc:
                raise FrameFilesError(f"{p}: not valid JSON ({exc})") from exc
    return {}

"""Benchmark the TraX round trip per frame at 409x217x25 (not a test). Goal: <= 5 ms.

hsuav's TraX client (hsuav.trax.client.ExternalTracker) talks to a minimal external tracker
written against vot-trax (this file run with --serve) that reads what it is offered (the colour
image decoded, one band of the cube and one row of the pan frame touched) and answers the
initial box, so the figures are the protocol's overhead, not tracking. Per frame, timed in the
client: writing the frame's files (hsuav.trax.frames: pseudo-colour BMP, and in the cube cases
the cube and pan .npy files), the TraX message both ways, and the tracker reading them.

Round-trip cases:
- "colour": the colour image only (what an RGB tracker asks for): the in-run peer;
- "cube, mapped once": colour image plus the 25-band cube and the pan frame as .npy, the
  tracker mapping each .npy once per sequence (the paths stay the same and the files are
  rewritten in place, hsuav.trax.frames) - the goal's figure;
- "cube, np.load per frame": the same, the tracker calling np.load(mmap_mode="r") on every
  frame (a fresh map, so every page it touches faults again);
- "colour as a TraX memory image": the colour view inside the message (vot-trax MemoryImage,
  sent as text), no file; the cube cannot go this way (TraX memory images are gray8, gray16 or
  rgb, one per channel, at most three channels).

Per case: the median and 90th percentile of the wall time per frame, and for the hsuav client
cases the CPU time per frame of client and tracker together (the round trip's work, which a
loaded machine does not stretch as it stretches the wall time). Then where the time goes: each
piece alone, in this process, on the same frames.

    python benchmarks/bench_trax.py [--frames 200]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

H, W, B, PAN = 217, 409, 25, 2


def serve() -> None:
    """The minimal external tracker: reads the offered files, answers the initial box."""
    import cv2
    from trax import TraxStatus
    from trax.image import Image
    from trax.region import Rectangle, Region
    from trax.server import Server

    meta = {"hsuav.cube": "npy"} if os.environ.get("WANT_CUBE") == "1" else {}
    once = os.environ.get("READ") == "once"
    kind = Image.MEMORY if os.environ.get("IMAGE") == "memory" else Image.PATH
    server = Server([Region.RECTANGLE], [kind], ["color"], metadata=meta)
    box, maps = None, {}
    while True:
        req = server.wait()
        if req.type == TraxStatus.QUIT:
            break
        props = req.properties.dict()
        colour = req.image["color"]
        if kind == Image.MEMORY:
            colour.array()
        else:
            cv2.imread(colour.path(), cv2.IMREAD_COLOR)
        if "hsuav.cube" in props:
            for key in ("hsuav.cube", "hsuav.pan"):
                if not once or props[key] not in maps:
                    maps[props[key]] = np.load(props[key], mmap_mode="r")
            maps[props["hsuav.cube"]][..., 0].sum()  # band 0: touches every page of the cube
            maps[props["hsuav.pan"]][0].sum()
        if req.type == TraxStatus.INITIALIZE:
            box = req.objects[0][0].bounds()
        server.status([(Rectangle.create(*box), {})])
    server.quit()


def frames(n: int):
    from hsuav.frame import Frame
    from hsuav.testing.scenes import smooth_texture

    # textured like a real scene (blurred noise and blobs), not white noise: image encoders and
    # the stretch see realistic content
    rng = np.random.default_rng(0)
    tex = smooth_texture(H, W, rng).astype(np.float32)
    base = (200 + 2800 * tex)[..., None] * np.linspace(0.8, 1.2, B, dtype=np.float32)
    pan = np.kron(base.mean(axis=2), np.ones((PAN, PAN), np.float32))
    wl = np.linspace(688, 953, B)
    for t in range(n):
        # a new array per frame, made just before it is offered: in cache as a frame freshly
        # read from the dataset would be
        yield Frame(
            cube=np.roll(base, t, axis=1), wavelengths_nm=wl, pan=pan, pan_scale=PAN, index=t
        )


def _serve_command(env: dict[str, str]) -> tuple[str, str]:
    return f"{sys.executable} {Path(__file__).resolve()} --serve", json.dumps(env)


def _cpu_s(pid: int) -> float:
    """CPU seconds (user + system) process `pid` has used so far (Linux /proc; else NaN)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return float("nan")
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def round_trip(n: int, want_cube: bool, read: str = "once") -> tuple[np.ndarray, float]:
    """Per-frame wall ms, and CPU ms per frame of client and tracker together (the machine's
    load stretches the first; the second is what the round trip costs in work)."""
    from hsuav.boxes import Box
    from hsuav.trax.client import ExternalTracker
    from hsuav.trax.config import ExternalSpec

    command, env = _serve_command({"WANT_CUBE": str(int(want_cube)), "READ": read})
    trk = ExternalTracker(ExternalSpec(protocol="trax", command=command, env=env, timeout=60))
    trk.name = "echo"
    times, client_cpu = [], 0.0
    try:
        it = frames(n + 1)
        trk.init(next(it), Box(100, 80, 30, 20))
        tracker_cpu = -_cpu_s(trk._proc.proc.pid)
        for f in it:
            cpu, start = time.process_time(), time.perf_counter()
            trk.update(f)
            times.append(time.perf_counter() - start)
            client_cpu += time.process_time() - cpu
        tracker_cpu += _cpu_s(trk._proc.proc.pid)
    finally:
        trk.close()
    return np.array(times) * 1e3, (client_cpu + tracker_cpu) / n * 1e3


def memory_round_trip(n: int) -> np.ndarray:
    """The colour view as a TraX memory image (vot-trax's Client directly; hsuav sends paths)."""
    from trax.client import Client
    from trax.image import MemoryImage
    from trax.region import Rectangle

    from hsuav.trax.frames import Stretch

    command, env = _serve_command({"IMAGE": "memory"})
    proc = subprocess.Popen(
        command.split(),
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        env={**os.environ, **json.loads(env)},
        bufsize=0,
    )
    client = Client(stream=(proc.stdin.fileno(), proc.stdout.fileno()), log=lambda _: None)
    times = []
    it = frames(n + 1)
    first = next(it)
    st = Stretch.of(first.pseudo_colour)
    rgb = {"color": MemoryImage.create(st.bgr_of_cube(first.cube)[..., ::-1])}
    client.initialize(rgb, [(Rectangle.create(100, 80, 30, 20), {})], {})
    for f in it:
        start = time.perf_counter()
        client.frame({"color": MemoryImage.create(st.bgr_of_cube(f.cube)[..., ::-1])}, {}, [])
        times.append(time.perf_counter() - start)
    client.quit()
    proc.wait(timeout=10)
    return np.array(times) * 1e3


def files_only(n: int) -> np.ndarray:
    """Peer: the same cube/pan .npy files written (as the client does) and read back (as the
    tracker does, mapped once), with no TraX and no image."""
    from hsuav.trax.client import _work_root
    from hsuav.trax.frames import FrameFiles

    d = Path(tempfile.mkdtemp(dir=_work_root()))
    files = FrameFiles(d, [], cube=True)
    times, maps = [], {}
    for f in frames(n):
        start = time.perf_counter()
        _, props = files.write(f)
        for key in ("hsuav.cube", "hsuav.pan"):
            path = props[key]
            maps.setdefault(path, np.load(path, mmap_mode="r"))
        maps[props["hsuav.cube"]][..., 0].sum()
        maps[props["hsuav.pan"]][0].sum()
        times.append(time.perf_counter() - start)
    shutil.rmtree(d)
    return np.array(times) * 1e3


def _bgr_opencv(st, cube: np.ndarray) -> np.ndarray:
    """The pseudo-colour BGR as the client made it before (one cv2.convertScaleAbs per band
    view): the reference for Stretch.bgr_of_cube's one compiled pass."""
    import cv2

    from hsuav.views import pseudo_colour_bands

    bands = pseudo_colour_bands(cube.shape[2])
    return cv2.merge(
        [st._channel(cube[..., b], st.lo[2 - c], st.hi[2 - c]) for c, b in enumerate(bands)]
    )


def pieces(n: int) -> list[tuple[str, np.ndarray, float]]:
    """Each piece of a round trip alone: wall ms per frame and the median CPU ms, on fresh
    frames as in the round trips."""
    from multiprocessing import shared_memory

    import cv2

    from hsuav.trax.client import _work_root
    from hsuav.trax.frames import NpyMaps, Stretch, init_properties, load_frame, write_png

    d = Path(tempfile.mkdtemp(dir=_work_root()))
    first = next(frames(1))
    st = Stretch.of(first.pseudo_colour)
    bgr = st.bgr_of_cube(first.cube)
    cube_p, pan_p = d / "cube.npy", d / "pan.npy"
    mm = np.lib.format.open_memmap(cube_p, mode="w+", dtype=np.float32, shape=first.cube.shape)
    pm = np.lib.format.open_memmap(pan_p, mode="w+", dtype=np.float32, shape=first.pan.shape)
    mm[...], pm[...] = first.cube, first.pan
    write_png(d / "c.bmp", bgr)
    shm = shared_memory.SharedMemory(create=True, size=first.cube.nbytes)
    np.ndarray(first.cube.shape, np.float32, buffer=shm.buf)[...] = first.cube
    mapped = np.load(cube_p, mmap_mode="r")
    props = {"hsuav.cube": str(cube_p), "hsuav.pan": str(pan_p)}
    wl = init_properties(first)["hsuav.wavelengths"]
    info = {"wavelengths_nm": [float(v) for v in wl.split(",")]}
    maps = NpyMaps()

    def attach_shm():
        other = shared_memory.SharedMemory(name=shm.name)
        np.ndarray(first.cube.shape, np.float32, buffer=other.buf)[..., 0].sum()
        other.close()

    png = {lvl: [cv2.IMWRITE_PNG_COMPRESSION, lvl] for lvl in (0, 1)}
    cases: list[tuple[str, Callable]] = [
        ("client: pseudo-colour BGR (one pass)", lambda f: st.bgr_of_cube(f.cube)),
        ("client: cube copy alone", lambda f: np.copyto(mm, f.cube)),
        ("client: pseudo-colour BGR, 3 OpenCV passes", lambda f: _bgr_opencv(st, f.cube)),
        ("client: pan copy", lambda f: np.copyto(pm, f.pan)),
        ("client: BMP write", lambda f: write_png(d / "c.bmp", bgr)),
        ("client: PNG write, level 0", lambda f: cv2.imwrite(str(d / "c0.png"), bgr, png[0])),
        ("client: PNG write, level 1", lambda f: cv2.imwrite(str(d / "c1.png"), bgr, png[1])),
        ("tracker: BMP read", lambda f: cv2.imread(str(d / "c.bmp"))),
        ("tracker: PNG read, level 1", lambda f: cv2.imread(str(d / "c1.png"))),
        ("tracker: cube mapped once, band 0", lambda f: mapped[..., 0].sum()),
        (
            "tracker: cube np.load per frame, band 0",
            lambda f: np.load(cube_p, mmap_mode="r")[..., 0].sum(),
        ),
        ("tracker: cube SharedMemory attach, band 0", lambda f: attach_shm()),
        ("tracker: cube np.load, whole read", lambda f: np.load(cube_p)),
        ("tracker: pan np.load per frame, row 0", lambda f: np.load(pan_p, mmap_mode="r")[0].sum()),
        # hsuav trax-server's own read of cube + pan (hsuav.trax.frames.load_frame)
        ("server: cube+pan np.load per frame", lambda f: load_frame(None, props, info, 0)),
        ("server: cube+pan mapped once, copied", lambda f: load_frame(None, props, info, 0, maps)),
    ]
    rows = []
    try:
        for name, fn in cases:
            times, cpu = [], []
            for f in frames(n):
                c0, start = time.process_time(), time.perf_counter()
                fn(f)
                times.append(time.perf_counter() - start)
                cpu.append(time.process_time() - c0)
            rows.append((name, np.array(times) * 1e3, float(np.median(cpu)) * 1e3))
    finally:
        shm.close()
        shm.unlink()
        shutil.rmtree(d)
    return rows


def _table(rows: list[tuple]) -> None:
    """Rows of (name, wall ms per frame[, CPU ms per frame: the mean for a round trip, client
    and tracker together; the median for a piece])."""
    print(f"{'case':44s} {'median ms':>10s} {'p90 ms':>8s} {'CPU ms':>7s}")
    for name, t, *cpu in rows:
        c = f"{cpu[0]:7.2f}" if cpu else f"{'':7s}"
        print(f"{name:44s} {np.median(t):10.2f} {np.percentile(t, 90):8.2f} {c}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--serve", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--no-pieces", action="store_true", help="round trips only")
    args = ap.parse_args()
    if args.serve:
        serve()
        return
    print(
        f"TraX round trip per frame, {W}x{H}x{B} cube, pan {W * PAN}x{H * PAN}, "
        f"{args.frames} frames (machine load {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs)"
    )
    rows = [
        ("colour BMP only (peer)", *round_trip(args.frames, False)),
        ("colour BMP + cube/pan .npy, mapped once", *round_trip(args.frames, True, "once")),
        ("colour BMP + cube/pan .npy, np.load/frame", *round_trip(args.frames, True, "reopen")),
        ("colour as a TraX memory image", memory_round_trip(args.frames)),
        ("no TraX: .npy write + read (mapped once)", files_only(args.frames)),
    ]
    _table(rows)
    colour, cube = (np.median(rows[i][1]) for i in (0, 1))
    print(
        f"goal <= 5 ms per frame with the cube: {'met' if cube <= 5 else 'NOT met'} "
        f"({cube:.2f} ms; {cube / colour:.2f}x the colour-only round trip in this run)"
    )
    if not args.no_pieces:
        print("\nwhere the time goes (each piece alone, this process)")
        _table(pieces(args.frames))


if __name__ == "__main__":
    main()

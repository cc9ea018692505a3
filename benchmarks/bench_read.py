"""Benchmark verified frame reads as `hsuav bench` does them (not a test).

A bench task reads every frame of its sequence with ``verify=True`` (hsuav.dataset): each cube
and pan chunk is compared with the CRC-32 recorded in meta.json. A run of K trackers reads each
sequence K times, one task per tracker; a worker process hashes a chunk the first time it reads
it and afterwards only while the chunk file changed (SequenceReader docstring).

Prints, for full-size (409x217 cube, 818x434 pan) synthetic frames, milliseconds per frame read
(cube_dn + pan_dn, what hsuav.dataset.SequenceReader.frame costs) three ways in the same run:
unverified, verified on a chunk's first read, verified again (a later tracker's task), and the
CRC's share of a first read. Then the reading cost of a K-tracker bench in one worker.

    python benchmarks/bench_read.py [--frames 40] [--trackers 5] [--repeat 3]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np


def write_sequence(root: Path, n_frames: int) -> Path:
    """One full-size sequence: a smooth background with noise of a few DN, as rendered frames
    have (compresses like them, unlike uniform random data)."""
    from hsuav import groundtruth as gtmod
    from hsuav.dataset import ArraySpec, SequenceWriter

    h, w, b = 217, 409, 25
    rng = np.random.default_rng(0)
    yy, xx = np.mgrid[0:h, 0:w]
    base = (400 + 300 * np.sin(xx / 37.0) * np.cos(yy / 23.0))[..., None] * np.linspace(0.8, 1.2, b)
    meta = {
        "wavelengths_nm": list(np.linspace(688, 953, b)),
        "cube": {"scale": 8.0, "offset": 4096.0},
        "pan": {"grid_scale": 2, "scale": 8.0, "offset": 4096.0},
        "background": "synthetic",
        "split": "test",
    }
    arrays = {"cube": ArraySpec((h, w, b), "uint16"), "pan": ArraySpec((2 * h, 2 * w), "uint16")}
    with SequenceWriter(root, "seq_0001", meta, n_frames, arrays) as writer:
        for t in range(n_frames):
            dn = base + rng.normal(0, 4, base.shape)
            cube = np.clip(np.rint(dn * 8 + 4096), 0, 65535).astype(np.uint16)
            pan = np.kron(cube.mean(axis=2), np.ones((2, 2))).astype(np.uint16)
            row = gtmod.empty_row(t)
            row.update(x=10.0 + t, y=10.0, w=8.0, h=6.0, absent=0, visible_fraction=1.0)
            writer.write_frame(t, row, cube=cube, pan=pan)
    return root / "sequences" / "seq_0001"


def read_all(path: Path, verify: bool) -> float:
    """Seconds per frame to read every frame (cube and pan in DN) of the sequence at `path`."""
    from hsuav.dataset import SequenceReader

    seq = SequenceReader(path, verify=verify)
    start = time.perf_counter()
    for t in range(seq.n_frames):
        seq.cube_dn(t), seq.pan_dn(t)
    return (time.perf_counter() - start) / seq.n_frames


def main() -> None:
    from hsuav import dataset as D

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--trackers", type=int, default=5, help="K: tasks reading each sequence")
    ap.add_argument("--repeat", type=int, default=3, help="best of N for each figure")
    args = ap.parse_args()
    import numcodecs.blosc

    numcodecs.blosc.set_nthreads(1)  # as in a bench worker (hsuav.eval.bench._single_thread)
    with tempfile.TemporaryDirectory() as tmp:
        path = write_sequence(Path(tmp), args.frames)
        read_all(path, False)  # warm-up: page cache, codec
        plain, first, again = [], [], []
        for _ in range(args.repeat):
            plain.append(read_all(path, False))
            D.forget_verified_chunks()
            first.append(read_all(path, True))
            again.append(read_all(path, True))
        p, f, a = (min(v) * 1e3 for v in (plain, first, again))
        k = args.trackers
        print(f"full-size frame read (409x217x25 cube + 818x434 pan), {args.frames} frames:")
        print(f"  unverified              {p:7.2f} ms/frame")
        print(f"  verified, first read    {f:7.2f} ms/frame  (CRC-32: {100 * (f - p) / f:.1f} %)")
        print(f"  verified, read again    {a:7.2f} ms/frame  ({100 * (a - p) / a:+.1f} % vs plain)")
        print(f"{k}-tracker bench, one worker, reading each frame {k} times:")
        print(f"  every read hashed       {k * f:7.2f} ms/frame")
        print(f"  hashed once per chunk   {f + (k - 1) * a:7.2f} ms/frame  ", end="")
        print(f"({k * f / (f + (k - 1) * a):.3f}x)")


if __name__ == "__main__":
    main()

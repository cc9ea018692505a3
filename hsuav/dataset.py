"""The on-disk dataset contract (DESIGN.md, "The dataset contract").

::

    <dataset>/dataset.json                  index: name, generator version, config hash, sensor,
                                            splits, sequences
    <dataset>/sequences/<id>/meta.json      resolved scene spec, seed, camera, wavelengths, units
    <dataset>/sequences/<id>/data.zarr      zarr v3 group, one frame per chunk:
        cube  (T, H, W, B) uint16           virtual bands in ascending wavelength, stored as
                                            round(DN * cube_scale + cube_offset) (meta.json "cube")
        pan   (T, Hp, Wp)  uint16           co-registered panchromatic frame, DN
        raw   (T, 5H, 5W)  uint16           optional raw sensor mosaic, DN (black level included)
        clean (T, H, W, B) float32          optional noise-free virtual bands, DN
        hires (T, Hp, Wp, B) float32        optional noise-free virtual bands on the pan grid, DN
        mask  (T, H, W)    uint8            optional target visibility mask
    <dataset>/sequences/<id>/groundtruth.csv   hsuav.groundtruth schema

A sequence is assembled in ``sequences/.tmp-<id>-<pid>@<host>`` and renamed into place when
complete, so a reader never sees half a sequence and an interrupted run resumes by skipping
finished ones. Every reader validates what it opens; errors are :class:`DatasetError` naming
file and problem.

Names: sequence ids (dataset.json, meta.json, the writer's argument) obey hsuav.paths.NAME_RULE,
and a sequence's meta.json id is its folder's name.

Integrity: meta.json ``checksums`` holds, per array, the CRC-32 (zlib) of every frame's bytes as
stored (C order, the array's dtype); :meth:`SequenceReader.check_integrity` (``validate --deep``)
re-reads every frame and compares, and counts every array's chunks. A frame whose chunk file is
missing is an error on every read, never zarr's fill value.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import stat
import zlib
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from hsuav import groundtruth as gtmod
from hsuav.errors import InputError
from hsuav.frame import Frame
from hsuav.lock import remove_dead_temporaries, writer_tag
from hsuav.paths import check_name

DATASET_FORMAT = "hsuav-dataset"
SEQUENCE_FORMAT = "hsuav-sequence"
FORMAT_VERSION = 1
SUPPORTED_VERSIONS = (1,)
TMP_PREFIX = ".tmp-"

REQUIRED_ARRAYS = ("cube", "pan")
OPTIONAL_ARRAYS = ("raw", "clean", "hires", "mask")
FLOAT_ARRAYS = ("clean", "hires")
CHECKSUM_ALGORITHM = "crc32"  # zlib.crc32 of each frame's stored bytes, as 8 hex digits


class DatasetError(InputError):
    """A dataset or sequence on disk violates the contract; the message names file and problem."""


def frame_checksum(data: np.ndarray) -> str:
    """CRC-32 of one frame's bytes as stored (C order), 8 hex digits (meta.json checksums)."""
    return f"{zlib.crc32(np.ascontiguousarray(data)) & 0xFFFFFFFF:08x}"


def _compressor():
    import zarr

    # zstd + bitshuffle: ~3x on 10-bit data stored in uint16, fast to decode frame by frame.
    return zarr.codecs.BloscCodec(cname="zstd", clevel=3, shuffle="bitshuffle")


def write_json_atomic(path: Path, obj: Any) -> None:
    """Write JSON via a temporary file and rename, so the file is either old or new, never half."""
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    tmp.write_text(json.dumps(obj, indent=2, sort_keys=False) + "\n")
    os.replace(tmp, path)


def _read_json(path: Path, what: str) -> dict:
    if not path.is_file():
        raise DatasetError(f"{path}: missing {what}")
    try:
        obj = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError, RecursionError) as exc:
        raise DatasetError(f"{path}: {what} is not valid JSON ({exc})") from exc
    if not isinstance(obj, dict):
        raise DatasetError(f"{path}: {what} must be a JSON object")
    return obj


def _check_version(obj: dict, path: Path, fmt: str) -> None:
    if obj.get("format") != fmt:
        raise DatasetError(f"{path}: format is {obj.get('format')!r}, expected {fmt!r}")
    if obj.get("version") not in SUPPORTED_VERSIONS:
        raise DatasetError(
            f"{path}: unknown {fmt} version {obj.get('version')!r} "
            f"(this hsuav reads versions {list(SUPPORTED_VERSIONS)})"
        )


# --------------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ArraySpec:
    """Shape of one frame of an array, and its dtype."""

    frame_shape: tuple[int, ...]
    dtype: str


class SequenceWriter:
    """Writes one sequence atomically. Use as a context manager::

        with SequenceWriter(root, "seq_0001", meta, n_frames, arrays) as w:
            for t in range(n_frames):
                w.write_frame(t, cube=..., pan=..., gt_row={...})
        # on normal exit: validated, renamed into place; on exception: temporary folder removed

    `meta` must hold the sequence metadata (see module docstring); `format`, `version`, `id`,
    `frames` and `arrays` are filled in here.
    """

    def __init__(
        self, root: Path, seq_id: str, meta: dict, n_frames: int, arrays: dict[str, ArraySpec]
    ) -> None:
        import zarr

        for name in REQUIRED_ARRAYS:
            if name not in arrays:
                raise DatasetError(f"sequence {seq_id}: required array '{name}' not declared")
        unknown = set(arrays) - set(REQUIRED_ARRAYS) - set(OPTIONAL_ARRAYS)
        if unknown:
            raise DatasetError(f"sequence {seq_id}: unknown arrays {sorted(unknown)}")
        if n_frames < 1:
            raise DatasetError(f"sequence {seq_id}: needs at least one frame, got {n_frames}")
        check_name(seq_id, "sequence id")
        self.root = Path(root)
        self.seq_id = seq_id
        self.n_frames = n_frames
        self.arrays = arrays
        self.final = self.root / "sequences" / seq_id
        if self.final.exists():
            raise DatasetError(f"{self.final}: sequence already exists")
        self.tmp = self.root / "sequences" / f"{TMP_PREFIX}{seq_id}-{writer_tag()}"
        if self.tmp.exists():
            shutil.rmtree(self.tmp)
        self.tmp.mkdir(parents=True)
        self.meta = dict(meta)
        self.meta.update(
            format=SEQUENCE_FORMAT,
            version=FORMAT_VERSION,
            id=seq_id,
            frames=n_frames,
            arrays={
                k: {"frame_shape": list(v.frame_shape), "dtype": v.dtype} for k, v in arrays.items()
            },
        )
        self._group = zarr.open_group(str(self.tmp / "data.zarr"), mode="w")
        self._zarrays = {
            name: self._group.create_array(
                name,
                shape=(n_frames, *spec.frame_shape),
                chunks=(1, *spec.frame_shape),
                dtype=spec.dtype,
                compressors=_compressor(),
                fill_value=0,
                # store all-zero frames too (an empty target mask): every frame has its chunk,
                # so a deep check can tell a complete sequence from a damaged one
                config={"write_empty_chunks": True},
            )
            for name, spec in arrays.items()
        }
        self._written = np.zeros(n_frames, dtype=bool)
        self._gt: list[dict | None] = [None] * n_frames
        self._checksums: dict[str, list[str]] = {name: [""] * n_frames for name in arrays}

    def write_frame(self, t: int, gt_row: dict, **frames: np.ndarray) -> None:
        """Store frame t of every declared array (all must be given) and its ground-truth row."""
        if not 0 <= t < self.n_frames:
            raise DatasetError(f"sequence {self.seq_id}: frame {t} outside 0..{self.n_frames - 1}")
        if set(frames) != set(self.arrays):
            raise DatasetError(
                f"sequence {self.seq_id}: frame {t} gives arrays {sorted(frames)}, "
                f"declared {sorted(self.arrays)}"
            )
        for name, data in frames.items():
            spec = self.arrays[name]
            if tuple(data.shape) != spec.frame_shape:
                raise DatasetError(
                    f"sequence {self.seq_id}: array '{name}' frame {t} has shape "
                    f"{data.shape}, declared {spec.frame_shape}"
                )
            if name in FLOAT_ARRAYS and not np.isfinite(data).all():
                raise DatasetError(f"sequence {self.seq_id}: array '{name}' frame {t} has NaN/inf")
            stored = data.astype(spec.dtype, copy=False)
            self._zarrays[name][t] = stored
            self._checksums[name][t] = frame_checksum(stored)
        row = dict(gt_row)
        row["frame"] = t
        self._gt[t] = row
        self._written[t] = True

    def commit(self) -> Path:
        """Validate completeness, write groundtruth.csv and meta.json, rename into place."""
        if not self._written.all():
            missing = np.flatnonzero(~self._written)
            raise DatasetError(
                f"sequence {self.seq_id}: frames {missing[:10].tolist()} not written"
            )
        df = gtmod.to_frame(self._gt)  # type: ignore[arg-type]
        h, w = self.arrays["cube"].frame_shape[:2]
        # the checks every reader makes (frame_size included): never write what they refuse
        gtmod.validate(df, self.tmp / "groundtruth.csv", self.n_frames, (w, h))
        gtmod.write(self.tmp / "groundtruth.csv", df)
        self.meta["checksums"] = {"algorithm": CHECKSUM_ALGORITHM, **self._checksums}
        # meta.json last: a folder without it is never a sequence, even before the rename.
        write_json_atomic(self.tmp / "meta.json", self.meta)
        os.rename(self.tmp, self.final)
        return self.final

    def abort(self) -> None:
        shutil.rmtree(self.tmp, ignore_errors=True)

    def __enter__(self) -> SequenceWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            try:
                self.commit()
            except BaseException:
                self.abort()
                raise
        else:
            self.abort()


def clean_stale_temporaries(root: Path) -> list[Path]:
    """Remove temporary sequence folders left by killed writers (dead processes on this host;
    another live run's are kept, hsuav.lock); returns what was removed."""
    return remove_dead_temporaries(Path(root) / "sequences")[0]


def finished_sequences(root: Path) -> list[str]:
    """Ids of complete sequences under root (temporaries excluded), sorted."""
    seq_dir = Path(root) / "sequences"
    if not seq_dir.is_dir():
        return []
    return sorted(
        p.name
        for p in seq_dir.iterdir()
        if p.is_dir() and not p.name.startswith(TMP_PREFIX) and (p / "meta.json").is_file()
    )


def write_index(
    root: Path,
    name: str,
    *,
    generator_version: str,
    config_hash: str,
    sensor: dict,
    splits: dict[str, list[str]] | None = None,
    extra: dict | None = None,
) -> Path:
    """Write dataset.json from the complete sequences present (each is opened and validated)."""
    root = Path(root)
    entries = []
    for sid in finished_sequences(root):
        seq = SequenceReader(root / "sequences" / sid)
        entries.append(
            {
                "id": sid,
                "frames": seq.n_frames,
                "background": seq.meta.get("background", "unknown"),
                "split": seq.meta.get("split"),
            }
        )
    if splits is None:
        splits = {}
        for e in entries:
            if e["split"]:
                splits.setdefault(e["split"], []).append(e["id"])
    index = {
        "format": DATASET_FORMAT,
        "version": FORMAT_VERSION,
        "name": name,
        "generator_version": generator_version,
        "config_hash": config_hash,
        "sensor": sensor,
        "splits": splits,
        "sequences": entries,
    }
    if extra:
        index.update(extra)
    write_json_atomic(root / "dataset.json", index)
    return root / "dataset.json"


# --------------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------------

# Chunk files this process has hashed and found to match their recorded checksum, as
# _chunk_version keys in insertion order; bounded (oldest forgotten first), about 100 bytes each.
_VERIFIED_CHUNKS: dict[int, None] = {}
VERIFIED_CHUNKS_KEPT = 1 << 16


def _chunk_version(st: os.stat_result, checksum: str) -> int:
    """Key of one version of a chunk file checked against `checksum`: device, inode, size,
    modification and status-change times (ns). Any write, replacement or rename of the file
    gives another key."""
    return hash((st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns, checksum))


def _remember_verified(version: int) -> None:
    if len(_VERIFIED_CHUNKS) >= VERIFIED_CHUNKS_KEPT:
        del _VERIFIED_CHUNKS[next(iter(_VERIFIED_CHUNKS))]
    _VERIFIED_CHUNKS[version] = None


def forget_verified_chunks() -> None:
    """Hash every chunk again on its next verified read (benchmarks, tests)."""
    _VERIFIED_CHUNKS.clear()


class SequenceReader:
    """Validated, streaming read access to one sequence. Memory is one frame, whatever T is.

    With `verify`, every frame read is compared with its checksum recorded in meta.json (when
    the sequence has them): a chunk that is present and decodes but is not what was written (a
    swapped or altered frame) is a DatasetError on read, not silently other data. A process
    hashes a chunk file once: it remembers the chunk files whose bytes matched (by
    :func:`_chunk_version`: file identity, size, modification and status-change times, and the
    recorded checksum) and skips the CRC-32 on a later read of the same, unchanged file, e.g.
    the next tracker's bench task on this sequence. Writing, replacing or renaming a chunk
    changes its status-change time (set by the kernel, not by utime), so a damaged chunk is
    hashed again. CRC-32 costs about 15 % of reading a full-size frame
    (benchmarks/bench_read.py)."""

    def __init__(self, path: Path, verify: bool = False) -> None:
        import zarr

        self.path = Path(path)
        if self.path.name.startswith(TMP_PREFIX):
            raise DatasetError(f"{self.path}: an unfinished (temporary) sequence folder")
        if not self.path.is_dir():
            raise DatasetError(f"{self.path}: no such sequence folder")
        meta_path = self.path / "meta.json"
        self.meta = _read_json(meta_path, "sequence metadata")
        _check_version(self.meta, meta_path, SEQUENCE_FORMAT)
        for key in ("id", "frames", "arrays", "wavelengths_nm", "cube"):
            if key not in self.meta:
                raise DatasetError(f"{meta_path}: missing key '{key}'")
        check_name(self.meta["id"], "sequence id", meta_path)
        if self.meta["id"] != self.path.name:
            raise DatasetError(
                f"{meta_path}: id {self.meta['id']!r} is not the folder's name {self.path.name!r}"
            )
        frames = self.meta["frames"]
        if isinstance(frames, bool) or not isinstance(frames, int) or frames < 1:
            raise DatasetError(f"{meta_path}: 'frames' must be a positive integer, got {frames!r}")
        if not isinstance(self.meta["arrays"], dict) or not isinstance(self.meta["cube"], dict):
            raise DatasetError(f"{meta_path}: 'arrays' and 'cube' must be JSON objects")
        self.n_frames = frames
        zpath = self.path / "data.zarr"
        if not (zpath / "zarr.json").is_file():
            raise DatasetError(f"{zpath}: missing zarr store")
        try:
            self._group = zarr.open_group(str(zpath), mode="r")
            present = set(self._group.array_keys())
        except Exception as exc:  # zarr raises many types for corrupt metadata
            raise DatasetError(
                f"{zpath}: corrupt zarr store ({type(exc).__name__}: {exc})"
            ) from exc
        declared = self.meta["arrays"]
        unknown = set(declared) - set(REQUIRED_ARRAYS) - set(OPTIONAL_ARRAYS)
        if unknown:
            raise DatasetError(f"{meta_path}: unknown arrays {sorted(unknown)}")
        for name in REQUIRED_ARRAYS:
            if name not in present:
                raise DatasetError(f"{zpath}: missing array '{name}'")
        self.arrays: dict[str, Any] = {}
        for name, spec in declared.items():
            if name not in present:
                raise DatasetError(f"{zpath}: missing array '{name}' declared in meta.json")
            try:
                arr = self._group[name]
            except Exception as exc:
                raise DatasetError(f"{zpath}/{name}: corrupt array ({exc})") from exc
            try:
                want = (self.n_frames, *(int(v) for v in spec["frame_shape"]))
            except (TypeError, KeyError, ValueError) as exc:
                raise DatasetError(f"{meta_path}: arrays.{name}.frame_shape is malformed") from exc
            if tuple(arr.shape) != want:
                raise DatasetError(
                    f"{zpath}/{name}: shape {tuple(arr.shape)}, meta.json says {want}"
                )
            if str(arr.dtype) != str(spec.get("dtype")) or (
                name in REQUIRED_ARRAYS and str(arr.dtype) != "uint16"
            ):
                raise DatasetError(
                    f"{zpath}/{name}: dtype {arr.dtype}, meta.json says {spec.get('dtype')!r} "
                    f"(cube and pan are uint16)"
                )
            if tuple(arr.chunks) != (1, *want[1:]):
                raise DatasetError(
                    f"{zpath}/{name}: chunks {tuple(arr.chunks)}, not one frame per chunk"
                )
            self.arrays[name] = arr
        cube_shape = self.arrays["cube"].shape
        self.height, self.width, self.n_bands = (int(v) for v in cube_shape[1:])
        wl = self.meta["wavelengths_nm"]
        if not isinstance(wl, list) or len(wl) != self.n_bands:
            n = len(wl) if isinstance(wl, list) else "no list of"
            raise DatasetError(f"{meta_path}: {n} wavelengths for {self.n_bands} bands")
        if not all(_is_number(v) for v in wl) or not (np.diff(wl) > 0).all():
            raise DatasetError(f"{meta_path}: wavelengths_nm must be ascending numbers")
        self._check_pan(meta_path)
        self.cube_scale, self.cube_offset = _scale_offset(self.meta["cube"], meta_path, "cube")
        self.groundtruth: pd.DataFrame = self._read_gt()
        self._verify_sums = self.checksums if verify else None

    def _check_pan(self, meta_path: Path) -> None:
        """meta.json pan: an object whose grid_scale (a positive integer) maps the cube grid
        onto the stored pan frames, with a valid scale/offset."""
        pm = self.meta.get("pan", {})
        if not isinstance(pm, dict):
            raise DatasetError(f"{meta_path}: 'pan' must be a JSON object")
        _scale_offset(pm, meta_path, "pan")
        s = pm.get("grid_scale", self.arrays["pan"].shape[1] // max(self.height, 1))
        if isinstance(s, bool) or not isinstance(s, int) or s < 1:
            raise DatasetError(f"{meta_path}: pan.grid_scale must be a positive integer, got {s!r}")
        want = (self.height * s, self.width * s)
        if tuple(self.arrays["pan"].shape[1:]) != want:
            raise DatasetError(
                f"{meta_path}: pan frames are {tuple(self.arrays['pan'].shape[1:])}, the cube "
                f"grid times pan.grid_scale {s} is {want}"
            )

    def _read_gt(self) -> pd.DataFrame:
        try:
            return gtmod.read(
                self.path / "groundtruth.csv", self.n_frames, (self.width, self.height)
            )
        except gtmod.GroundTruthError as exc:
            raise DatasetError(str(exc)) from exc

    def _chunk_file(self, name: str, t: int) -> Path:
        arr = self.arrays[name]
        key = arr.metadata.chunk_key_encoding.encode_chunk_key((t,) + (0,) * (arr.ndim - 1))
        return self.path / "data.zarr" / name / key

    @property
    def id(self) -> str:
        return str(self.meta["id"])

    @property
    def wavelengths(self) -> np.ndarray:
        return np.asarray(self.meta["wavelengths_nm"], dtype=np.float64)

    @property
    def pan_scale(self) -> int:
        """Pan grid / cube grid (meta.json pan.grid_scale)."""
        return int(
            self.meta.get("pan", {}).get("grid_scale", self.arrays["pan"].shape[1] // self.height)
        )

    def has(self, name: str) -> bool:
        return name in self.arrays

    def read(self, name: str, t: int) -> np.ndarray:
        """Frame t of array `name` as stored."""
        if name not in self.arrays:
            raise DatasetError(f"{self.path}: sequence has no array '{name}'")
        if not 0 <= t < self.n_frames:
            raise IndexError(f"{self.path}: frame {t} outside 0..{self.n_frames - 1}")
        # zarr returns the fill value for a missing chunk: a deleted frame must not read as zeros
        chunk = self._chunk_file(name, t)
        try:
            st = chunk.stat()
        except OSError:
            st = None
        if st is None or not stat.S_ISREG(st.st_mode):
            raise DatasetError(
                f"{self.path}/data.zarr/{name}: frame {t} is missing (no chunk file "
                f"{chunk.relative_to(self.path)})"
            )
        try:
            data = np.asarray(self.arrays[name][t])
        except Exception as exc:
            raise DatasetError(
                f"{self.path}/data.zarr/{name}: frame {t} unreadable ({exc})"
            ) from exc
        if self._verify_sums is not None:
            version = _chunk_version(st, self._verify_sums[name][t])
            if version not in _VERIFIED_CHUNKS:
                self._check_sum(name, t, data, self._verify_sums)
                _remember_verified(version)
        if name in FLOAT_ARRAYS and not np.isfinite(data).all():
            raise DatasetError(f"{self.path}/data.zarr/{name}: frame {t} contains NaN/inf")
        return data

    def _check_sum(self, name: str, t: int, data: np.ndarray, sums: dict[str, list[str]]) -> None:
        if frame_checksum(data) != sums[name][t]:
            raise DatasetError(
                f"{self.path}/data.zarr/{name}: frame {t} does not match its checksum "
                "in meta.json (the chunk is corrupt or was replaced)"
            )

    def cube_dn(self, t: int) -> np.ndarray:
        """Frame t of the cube in virtual-band DN (pedestal removed), float32 (H, W, B)."""
        dn = self.read("cube", t).astype(np.float32)
        # in place: one float32 frame, whatever numpy's temporary elision does
        dn -= np.float32(self.cube_offset)
        dn /= np.float32(self.cube_scale)
        return dn

    def pan_dn(self, t: int) -> np.ndarray:
        """Pan frame t in DN, float32 (Hp, Wp): (stored - offset) / scale from meta.json pan."""
        pm = self.meta.get("pan", {})
        raw = self.read("pan", t).astype(np.float32)
        return (raw - np.float32(pm.get("offset", 0.0))) / np.float32(pm.get("scale", 1.0))

    def frame(self, t: int) -> Frame:
        """Frame t as trackers and preprocessing stages see it (cube and pan in DN)."""
        return Frame(
            cube=self.cube_dn(t),
            wavelengths_nm=self.wavelengths,
            pan=self.pan_dn(t),
            pan_scale=self.pan_scale,
            index=t,
        )

    def iter_frames(self, name: str = "cube") -> Iterator[np.ndarray]:
        for t in range(self.n_frames):
            yield self.read(name, t)

    def check_chunks(self) -> None:
        """Every frame chunk of every array is present on disk (and no other chunk is)."""
        for name, arr in self.arrays.items():
            n = arr.nchunks_initialized
            if n != self.n_frames:
                gone = [t for t in range(self.n_frames) if not self._chunk_file(name, t).is_file()]
                raise DatasetError(
                    f"{self.path}/data.zarr/{name}: {n} of {self.n_frames} frame chunks present"
                    + (f" (missing: frame {', '.join(map(str, gone[:10]))})" if gone else "")
                )

    @property
    def checksums(self) -> dict[str, list[str]] | None:
        """Per-array frame checksums recorded by the writer (None for sequences without them)."""
        sums = self.meta.get("checksums")
        if sums is None:
            return None
        meta_path = self.path / "meta.json"
        if not isinstance(sums, dict) or sums.get("algorithm") != CHECKSUM_ALGORITHM:
            raise DatasetError(f"{meta_path}: checksums must be {{'algorithm': 'crc32', ...}}")
        out = {}
        for name in self.arrays:
            got = sums.get(name)
            if not isinstance(got, list) or len(got) != self.n_frames:
                raise DatasetError(
                    f"{meta_path}: checksums.{name} must list {self.n_frames} frame checksums"
                )
            out[name] = got
        return out

    def check_integrity(self) -> int:
        """Deep check: chunk counts, then every frame of every array read back and compared with
        its recorded checksum. Returns the number of frame chunks verified (frames x arrays);
        DatasetError on the first problem (naming array and frame)."""
        self.check_chunks()
        sums = self.checksums
        if sums is None:
            raise DatasetError(
                f"{self.path / 'meta.json'}: no frame checksums recorded (written before hsuav "
                "recorded them, or removed): the frames cannot be verified"
            )
        n = 0
        for name in self.arrays:
            for t in range(self.n_frames):
                self._check_sum(name, t, self.read(name, t), sums)
                n += 1
        return n


def _index_ids(index: dict, index_path: Path) -> list[str]:
    """The sequence ids of dataset.json, checked: safe names, no duplicates, splits that list
    only known ids."""
    entries, splits = index["sequences"], index["splits"]
    if not isinstance(entries, list) or not all(isinstance(e, dict) for e in entries):
        raise DatasetError(f"{index_path}: 'sequences' must be a list of objects")
    ids = []
    for i, e in enumerate(entries):
        if "id" not in e:
            raise DatasetError(f"{index_path}: sequences[{i}] has no 'id'")
        ids.append(check_name(e["id"], "sequence id", index_path))
    dup = sorted({sid for sid in ids if ids.count(sid) > 1})
    if dup:
        raise DatasetError(f"{index_path}: sequences listed more than once: {dup}")
    if not isinstance(splits, dict):
        raise DatasetError(f"{index_path}: 'splits' must be an object of id lists")
    known = set(ids)
    for split, members in splits.items():
        if not isinstance(members, list) or not all(isinstance(m, str) for m in members):
            raise DatasetError(f"{index_path}: split '{split}' must be a list of sequence ids")
        unknown = [m for m in members if m not in known]
        if unknown:
            raise DatasetError(
                f"{index_path}: split '{split}' lists sequences not in 'sequences': {unknown[:5]}"
            )
        if len(set(members)) != len(members):
            raise DatasetError(f"{index_path}: split '{split}' lists a sequence more than once")
    return ids


def _is_number(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and bool(np.isfinite(v))


def _scale_offset(block: dict, meta_path: Path, what: str) -> tuple[float, float]:
    """(scale, offset) of a stored-value encoding (meta.json cube / pan): finite, scale > 0."""
    scale, offset = block.get("scale", 1.0), block.get("offset", 0.0)
    if not (_is_number(scale) and _is_number(offset)) or scale <= 0:
        raise DatasetError(
            f"{meta_path}: {what} scale must be a number > 0 and offset a number, "
            f"got {scale!r}, {offset!r}"
        )
    return float(scale), float(offset)


class Dataset:
    """A dataset folder: its validated index and access to its sequences."""

    def __init__(self, root: Path) -> None:
        self.root = Path(root)
        if not self.root.is_dir():
            raise DatasetError(f"{self.root}: no such dataset folder")
        index_path = self.root / "dataset.json"
        self.index = _read_json(index_path, "dataset index")
        _check_version(self.index, index_path, DATASET_FORMAT)
        for key in ("name", "sequences", "splits"):
            if key not in self.index:
                raise DatasetError(f"{index_path}: missing key '{key}'")
        self.sequence_ids = _index_ids(self.index, index_path)
        for sid in self.sequence_ids:
            if not (self.root / "sequences" / sid).is_dir():
                raise DatasetError(
                    f"{index_path}: lists sequence '{sid}' but "
                    f"{self.root / 'sequences' / sid} does not exist"
                )

    @property
    def name(self) -> str:
        return str(self.index["name"])

    def ids(self, split: str | None = None) -> list[str]:
        if split is None:
            return list(self.sequence_ids)
        splits = self.index["splits"]
        if split not in splits:
            raise DatasetError(
                f"{self.root / 'dataset.json'}: no split '{split}' (has {sorted(splits)})"
            )
        return list(splits[split])

    def sequence(self, seq_id: str, verify: bool = False) -> SequenceReader:
        """Sequence `seq_id` opened (SequenceReader validates meta.json, the zarr store and
        groundtruth.csv); `verify`: frames are checked against their checksums as they are read."""
        if seq_id not in self.sequence_ids:
            raise DatasetError(f"{self.root}: no sequence '{seq_id}' in dataset.json")
        return SequenceReader(self.root / "sequences" / seq_id, verify)

    def checked_sequence(self, seq_id: str, verify: bool = False) -> SequenceReader:
        """:meth:`sequence`, also checked against the index and the disk: the frame count that
        dataset.json lists, every frame chunk of every array present, the checksum record well
        formed. Costs a directory listing per array, no frame read: what `hsuav validate` checks
        per sequence (without --deep) and what every bench task checks before tracking."""
        seq = self.sequence(seq_id, verify)
        entry = self.index["sequences"][self.sequence_ids.index(seq_id)]
        if "frames" in entry and entry["frames"] != seq.n_frames:
            raise DatasetError(
                f"{self.root / 'dataset.json'}: sequence '{seq_id}' listed with "
                f"{entry['frames']} frames, meta.json has {seq.n_frames}"
            )
        seq.check_chunks()
        seq.checksums  # noqa: B018  (raises DatasetError on a malformed record)
        return seq

    def __iter__(self) -> Iterator[SequenceReader]:
        for sid in self.sequence_ids:
            yield self.sequence(sid)


# --------------------------------------------------------------------------------------------
# Identity and whole-dataset validation
# --------------------------------------------------------------------------------------------


OUTPUT_VERSION_FIELD = "generator_output_version"  # hsuav.generator.output_version.FIELD


def dataset_identity(root: Path) -> dict:
    """Name, config hash, generator (package) version, generator output version, absolute path,
    and a hash over name, config hash, sequence list and output version.

    The output version (dataset.json ``generator_output_version``, hsuav.generator.output_version)
    says which rendering of the config the folder holds; it enters the hash when recorded, so
    folders without one (imports, datasets generated before it was recorded) keep their hash."""
    ds = Dataset(root)
    seqs = [(e["id"], int(e.get("frames", 0))) for e in ds.index["sequences"]]
    version = ds.index.get(OUTPUT_VERSION_FIELD)
    parts = [ds.name, str(ds.index.get("config_hash", "")), seqs]
    h = hashlib.sha256(json.dumps(parts if version is None else [*parts, version]).encode())
    return {
        "name": ds.name,
        "config_hash": str(ds.index.get("config_hash", "")),
        "generator_version": str(ds.index.get("generator_version", "")),
        OUTPUT_VERSION_FIELD: version,
        "path": str(Path(root).resolve()),
        "hash": h.hexdigest()[:16],
    }


def identity_differences(a: dict, b: dict) -> str:
    """What differs between two dataset identities (name, config hash, generator output
    version, else the sequence list), for the error that refuses to pair them."""

    def show(v: Any) -> str:
        return "none recorded" if v is None else repr(v)

    fields = ("name", "config_hash", OUTPUT_VERSION_FIELD)
    diffs = [f"{k} {show(a.get(k))} vs {show(b.get(k))}" for k in fields if a.get(k) != b.get(k)]
    return "; ".join(diffs) or "the sequence lists differ"


def same_dataset(a: dict, b: dict) -> bool:
    """Whether two :func:`dataset_identity` records name the same dataset (the path may differ)."""
    return a.get("hash") == b.get("hash") and a.get("name") == b.get("name")


@dataclass
class ValidationReport:
    """What :func:`validate_dataset` found: per sequence, frames checked or the problem."""

    root: Path
    ok: dict[str, int]
    problems: dict[str, str]
    deep: bool

    @property
    def valid(self) -> bool:
        return not self.problems

    def raise_if_invalid(self) -> None:
        """DatasetError naming the first bad sequence and how many are bad."""
        if self.problems:
            sid, msg = next(iter(self.problems.items()))
            more = len(self.problems) - 1
            also = f" (and {more} more bad sequences; run `hsuav validate --deep`)" if more else ""
            raise DatasetError(f"{msg}{also}")


def validate_dataset(
    root: Path,
    deep: bool = False,
    ids: list[str] | None = None,
    progress: Callable[[str, int | None, str | None], None] | None = None,
) -> ValidationReport:
    """Open every sequence (or `ids`) of the dataset at root, validate it and count its frame
    chunks; with `deep`, also read every frame back against its checksum
    (:meth:`SequenceReader.check_integrity`).

    The index itself (Dataset) must be valid: its DatasetError propagates. Problems of single
    sequences are collected; `progress(seq_id, frames, problem)` is told each result (frames
    checked and None, or None and the problem). bench checks each sequence the same way
    (:meth:`Dataset.checked_sequence`) in the task that tracks it, and reads it verified."""
    ds = Dataset(root)
    report = ValidationReport(Path(root), {}, {}, deep)
    for sid in ds.ids() if ids is None else ids:
        frames, problem = None, None
        try:
            seq = ds.checked_sequence(sid)
            report.ok[sid] = frames = seq.check_integrity() if deep else seq.n_frames
        except DatasetError as exc:
            report.problems[sid] = problem = str(exc)
        if progress is not None:
            progress(sid, frames, problem)
    return report

"""`hsuav bench`: every tracker on every sequence of a dataset split, in parallel, resumable.

One task = one (tracker, sequence) pair, run by :func:`run_task` in a worker of hsuav.parallel
(local spawn pool by default, Dask when a scheduler is given). The worker writes the result
files itself (hsuav.eval.results layout), so whatever finished survives an interrupted run; a
task that raises is recorded under ``<run>/<tracker>/failed/<seq>.txt`` and the run goes on.

Data errors are not tracker failures: each task first checks its sequence (meta.json, zarr
store, groundtruth.csv, the index's frame count, every chunk present, the checksum record;
:meth:`Dataset.checked_sequence`) and reads every frame against its recorded checksum (a
worker hashes each chunk file once, so the trackers after the first do not pay for it again;
hsuav.dataset.SequenceReader). A sequence that fails either stops the bench with one
DatasetError naming the sequence, array and frame; nothing is recorded for it (no result, no
failure), and the results other tasks finished are complete and kept, so a rerun after repairing
the data resumes. The checks run in the tasks, in parallel, not as a serial pass over the whole
dataset before the first task.

Resuming: pairs with a finished result are skipped; failed pairs are retried. A run folder is
tied to one dataset (name, config hash and sequence list, hashed into ``dataset.hash`` in the
manifest) and to one parameter set per tracker: resuming with another dataset or other
parameters is refused with an error naming both, never silently mixed.

Threads: each task runs single-threaded (OMP/BLAS threads = 1 set before the workers start;
OpenCV and Blosc set to 1 thread in the task) so that N workers use N cores and throughput
scales with N. With ``workers=1`` the tasks run in this process, which then stays
single-threaded for OpenCV and Blosc too.

Splits: ``split`` selects dataset.json's split; a dataset whose index has no splits at all (a
folder imported with ``hsuav import hot`` from real HOT data) is benched whole.

Plugins: ``plugins`` (module names or ``.py`` paths) are imported in every worker before the
tracker is created, so trackers registered outside hsuav (``@register`` in a user module) can
be benchmarked on a pool or a cluster like the built-in ones.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import hashlib
import importlib
import importlib.util
import json
import os
import platform
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hsuav.dataset import (  # noqa: F401  (dataset_identity, same_dataset: re-exported)
    DatasetError,
    dataset_identity,
    identity_differences,
    same_dataset,
)
from hsuav.errors import InputError
from hsuav.eval import results as res
from hsuav.identity import remove_outputs
from hsuav.lock import RunLock, RunWatch

RUN_FORMAT = "hsuav-run"
RUN_VERSION = 1
THREAD_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")


class BenchError(InputError):
    """A bench that cannot start: bad tracker list, parameters, or a run of another dataset."""


# --------------------------------------------------------------------------------------------
# Identity of datasets, trackers and the machine
# --------------------------------------------------------------------------------------------


def package_versions() -> dict[str, str]:
    from importlib import metadata

    out = {"python": platform.python_version()}
    for dist in (
        "hsuav",
        "numpy",
        "scipy",
        "pandas",
        "zarr",
        "opencv-contrib-python-headless",
        "numba",
        "dask",
        "distributed",
        "matplotlib",
        "mitsuba",
        "drjit",
        "onnxruntime",
        "torch",
    ):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            continue
    return out


def machine() -> dict[str, Any]:
    return {
        "node": platform.node(),
        "platform": platform.platform(),
        "machine": platform.machine(),
        "processor": platform.processor(),
        "cpu_count": os.cpu_count(),
    }


def split_params(items: list[str] | None, trackers: list[str]) -> dict[str, dict[str, str]]:
    """['kcf.padding=2', ...] -> {'kcf': {'padding': '2'}}; the prefix must name a tracker."""
    out: dict[str, dict[str, str]] = {t: {} for t in trackers}
    for item in items or []:
        key, sep, value = item.partition("=")
        tracker, dot, name = key.strip().partition(".")
        if not sep or not dot or not name:
            raise BenchError(f"--param {item!r} must look like tracker.name=value")
        if tracker not in out:
            raise BenchError(
                f"--param {item!r}: tracker '{tracker}' is not in --trackers "
                f"({', '.join(trackers)})"
            )
        out[tracker][name.strip()] = value.strip()
    return out


def load_plugins(plugins: tuple[str, ...] | list[str]) -> None:
    """Import plugin modules (dotted names or .py files) that register extra trackers, and
    register the external TraX trackers of trackers.ini files (hsuav.trax.config)."""
    for p in plugins:
        if p.endswith(".ini"):
            from hsuav.trax.config import register_trackers_file

            register_trackers_file(p)
        elif p.endswith(".py"):
            name = "hsuav_plugin_" + hashlib.sha1(str(Path(p).resolve()).encode()).hexdigest()[:10]
            if name in sys.modules:
                continue
            spec = importlib.util.spec_from_file_location(name, p)
            if spec is None or spec.loader is None:
                raise BenchError(f"plugin {p}: not an importable Python file")
            mod = importlib.util.module_from_spec(spec)
            sys.modules[name] = mod
            spec.loader.exec_module(mod)
        else:
            importlib.import_module(p)


def tracker_entries(trackers: list[str], params: dict[str, dict[str, str]]) -> dict[str, dict]:
    """Manifest entries: the resolved parameter dataclass (defaults + overrides) per tracker."""
    from hsuav.trackers.base import TrackerError, make_params

    out = {}
    for t in trackers:
        try:
            p = make_params(t, params.get(t))
        except TrackerError as exc:
            raise BenchError(str(exc)) from exc
        # JSON round trip: tuples become lists, so a resumed run compares equal
        out[t] = {
            "params": json.loads(json.dumps(dataclasses.asdict(p), default=str)),
            "overrides": dict(params.get(t) or {}),
        }
    return out


# --------------------------------------------------------------------------------------------
# The task
# --------------------------------------------------------------------------------------------


def _single_thread() -> None:
    """One core per task: OpenCV's and Blosc's thread pools to 1 thread (BLAS/OMP: THREAD_ENV)."""
    try:
        import cv2

        cv2.setNumThreads(1)
    except ImportError:  # OpenCV is a dependency, but a worker must not die for it
        pass
    try:
        import numcodecs.blosc

        numcodecs.blosc.set_nthreads(1)  # zarr frame decompression
    except ImportError:
        pass


def run_task(
    dataset_root: str,
    seq_id: str,
    tracker: str,
    overrides: dict,
    run: str,
    plugins: tuple = (),
    watch: RunWatch | None = None,
) -> dict:
    """Run one tracker on one sequence and write its result files; returns frames and seconds.
    The sequence is checked first and read verified (module docstring): a DatasetError is a
    data error, anything else the tracker's. With `watch`, a task whose run is gone (a Dask
    task outliving its client) does nothing."""
    from hsuav.dataset import Dataset
    from hsuav.eval.runner import run_sequence

    if watch is not None:
        watch.check()
    _single_thread()
    load_plugins(plugins)
    try:
        seq = Dataset(Path(dataset_root)).checked_sequence(seq_id, verify=True)
    except InputError as exc:  # e.g. a meta.json id that is not a safe name: the data's error
        if isinstance(exc, DatasetError):
            raise
        raise DatasetError(str(exc)) from exc
    out = run_sequence(tracker, seq, overrides)
    res.write_result(Path(run), tracker, seq_id, out.boxes, out.times_s, out.confidence)
    return {
        "frames": out.n_frames,
        "seconds": float(out.times_s.sum()),
        "init_frame": out.init_frame,
    }


def bench_task(*args) -> dict:
    """:func:`run_task` for the bench: a data error comes back as {"data_error": message}, so
    that the bench stops on it instead of recording a tracker failure."""
    try:
        return run_task(*args)
    except DatasetError as exc:
        return {"data_error": str(exc)}


# --------------------------------------------------------------------------------------------
# The bench
# --------------------------------------------------------------------------------------------


@dataclass
class BenchSummary:
    run: Path
    done: list[tuple[str, str]] = field(default_factory=list)
    skipped: list[tuple[str, str]] = field(default_factory=list)
    failed: dict[tuple[str, str], str] = field(default_factory=dict)
    frames: int = 0
    tracker_seconds: float = 0.0
    wall_seconds: float = 0.0


def _now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def differing_params(a: dict, b: dict) -> list[str]:
    """Names of the parameters whose values differ between two parameter records."""
    return sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))


def prepare_manifest(
    run: Path,
    dataset_root: Path,
    trackers: list[str],
    params: dict[str, dict[str, str]],
    split: str | None,
    seq_ids: list[str],
    plugins: list[str],
) -> dict:
    """Build the manifest, merged with an existing one; refuses another dataset or parameters."""
    ident = dataset_identity(dataset_root)
    entries = tracker_entries(trackers, params)
    manifest = {
        "format": RUN_FORMAT,
        "version": RUN_VERSION,
        "created": _now(),
        "updated": _now(),
        "dataset": ident,
        "split": split,
        "sequences": seq_ids,
        "trackers": entries,
        "plugins": list(plugins),
        "packages": package_versions(),
        "machine": machine(),
        "command": sys.argv,
    }
    if (run / "manifest.json").is_file():
        old = res.read_manifest(run)
        if not same_dataset(old.get("dataset", {}), ident):
            od = old.get("dataset", {})
            raise BenchError(
                f"{run}: this run was made on dataset '{od.get('name')}' (hash "
                f"{od.get('hash')}, {od.get('path')}), not '{ident['name']}' (hash "
                f"{ident['hash']}, {ident['path']}; differ: {identity_differences(od, ident)}); "
                "use another --out, or --force to rebuild it"
            )
        for t, e in entries.items():
            prev = old.get("trackers", {}).get(t)
            if prev is not None and prev.get("params") != e["params"]:
                diff = differing_params(prev["params"], e["params"])
                raise BenchError(
                    f"{run}: tracker '{t}' was run with other parameters "
                    f"(differ: {', '.join(diff)}); use another --out, or --force to rebuild it"
                )
        merged_trackers = {**old.get("trackers", {}), **entries}
        merged_seqs = sorted(set(old.get("sequences", [])) | set(seq_ids))
        manifest.update(
            created=old.get("created", manifest["created"]),
            trackers=merged_trackers,
            sequences=merged_seqs,
            plugins=sorted(set(old.get("plugins", [])) | set(plugins)),
        )
    return manifest


def bench(
    dataset_root: Path,
    trackers: list[str],
    out: Path,
    split: str | None = "test",
    params: dict[str, dict[str, str]] | None = None,
    workers: int | None = None,
    scheduler: Any = None,
    plugins: list[str] | None = None,
    progress: Callable[[int, int, str], None] | None = None,
    force: bool = False,
    notify: Callable[[str], None] | None = None,
) -> BenchSummary:
    """Run every tracker on every sequence of `split` (None: all) into run folder `out`.

    One bench at a time per run folder (hsuav.lock.RunLock); a folder of another dataset or other
    parameters is refused (prepare_manifest) unless `force`, which deletes its manifest and the
    result folders of the trackers concerned first. progress(done, total, label) is called after
    every finished task; notify(line) gets what the run has to say (a stale lock taken over).
    A sequence that does not validate stops the bench with a DatasetError (module docstring).
    """
    import time
    from contextlib import closing

    from hsuav.dataset import Dataset
    from hsuav.parallel import run_tasks

    plugins = list(plugins or [])
    load_plugins(plugins)
    if not trackers:
        raise BenchError("no trackers given")
    if len(set(trackers)) != len(trackers):
        raise BenchError(f"--trackers lists a tracker twice: {','.join(trackers)}")
    params = params or {t: {} for t in trackers}
    ds = Dataset(dataset_root)
    if split is not None and not ds.index["splits"]:
        split = None  # an index without splits (e.g. a HOT import): bench the whole dataset
    seq_ids = ds.ids(split)
    if not seq_ids:
        raise BenchError(f"{dataset_root}: split {split!r} has no sequences")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with RunLock(out, f"bench {dataset_root} --trackers {','.join(trackers)}") as lock:
        if lock.took_over and notify:
            notify(f"took over a stale lock: {lock.took_over.describe()} is no longer running")
        if force:
            removed = remove_outputs(out, _run_outputs(out, trackers))
            if removed and notify:
                notify(f"--force: removed {', '.join(p.name for p in removed)} of {out}")
        manifest = prepare_manifest(
            out, Path(dataset_root), trackers, params, split, seq_ids, plugins
        )
        res.write_manifest(out, manifest)
        summary = BenchSummary(out)
        tasks = []
        for t in trackers:
            for sid in seq_ids:
                if res.has_result(out, t, sid):
                    summary.skipped.append((t, sid))
                else:
                    tasks.append(
                        (
                            str(Path(dataset_root).resolve()),
                            sid,
                            t,
                            params.get(t, {}),
                            str(out.resolve()),
                            tuple(
                                str(Path(p).resolve()) if p.endswith((".py", ".ini")) else p
                                for p in plugins
                            ),
                            lock.watch(),
                        )
                    )
        # single-threaded workers (module docstring): spawned children inherit these variables;
        # the caller's environment is restored afterwards
        saved = {var: os.environ.get(var) for var in THREAD_ENV}
        for var in THREAD_ENV:
            os.environ.setdefault(var, "1")
        total = len(tasks)
        start = time.perf_counter()
        data_error = None
        try:
            results = closing(run_tasks(bench_task, tasks, workers=workers, scheduler=scheduler))
            with results as finished:  # closing: leaving early stops handing out tasks
                for i, r in enumerate(finished, 1):
                    _, sid, t = r.args[:3]
                    if r.ok and "data_error" in r.value:
                        data_error = r.value["data_error"]
                        break
                    _record(summary, out, t, sid, r)
                    if progress:
                        progress(i, total, f"{t} {sid}")
        finally:
            for var, value in saved.items():
                if value is None:
                    os.environ.pop(var, None)
                else:
                    os.environ[var] = value
        if data_error is not None:
            raise DatasetError(
                f"{data_error} (bench stopped: a data error, not a tracker failure; "
                f"`hsuav validate --deep {dataset_root}` checks every sequence)"
            )
        summary.wall_seconds = time.perf_counter() - start
        manifest["updated"] = _now()
        res.write_manifest(out, manifest)
        return summary


def _record(summary: BenchSummary, out: Path, tracker: str, sid: str, r) -> None:
    """Add a finished task (hsuav.parallel.TaskResult) to the summary; a failure is recorded
    under <run>/<tracker>/failed/<sid>.txt."""
    if r.ok:
        summary.done.append((tracker, sid))
        summary.frames += r.value["frames"]
        summary.tracker_seconds += r.value["seconds"]
    else:
        summary.failed[(tracker, sid)] = r.error or "unknown error"
        res.write_failure(out, tracker, sid, f"{r.error}\n\n{r.traceback or ''}")


def _run_outputs(run: Path, trackers: list[str]) -> list[str]:
    """What --force deletes in a run folder: the manifest, and the result folders of the trackers
    it names and of those asked now (nothing else)."""
    names = set(trackers)
    if (run / "manifest.json").is_file():
        try:
            names |= set(res.read_manifest(run).get("trackers", {}))
        except res.ResultsError:
            pass
    from hsuav.paths import is_safe_name

    return ["manifest.json", *sorted(n for n in names if is_safe_name(n))]

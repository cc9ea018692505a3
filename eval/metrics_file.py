"""The scored run on disk: ``metrics.json`` (every number) and ``metrics_curves.json.gz`` (every
curve) side by side.

A run's full metrics document (:meth:`hsuav.eval.leaderboard.RunScores.to_dict`) is mostly
curves: the success and precision curves of every tracker overall, per background and per
attribute, and the bootstrap bands of the overall curves (21 + 51 values each under the OTB
protocol). They made a 17-tracker metrics.json 37,000 lines long. So the document is split:

- ``metrics.json``: everything but the curves - per tracker overall / per background / per
  attribute / per sequence scores, failures, the paper's numbers, the intervals and paired tests,
  the protocol's thresholds (the curves' x axes) - as readable JSON with one line per record
  (:func:`readable_json`). ``curves`` names the curves file.
- ``metrics_curves.json.gz``: the curves (keys :data:`CURVE_KEYS`) at the same paths in the
  same nesting, compact JSON, gzip with no time stamp (the same curves give the same bytes).

:func:`read_metrics` puts the two back together: the result equals the document written.
"""

from __future__ import annotations

import gzip
import json
from pathlib import Path

from hsuav.errors import InputError

METRICS_FILE = "metrics.json"
CURVES_FILE = "metrics_curves.json.gz"
CURVE_KEYS = ("success_curve", "precision_curve", "success_band", "precision_band")


class MetricsFileError(InputError):
    """A metrics.json or its curves file that cannot be read; the message names the file."""


def split_curves(doc: dict) -> tuple[dict, dict]:
    """(`doc` without its curves, the curves at the same paths). Curves sit in nested objects
    only (never inside lists)."""
    rest: dict = {}
    curves: dict = {}
    for key, value in doc.items():
        if key in CURVE_KEYS:
            curves[key] = value
        elif isinstance(value, dict):
            rest[key], sub = split_curves(value)
            if sub:
                curves[key] = sub
        else:
            rest[key] = value
    return rest, curves


def merge_curves(rest: dict, curves: dict) -> dict:
    """The inverse of :func:`split_curves` (key order: the summary's, then the curves')."""
    out = dict(rest)
    for key, value in curves.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge_curves(out[key], value)
        else:
            out[key] = value
    return out


def _scalar(v) -> bool:
    return not isinstance(v, dict | list)


def _one_line(obj) -> bool:
    """A scalar, or an object or list whose members are scalars or lists of scalars."""
    if _scalar(obj):
        return True
    members = obj.values() if isinstance(obj, dict) else obj
    return all(_scalar(v) or (isinstance(v, list) and all(map(_scalar, v))) for v in members)


def readable_json(obj, indent: int = 1, level: int = 0) -> str:
    """JSON indented by object, with each object or list whose members are scalars or lists of
    scalars on one line (a score record, a sequence's scores, an interval record, a paired
    test, a threshold list)."""
    if _one_line(obj):
        return json.dumps(obj)
    pad, inner = " " * (indent * level), " " * (indent * (level + 1))
    if isinstance(obj, dict):
        items = [
            f"{inner}{json.dumps(str(k))}: {readable_json(v, indent, level + 1)}"
            for k, v in obj.items()
        ]
        return "{\n" + ",\n".join(items) + f"\n{pad}}}"
    items = [f"{inner}{readable_json(v, indent, level + 1)}" for v in obj]
    return "[\n" + ",\n".join(items) + f"\n{pad}]"


def write_metrics(out_dir: Path, doc: dict) -> list[Path]:
    """Write `doc` as metrics.json and metrics_curves.json.gz in `out_dir`; returns both paths."""
    out_dir = Path(out_dir)
    rest, curves = split_curves(doc)
    rest["curves"] = CURVES_FILE
    paths = [out_dir / METRICS_FILE, out_dir / CURVES_FILE]
    data = json.dumps(curves, separators=(",", ":")).encode()
    paths[1].write_bytes(gzip.compress(data, compresslevel=9, mtime=0))
    paths[0].write_text(readable_json(rest) + "\n")
    return paths


def read_metrics(path: Path) -> dict:
    """The full metrics document of `path` (a metrics.json, or the folder holding it), curves
    included. A metrics.json written before the split (curves inline, no ``curves`` key) reads
    as it is."""
    path = Path(path)
    if path.is_dir():
        path = path / METRICS_FILE
    rest = _read_json(path, path.read_text if path.is_file() else None)
    name = rest.pop("curves", None)
    if name is None:
        return rest
    if not isinstance(name, str) or Path(name).name != name:
        raise MetricsFileError(f"{path}: 'curves' must name a file beside it, got {name!r}")
    cpath = path.parent / name
    if not cpath.is_file():
        raise MetricsFileError(f"{cpath}: missing (the curves of {path})")

    def unzip() -> str:
        try:
            return gzip.decompress(cpath.read_bytes()).decode()
        except (OSError, EOFError, UnicodeDecodeError) as exc:
            raise MetricsFileError(f"{cpath}: not a gzip JSON file ({exc})") from exc

    return merge_curves(rest, _read_json(cpath, unzip))


def _read_json(path: Path, read) -> dict:
    if read is None:
        raise MetricsFileError(f"{path}: no such file (score the run first: `hsuav score`)")
    try:
        doc = json.loads(read())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise MetricsFileError(f"{path}: not valid JSON ({exc})") from exc
    if not isinstance(doc, dict):
        raise MetricsFileError(f"{path}: not a JSON object")
    return doc

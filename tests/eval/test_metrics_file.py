"""metrics.json and its curves file (hsuav.eval.metrics_file): a compact summary that reads
back, with the curves, into exactly the scored run's document."""

from __future__ import annotations

import gzip
import json

import pytest

from hsuav.eval import bench as B
from hsuav.eval import leaderboard as lb
from hsuav.eval.metrics_file import (
    CURVE_KEYS,
    CURVES_FILE,
    MetricsFileError,
    read_metrics,
    readable_json,
)
from hsuav.testing.plugin import PLUGIN, make_moving_target_dataset


def _keys(obj) -> set[str]:
    if isinstance(obj, dict):
        return set(obj) | {k for v in obj.values() for k in _keys(v)}
    if isinstance(obj, list):
        return {k for v in obj for k in _keys(v)}
    return set()


def test_scored_run_writes_a_compact_summary_and_its_curves_beside_it(tmp_path):
    ds = make_moving_target_dataset(tmp_path / "ds", n_seq=3, n_frames=10)
    run = tmp_path / "run"
    B.bench(ds, ["tmpl-test"], run, workers=1, plugins=[PLUGIN])
    scores = lb.score_run(run, n_resamples=100, seed=1)
    paths = lb.write_outputs(scores)
    assert [p.name for p in paths] == [
        "metrics.json",
        "leaderboard.csv",
        "leaderboard.md",
        CURVES_FILE,
    ]
    summary = json.loads((run / "metrics.json").read_text())
    assert summary["curves"] == CURVES_FILE and not _keys(summary) & set(CURVE_KEYS)
    per_seq = summary["trackers"]["tmpl-test"]["per_sequence"]
    assert set(per_seq) == {"seq_0001", "seq_0002", "seq_0003"} and "auc" in per_seq["seq_0001"]
    assert summary["statistics"]["trackers"]["tmpl-test"]["overall"]["auc"]  # the intervals
    # one line per innermost record: a sequence's scores, an interval, a threshold list
    lines = (run / "metrics.json").read_text().splitlines()
    assert any(line.strip().startswith('"seq_0001": {"protocol": "otb"') for line in lines)
    assert any(line.strip().startswith('"overlap_thresholds": [0.0, 0.05') for line in lines)
    # summary + curves read back into exactly the document that was scored
    assert read_metrics(run) == json.loads(json.dumps(scores.to_dict()))
    curves = json.loads(gzip.decompress((run / CURVES_FILE).read_bytes()))
    assert len(curves["trackers"]["tmpl-test"]["overall"]["success_curve"]) == 21
    # the same scores give the same bytes (no time stamp in the gzip header)
    before = (run / CURVES_FILE).read_bytes()
    lb.write_outputs(scores)
    assert (run / CURVES_FILE).read_bytes() == before


def test_readable_json_and_unreadable_files(tmp_path):
    doc = {"a": {"b": [1, 2.5, None], "c": {"d": "x"}}, "e": [], "f": [{"g": 1}]}
    text = readable_json(doc)
    assert json.loads(text) == doc and '"b": [1, 2.5, null]' in text and '"c": {"d": "x"}' in text
    with pytest.raises(MetricsFileError, match="metrics.json: no such file"):
        read_metrics(tmp_path)
    (tmp_path / "metrics.json").write_text(json.dumps({"curves": CURVES_FILE}))
    with pytest.raises(MetricsFileError, match=f"{CURVES_FILE}: missing"):
        read_metrics(tmp_path)
    (tmp_path / CURVES_FILE).write_bytes(b"not gzip")
    with pytest.raises(MetricsFileError, match=f"{CURVES_FILE}: not a gzip JSON file"):
        read_metrics(tmp_path / "metrics.json")
    (tmp_path / "metrics.json").write_text(json.dumps({"curves": "../elsewhere.gz"}))
    with pytest.raises(MetricsFileError, match="must name a file beside it"):
        read_metrics(tmp_path)
    (tmp_path / "metrics.json").write_text(json.dumps({"trackers": {}}))  # before the split
    assert read_metrics(tmp_path) == {"trackers": {}}

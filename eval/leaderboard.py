"""Score a whole run (`hsuav score RUN`): metrics.json (+ metrics_curves.json.gz), leaderboard.csv,
leaderboard.md.

For every tracker of the run manifest: overall scores, per background (the sequence's
``background`` in dataset.json / meta.json), per attribute (per-frame flags of groundtruth.csv,
hsuav.groundtruth.ATTRIBUTES), per sequence, fps, failed and missing sequences. Where the paper's
trackers appear (csk, kcf, hlt, proposed) the leaderboard shows Sun et al. (2024) Table 1 beside
our numbers. Conventions (absent frames, frame 1, sequence averaging) are hsuav.eval.metrics'.
Failed and missing sequences are not averaged in (a tracker is scored on what it finished); they
are listed, and `hsuav check` fails on them.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hsuav import groundtruth as gtmod
from hsuav.eval import metrics as M
from hsuav.eval import results as res
from hsuav.eval import stats

# Sun et al., Front. Phys. 12:1341353 (2024), Table 1: (CLE px, DP@20 %, AUC).
PAPER_TABLE1: dict[str, tuple[float, float, float]] = {
    "csk": (48.6, 45.0, 0.434),
    "kcf": (47.1, 48.5, 0.457),
    "hlt": (12.3, 75.4, 0.688),
    "proposed": (8.1, 80.2, 0.702),
}
PAPER_REF = "Sun et al., Front. Phys. 12:1341353 (2024), Table 1"


@dataclass
class SequenceInfo:
    """What scoring needs from one dataset sequence: GT boxes, attribute flags, background."""

    seq_id: str
    gt: np.ndarray  # (T, 4), absent frames zero boxes
    absent: np.ndarray  # (T,) bool
    attributes: dict[str, np.ndarray]
    background: str

    @property
    def n_frames(self) -> int:
        return len(self.gt)

    @property
    def gt_scored(self) -> np.ndarray:
        """GT with absent frames as NaN rows, so metrics' presence test sees absent=1 too."""
        return gtmod.nan_absent(self.gt, self.absent)


@dataclass
class TrackerScores:
    tracker: str
    overall: M.Summary
    per_background: dict[str, M.Summary]
    per_attribute: dict[str, M.Summary]
    per_sequence: dict[str, M.Summary]
    failed: dict[str, str] = field(default_factory=dict)
    missing: list[str] = field(default_factory=list)
    # per-sequence scores on each attribute's frames, for the intervals (hsuav.eval.stats)
    attribute_sequences: dict[str, M.SequenceScores] = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {
            "overall": self.overall.to_dict(curves=True),
            "per_background": {k: v.to_dict(curves=True) for k, v in self.per_background.items()},
            "per_attribute": {k: v.to_dict(curves=True) for k, v in self.per_attribute.items()},
            "per_sequence": {k: v.to_dict() for k, v in self.per_sequence.items()},
            "failed": self.failed,
            "missing": self.missing,
            "paper_table1": _paper(self.tracker),
        }


@dataclass
class RunScores:
    run: Path
    protocol: M.Protocol
    dataset: dict
    sequences: list[str]
    trackers: dict[str, TrackerScores]
    backgrounds: dict[str, str]  # seq -> background
    statistics: stats.RunStatistics | None = None  # bootstrap intervals and paired tests

    def to_dict(self) -> dict:
        return {
            "run": str(self.run),
            "protocol": self.protocol.name,
            "protocol_description": self.protocol.description,
            "overlap_thresholds": self.protocol.overlap_thresholds.tolist(),
            "error_thresholds_px": self.protocol.error_thresholds.tolist(),
            "dataset": self.dataset,
            "sequences": self.sequences,
            "backgrounds": self.backgrounds,
            "trackers": {k: v.to_dict() for k, v in self.trackers.items()},
            "statistics": self.statistics.to_dict() if self.statistics else None,
        }


def _paper(tracker: str) -> dict | None:
    p = PAPER_TABLE1.get(tracker)
    return (
        None if p is None else {"cle_px": p[0], "dp20_pct": p[1], "auc": p[2], "source": PAPER_REF}
    )


def load_sequence_info(dataset_root: Path, seq_ids: list[str]) -> dict[str, SequenceInfo]:
    from hsuav.dataset import Dataset

    ds = Dataset(dataset_root)
    bg = {e["id"]: e.get("background") for e in ds.index["sequences"]}
    out = {}
    for sid in seq_ids:
        seq = ds.sequence(sid)
        gt = seq.groundtruth
        out[sid] = SequenceInfo(
            sid,
            gtmod.boxes(gt),
            gt["absent"].to_numpy() != 0,
            {a: gt[a].to_numpy() != 0 for a in gtmod.ATTRIBUTES},
            str(bg.get(sid) or seq.meta.get("background", "unknown")),
        )
    return out


def resolve_dataset(run: Path, dataset: Path | None) -> tuple[dict, Path]:
    """The run's manifest and the dataset to score against; refuses a run of another dataset."""
    from hsuav.dataset import dataset_identity, same_dataset

    manifest = res.read_manifest(run)
    if "dataset" not in manifest:
        raise res.ResultsError(f"{run / 'manifest.json'}: no 'dataset' entry")
    root = Path(dataset) if dataset is not None else Path(manifest["dataset"]["path"])
    ident = dataset_identity(root)
    if not same_dataset(manifest["dataset"], ident):
        md = manifest["dataset"]
        raise res.ResultsError(
            f"{run}: the run was made on dataset '{md.get('name')}' (hash "
            f"{md.get('hash')}), but {root} is '{ident['name']}' (hash "
            f"{ident['hash']})"
        )
    return manifest, root


def score_tracker(
    run: Path,
    tracker: str,
    infos: dict[str, SequenceInfo],
    seq_ids: list[str],
    protocol: M.Protocol,
) -> TrackerScores:
    """Read a tracker's results and score them, vectorised over all its sequences."""
    preds, gts, lengths, done, times, failed, missing = [], [], [], [], [], {}, []
    # fps counts update frames only: drop each sequence's frames up to its initialisation frame
    tracked_times = []
    for sid in seq_ids:
        info = infos[sid]
        if res.has_result(run, tracker, sid):
            boxes, t = res.read_result(run, tracker, sid, info.n_frames)
            preds.append(boxes)
            gts.append(info.gt_scored)
            lengths.append(info.n_frames)
            times.append(t)
            tracked_times.append(t[M.init_frame(info.gt_scored) + 1 :])
            done.append(sid)
        elif (err := res.read_failure(run, tracker, sid)) is not None:
            failed[sid] = err.splitlines()[0]
        else:
            missing.append(sid)
    if not done:
        empty = M.sequence_scores(
            M.frame_errors(np.zeros((0, 4)), np.zeros((0, 4)), [], protocol), protocol
        ).summary()
        return TrackerScores(tracker, empty, {}, {}, {}, failed, missing)
    fe = M.frame_errors(np.concatenate(preds), np.concatenate(gts), np.array(lengths), protocol)
    ss = M.sequence_scores(fe, protocol)
    overall = ss.summary()
    overall.fps = M.fps(np.concatenate([[0.0], *tracked_times]))
    per_seq = {}
    for i, sid in enumerate(done):
        s = ss.summary(np.array([i]))
        s.fps = M.fps(np.concatenate([[0.0], tracked_times[i]]))
        per_seq[sid] = s
    per_bg = {}
    bgs = np.array([infos[s].background for s in done])
    for b in sorted(set(bgs)):
        s = ss.summary(bgs == b)
        s.fps = M.fps(
            np.concatenate([[0.0], *(tracked_times[i] for i in np.flatnonzero(bgs == b))])
        )
        per_bg[b] = s
    per_attr, attr_seq = {}, {}
    for a in next(iter(infos.values())).attributes:
        flags = np.concatenate([infos[s].attributes[a] for s in done])
        if (flags & fe.present).any():
            attr_seq[a] = M.sequence_scores(fe, protocol, subset=flags)
            per_attr[a] = attr_seq[a].summary()
    return TrackerScores(tracker, overall, per_bg, per_attr, per_seq, failed, missing, attr_seq)


def score_run(
    run: Path,
    dataset: Path | None = None,
    protocol: str = "otb",
    n_resamples: int = stats.DEFAULT_RESAMPLES,
    seed: int = stats.DEFAULT_SEED,
) -> RunScores:
    """Score every tracker of a run; intervals and paired tests from `n_resamples` bootstrap
    resamples of the sequences (seeded: the same run gives the same intervals)."""
    run = Path(run)
    proto = M.get_protocol(protocol)
    manifest, root = resolve_dataset(run, dataset)
    seq_ids = list(manifest.get("sequences") or [])
    trackers = list(manifest.get("trackers") or {})
    for t in res.trackers_in_run(run):
        if t not in trackers:
            trackers.append(t)
    if not trackers:
        raise res.ResultsError(f"{run}: no tracker results")
    infos = load_sequence_info(root, seq_ids)
    scores = {t: score_tracker(run, t, infos, seq_ids, proto) for t in trackers}
    out = RunScores(
        run,
        proto,
        manifest["dataset"],
        seq_ids,
        scores,
        {s: i.background for s, i in infos.items()},
    )
    out.statistics = stats.run_statistics(out, n_resamples, seed=seed)
    return out


# --------------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------------


def _f(v: float, fmt: str) -> str:
    if v is None or (isinstance(v, float) and np.isnan(v)):
        return "-"
    if isinstance(v, float) and np.isinf(v):
        return "inf"
    return format(v, fmt)


CSV_COLUMNS = (
    "tracker",
    "group",
    "subset",
    "n_sequences",
    "n_frames",
    "cle_px",
    "dp20_pct",
    "auc",
    "norm_precision",
    "fps",
    "paper_cle_px",
    "paper_dp20_pct",
    "paper_auc",
    # 95 % bootstrap intervals over sequences (hsuav.eval.stats), empty without statistics
    "auc_ci_lo",
    "auc_ci_hi",
    "dp20_ci_lo_pct",
    "dp20_ci_hi_pct",
    "cle_ci_lo_px",
    "cle_ci_hi_px",
)


def leaderboard_rows(scores: RunScores) -> list[dict]:
    """Long-format rows: one per tracker x (overall | background | attribute)."""
    rows = []
    for t, ts in scores.trackers.items():
        paper = PAPER_TABLE1.get(t)
        groups = [("overall", "all", ts.overall)]
        groups += [("background", k, v) for k, v in ts.per_background.items()]
        groups += [("attribute", k, v) for k, v in ts.per_attribute.items()]
        for group, subset, s in groups:
            rows.append(
                {
                    "tracker": t,
                    "group": group,
                    "subset": subset,
                    "n_sequences": s.n_sequences,
                    "n_frames": s.n_frames,
                    "cle_px": s.cle,
                    "dp20_pct": 100 * s.dp,
                    "auc": s.auc,
                    "norm_precision": s.np_auc,
                    "fps": s.fps,
                    "paper_cle_px": paper[0] if paper and group == "overall" else None,
                    "paper_dp20_pct": paper[1] if paper and group == "overall" else None,
                    "paper_auc": paper[2] if paper and group == "overall" else None,
                    **_ci_columns(scores, t, group, subset),
                }
            )
    return rows


def _ci_columns(scores: RunScores, tracker: str, group: str, subset: str) -> dict:
    gi = scores.statistics.group(tracker, group, subset) if scores.statistics else None
    if gi is None:
        return {k: None for k in CSV_COLUMNS if "_ci_" in k}
    return {
        "auc_ci_lo": gi.auc[0],
        "auc_ci_hi": gi.auc[1],
        "dp20_ci_lo_pct": 100 * gi.dp[0],
        "dp20_ci_hi_pct": 100 * gi.dp[1],
        "cle_ci_lo_px": gi.cle[0],
        "cle_ci_hi_px": gi.cle[1],
    }


def _ci(scores: RunScores, tracker: str, group: str, subset: str, attr: str):
    """(lo, hi) of one number's interval, or None (no statistics, or no such group)."""
    gi = scores.statistics.group(tracker, group, subset) if scores.statistics else None
    return None if gi is None else getattr(gi, attr)


def to_csv(scores: RunScores) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in leaderboard_rows(scores):
        w.writerow(
            {
                k: ("" if v is None else (f"{v:.6g}" if isinstance(v, float) else v))
                for k, v in r.items()
            }
        )
    return buf.getvalue()


def ranked(scores: RunScores) -> list[str]:
    """Trackers by overall AUC, best first (NaN last)."""
    return sorted(
        scores.trackers, key=lambda t: -np.nan_to_num(scores.trackers[t].overall.auc, nan=-1.0)
    )


def overall_table(scores: RunScores) -> tuple[list[str], list[list[str]]]:
    """Header and rows of the overall leaderboard (ours, and the paper's Table 1 beside)."""
    ci = " [95 % CI]" if scores.statistics else ""
    head = ["tracker", f"CLE px{ci}", f"DP@20 %{ci}", f"AUC{ci}", "NP", "fps", "sequences"]
    with_paper = any(t in PAPER_TABLE1 for t in scores.trackers)
    if with_paper:  # the paper's Table 1 beside ours, only where its trackers appear
        head += ["paper CLE px", "paper DP@20 %", "paper AUC"]
    rows = []
    for t in ranked(scores):
        s = scores.trackers[t]
        o = s.overall
        p = PAPER_TABLE1.get(t)
        n = f"{o.n_sequences}/{len(scores.sequences)}"
        if s.failed:
            n += f" ({len(s.failed)} failed)"
        if s.missing:
            n += f" ({len(s.missing)} missing)"
        row = [
            t,
            stats.fmt_interval(o.cle, _ci(scores, t, "overall", "all", "cle"), ".1f"),
            stats.fmt_interval(o.dp, _ci(scores, t, "overall", "all", "dp"), ".1f", 100),
            stats.fmt_interval(o.auc, _ci(scores, t, "overall", "all", "auc"), ".3f"),
            _f(o.np_auc, ".3f"),
            _f(o.fps, ".1f"),
            n,
        ]
        if with_paper:
            row += [f"{p[0]:.1f}", f"{p[1]:.1f}", f"{p[2]:.3f}"] if p else ["", "", ""]
        rows.append(row)
    return head, rows


def breakdown_table(scores: RunScores, kind: str) -> tuple[list[str], list[list[str]]]:
    """AUC / DP@20 % per background or attribute (kind = 'background' | 'attribute'); the
    header gives each group's number of sequences."""
    attr = "per_background" if kind == "background" else "per_attribute"
    keys = sorted({k for ts in scores.trackers.values() for k in getattr(ts, attr)})
    # header "FM (3)": the number of sequences that have the background / flagged frames
    n_seq = {
        k: max(
            getattr(ts, attr)[k].n_sequences
            for ts in scores.trackers.values()
            if k in getattr(ts, attr)
        )
        for k in keys
    }
    head = ["tracker", *(f"{k} ({n_seq[k]})" for k in keys)]
    rows = []
    for t in ranked(scores):
        d = getattr(scores.trackers[t], attr)
        rows.append(
            [
                t,
                *(
                    stats.fmt_interval(d[k].auc, _ci(scores, t, kind, k, "auc"), ".3f")
                    + " / "
                    + stats.fmt_interval(d[k].dp, _ci(scores, t, kind, k, "dp"), ".1f", 100)
                    if k in d
                    else "-"
                    for k in keys
                ),
            ]
        )
    return head, rows


def _md(head: list[str], rows: list[list[str]]) -> str:
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out) + "\n"


def to_markdown(scores: RunScores) -> str:
    d = scores.dataset
    parts = [
        f"# Leaderboard: {scores.run.name}\n\n",
        f"Dataset `{d.get('name')}` (hash {d.get('hash')}), {len(scores.sequences)} sequences; "
        f"protocol `{scores.protocol.name}` ({scores.protocol.description}). Absent "
        f"ground-truth frames are excluded from every metric; scores are sequence means. "
        f"Paper columns: {PAPER_REF} (their dataset, not this one).\n\n",
        "## Overall\n\n",
        _md(*overall_table(scores)),
        "\n## Per background (AUC / DP@20 %)\n\n",
        _md(*breakdown_table(scores, "background")),
        "\n## Per attribute (AUC / DP@20 %)\n\n",
        _md(*breakdown_table(scores, "attribute")),
    ]
    if scores.statistics:
        st = scores.statistics
        parts += [
            "\n## Is the difference more than noise? (paired tests)\n\n",
            f"Intervals: {100 * st.level:g} % {st.method}; {st.n_resamples} resamples, seed "
            f"{st.seed}. A pair is separated on a metric when its Holm-adjusted p < "
            f"{stats.ALPHA:g}.\n\n",
            _md(*stats.pairwise_table(st, ranked(scores))),
        ]
    problems = [(t, s) for t, s in scores.trackers.items() if s.failed or s.missing]
    if problems:
        parts.append("\n## Failed and missing sequences\n\n")
        for t, s in problems:
            for sid, err in s.failed.items():
                parts.append(f"- {t} / {sid}: failed: {err}\n")
            for sid in s.missing:
                parts.append(f"- {t} / {sid}: missing\n")
    return "".join(parts)


def write_outputs(scores: RunScores, out_dir: Path | None = None) -> list[Path]:
    """metrics.json, leaderboard.csv, leaderboard.md and metrics_curves.json.gz (the curves of
    metrics.json, hsuav.eval.metrics_file) in `out_dir` (default: the run folder)."""
    from hsuav.eval.metrics_file import write_metrics

    out_dir = Path(out_dir or scores.run)
    out_dir.mkdir(parents=True, exist_ok=True)
    metrics, curves = write_metrics(out_dir, scores.to_dict())
    paths = [metrics, out_dir / "leaderboard.csv", out_dir / "leaderboard.md"]
    paths[1].write_text(to_csv(scores))
    paths[2].write_text(to_markdown(scores))
    return [*paths, curves]

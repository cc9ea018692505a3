"""The paper's experiment as one resumable job (`hsuav reproduce`, and `hsuav demo` on the demo
config): render what is missing, run the trackers, score with the OTB and HOT protocols, write
the report, and optionally export the committed tables (results/paper/).

One reproduction folder holds one dataset and one parameter set per tracker::

    RUN/reproduction.json   what was asked: config and its hash, split, filters, trackers and
                            their full parameters, dataset identity, generator version
    RUN/dataset/            the rendered dataset (hsuav generate; resumable)
    RUN/run/                tracker results, OTB/got10k layout (hsuav bench; resumable)
    RUN/report/             the HTML report, OTB protocol (index.html, metrics.json, plots)
    RUN/hot_protocol/       metrics.json, leaderboard.csv/.md under the HOT protocol
                            (each metrics.json with its curves, metrics_curves.json.gz)

Before anything is rendered the folder is checked (`preflight`): a dataset of another config, or
tracker results made with other parameters, are refused with one line; nothing is mixed.
The orchestration with progress displays lives in hsuav/cli/reproduce.py; this module holds the
decisions and the outputs.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from pathlib import Path

from hsuav.errors import InputError

RECORD_FORMAT = "hsuav-reproduction"
# The paper's comparison (Sun et al. 2024, Table 1) and the DSST variant of KCF that the proposed
# tracker builds on: what `hsuav demo` runs.
PAPER_TRACKERS = ("csk", "kcf", "kcf-dsst", "hlt", "proposed")
PROTOCOLS = ("otb", "hot")


class ReproduceError(InputError):
    """A reproduction folder that holds something else, or a request that cannot be met."""


class Layout:
    """The folders of one reproduction (module docstring)."""

    def __init__(self, root: Path | str) -> None:
        self.root = Path(root)
        self.record = self.root / "reproduction.json"
        self.dataset = self.root / "dataset"
        self.run = self.root / "run"
        self.report = self.root / "report"
        self.hot = self.root / "hot_protocol"


def available(trackers: list[str]) -> tuple[list[str], list[str]]:
    """(registered, missing) among `trackers`, order kept."""
    from hsuav.trackers.base import names

    have = set(names())
    return [t for t in trackers if t in have], [t for t in trackers if t not in have]


def default_trackers() -> list[str]:
    """Every built-in tracker: the paper's four, kcf-dsst, the proposed tracker's and HLT's
    ablations, the OpenCV peers (plugins are left out: name them with --trackers)."""
    from hsuav.trackers.base import names, origin

    built_in = [t for t in names() if origin(t) == "built-in"]
    first = [t for t in PAPER_TRACKERS if t in built_in]
    return first + [t for t in built_in if t not in first]


def chosen_sequences(
    plans: list, split: str | None, backgrounds: list[str] | None, limit_frames: int | None
) -> list[str]:
    """Sequence ids to render: the plans of `split` and `backgrounds` (None: all), and with
    `limit_frames` the first whole sequences of each background, in plan order, whose frames add
    up to at most that many (every background represented; the same ids whatever is already
    rendered, so a rerun resumes and a larger limit adds to it)."""
    from hsuav.generator.planner import limit_frames as first_frames
    from hsuav.generator.planner import select

    chosen = select(plans, [split] if split else None, backgrounds)
    if limit_frames is None:
        return [p.id for p in chosen]
    out = []
    for bg in dict.fromkeys(p.background for p in chosen):
        out += [p.id for p in first_frames([p for p in chosen if p.background == bg], limit_frames)]
    return out


def _read_json(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ReproduceError(f"{path}: not readable JSON ({exc})") from exc


def preflight(
    layout: Layout,
    config: str,
    dataset_name: str,
    config_hash: str,
    tracker_entries: dict[str, dict],
) -> None:
    """Refuse a folder that holds another dataset or results of other tracker parameters.

    tracker_entries: hsuav.eval.bench.tracker_entries(...) of this request ({name: {"params":
    {...}, ...}}). Raises ReproduceError with one line naming the file and the difference.
    """
    from hsuav.eval.bench import differing_params
    from hsuav.generator.output_version import FIELD, OUTPUT_VERSION, describe

    root = layout.root
    if (root / "dataset.json").is_file() or (root / "manifest.json").is_file():
        what = "a dataset" if (root / "dataset.json").is_file() else "a bench run"
        raise ReproduceError(
            f"{root}: holds {what} itself, not a reproduction; give a new or empty --out folder"
        )
    index = layout.dataset / "dataset.json"
    if index.is_file():
        d = _read_json(index)
        if d.get("config_hash") != config_hash or d.get("name") != dataset_name:
            raise ReproduceError(
                f"{layout.dataset}: holds dataset '{d.get('name')}' (config hash "
                f"{d.get('config_hash')}), not '{dataset_name}' (config hash {config_hash}) from "
                f"{config}; use another --out"
            )
        if d.get("sequences") and d.get(FIELD) != OUTPUT_VERSION:
            raise ReproduceError(
                f"{layout.dataset}: holds '{dataset_name}' rendered by generator output "
                f"{describe(d.get(FIELD))}, this generator renders version {OUTPUT_VERSION} "
                "(frames or ground truth differ for the same config); use another --out"
            )
    manifest = layout.run / "manifest.json"
    if manifest.is_file():
        m = _read_json(manifest)
        md = m.get("dataset", {})
        if md.get("config_hash") not in (None, config_hash) or md.get("name") != dataset_name:
            raise ReproduceError(
                f"{manifest}: results of dataset '{md.get('name')}' (config hash "
                f"{md.get('config_hash')}), not '{dataset_name}' ({config_hash}); use another --out"
            )
        if md.get("hash") and md.get(FIELD) != OUTPUT_VERSION:
            raise ReproduceError(
                f"{manifest}: results on '{dataset_name}' rendered by generator output "
                f"{describe(md.get(FIELD))}, not version {OUTPUT_VERSION} (this generator's); "
                "use another --out"
            )
        for t, e in tracker_entries.items():
            prev = (m.get("trackers") or {}).get(t)
            if prev is not None and prev.get("params") != e["params"]:
                diff = differing_params(prev["params"], e["params"])
                raise ReproduceError(
                    f"{manifest}: tracker '{t}' was run with other parameters (differ: "
                    f"{', '.join(diff)}); use another --out"
                )


def adopt_grown_dataset(layout: Layout) -> bool:
    """After more of the same config was rendered, let the run folder's manifest name the grown
    dataset, so bench resumes instead of refusing it. Safe because sequences are deterministic
    per config: same config hash, and every sequence the run knows is still there with the same
    frame count, so its results stay valid. Returns whether the manifest was updated."""
    from hsuav.dataset import Dataset, dataset_identity
    from hsuav.eval import results as res

    path = layout.run / "manifest.json"
    if not path.is_file() or not (layout.dataset / "dataset.json").is_file():
        return False
    m = res.read_manifest(layout.run)
    ident = dataset_identity(layout.dataset)
    old = m.get("dataset", {})
    if old.get("hash") == ident["hash"]:
        return False
    same = ("name", "config_hash", "generator_output_version")
    if any(old.get(k) != ident[k] for k in same):
        return False  # not the same config or rendering: bench refuses it with its own message
    frames = {e["id"]: int(e.get("frames", 0)) for e in Dataset(layout.dataset).index["sequences"]}
    if any(s not in frames for s in m.get("sequences", [])):
        return False
    m["dataset"] = ident
    res.write_manifest(layout.run, m)
    return True


def write_record(layout: Layout, record: dict) -> Path:
    """reproduction.json, written through a temporary name (never half-written)."""
    layout.root.mkdir(parents=True, exist_ok=True)
    tmp = layout.record.with_suffix(".json.tmp")
    tmp.write_text(json.dumps({"format": RECORD_FORMAT, **record}, indent=1, sort_keys=True) + "\n")
    tmp.replace(layout.record)
    return layout.record


@dataclass
class Outcome:
    """What scoring wrote: the OTB scores (with statistics), the HOT scores, the files."""

    otb: object  # hsuav.eval.leaderboard.RunScores
    hot: object
    index: Path  # the report's index.html
    files: dict[str, Path]


def score_and_report(layout: Layout, n_resamples: int, seed: int, progress=None) -> Outcome:
    """Score the run with both protocols; the OTB report (plots, tables, pages) and the HOT
    tables. progress(label) is called before each step."""
    from hsuav.eval import leaderboard as lb
    from hsuav.eval.report import write_report

    say = progress or (lambda _label: None)
    say("scoring (OTB protocol, bootstrap intervals)")
    otb = lb.score_run(layout.run, layout.dataset, "otb", n_resamples=n_resamples, seed=seed)
    say("writing the report (plots, frame strips, animations)")
    index = write_report(otb, layout.dataset, layout.report)
    say("scoring (HOT protocol)")
    hot = lb.score_run(layout.run, layout.dataset, "hot", n_resamples=n_resamples, seed=seed)
    hot_files = lb.write_outputs(hot, layout.hot)
    files = {
        "report": index,
        "leaderboard (OTB)": layout.report / "leaderboard.md",
        "metrics (OTB)": layout.report / "metrics.json",
        "leaderboard (HOT)": hot_files[2],
        "precision plot": layout.report / "plots" / "precision_overall.png",
        "success plot": layout.report / "plots" / "success_overall.png",
        "tracker results": layout.run,
        "dataset": layout.dataset,
    }
    return Outcome(otb, hot, index, files)


def export_tables(layout: Layout, dest: Path, scores=None) -> list[Path]:
    """Copy the committed outcome to `dest` (results/paper/): leaderboard.md/.csv and
    metrics.json with its metrics_curves.json.gz of both protocols, the overall/per-background/
    per-attribute plots (PNG and SVG), per-background and per-attribute tables, and the dataset
    identity with the generator version (dataset.json). Replaces what `dest` held, through a
    temporary folder."""
    from hsuav.dataset import dataset_identity
    from hsuav.eval.metrics_file import CURVES_FILE, METRICS_FILE

    dest = Path(dest)
    tmp = dest.with_name(dest.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    (tmp / "plots").mkdir(parents=True)
    (tmp / "hot").mkdir()
    for name in ("leaderboard.md", "leaderboard.csv", METRICS_FILE, CURVES_FILE):
        shutil.copy2(layout.report / name, tmp / name)
        shutil.copy2(layout.hot / name, tmp / "hot" / name)
    for p in sorted((layout.report / "plots").glob("*")):
        if p.suffix in (".png", ".svg"):
            shutil.copy2(p, tmp / "plots" / p.name)
    _breakdown_tables(tmp / "leaderboard.csv", tmp)
    (tmp / "sequences.csv").write_text(sequence_summary(layout.dataset))
    if scores is not None:
        (tmp / "comparison.md").write_text(paper_comparison(scores))
    ident = dataset_identity(layout.dataset)
    ident.pop("path", None)  # machine-specific
    record = _read_json(layout.record) if layout.record.is_file() else {}
    (tmp / "dataset.json").write_text(
        json.dumps({"dataset": ident, "reproduction": record}, indent=1, sort_keys=True) + "\n"
    )
    if dest.exists():
        shutil.rmtree(dest)
    tmp.replace(dest)
    return sorted(p for p in dest.rglob("*") if p.is_file())


ATTRIBUTE_COLUMNS = ("OCC", "OV", "FM", "SV", "IV", "BC", "CM")
SUMMARY_COLUMNS = (
    "sequence",
    "background",
    "frames",
    "absent_pct",
    "target_w_px_median",
    "target_h_px_median",
    "target_area_px_median",
    "speed_px_median",
    "speed_px_max",
    # percent of the frames with the target present: the frames the leaderboard scores an
    # attribute on (hsuav.eval.leaderboard: flags & present)
    *(f"{a}_pct_present" for a in ATTRIBUTE_COLUMNS),
)


def sequence_summary(dataset: Path) -> str:
    """CSV, one row per sequence (:func:`summary_row`), of what makes a sequence hard, from its
    groundtruth.csv."""
    from hsuav.dataset import Dataset

    ds = Dataset(dataset)
    bg = {e["id"]: e.get("background", "") for e in ds.index["sequences"]}
    rows = [
        summary_row(sid, str(bg.get(sid, "")), ds.sequence(sid).groundtruth) for sid in ds.ids()
    ]
    return "\n".join([",".join(SUMMARY_COLUMNS), *(",".join(r) for r in rows)]) + "\n"


def summary_row(sid: str, background: str, g) -> list[str]:
    """One sequences.csv row (SUMMARY_COLUMNS) from a groundtruth table `g` (pandas, the dataset
    contract's columns): the share of absent frames, the visible box's median width, height and
    area in px (present frames), the target's image speed (px/frame, median and max, present
    frames) and the share of present frames with each attribute flag (``<A>_pct_present``:
    percent of the frames with the target in view, the frames the leaderboard scores attribute
    A on; an absent frame's flags are not counted). Percentages and medians to one decimal."""
    import numpy as np

    present = g["absent"].to_numpy() == 0
    w, h = g["w"].to_numpy()[present], g["h"].to_numpy()[present]
    speed = g["speed_px"].to_numpy()[present]

    def med(v):
        return f"{np.median(v):.1f}" if len(v) else ""

    row = [sid, background, str(len(g)), f"{100 * (~present).mean():.1f}"]
    row += [med(w), med(h), med(w * h), med(speed), f"{speed.max():.1f}" if len(speed) else ""]
    row += [
        f"{100 * (g[a].to_numpy()[present] != 0).mean():.1f}" if present.any() else ""
        for a in ATTRIBUTE_COLUMNS
    ]
    return row


def _breakdown_tables(csv_path: Path, out: Path) -> None:
    """per_background.csv and per_attribute.csv: the long leaderboard's rows of each group."""
    lines = csv_path.read_text().splitlines()
    head, rows = lines[0], lines[1:]
    col = head.split(",").index("group")
    for group, name in (("background", "per_background.csv"), ("attribute", "per_attribute.csv")):
        keep = [r for r in rows if r.split(",")[col] == group]
        (out / name).write_text("\n".join([head, *keep]) + "\n")


def paper_comparison(scores) -> str:
    """Markdown: the paper's Table 1 beside ours, row by row (CLE, DP@20, AUC with our 95 %
    intervals), the two rankings by AUC, and each paper tracker pair's paired test on our data."""
    from hsuav.eval import leaderboard as lb
    from hsuav.eval import stats

    st = scores.statistics
    ours = [t for t in lb.ranked(scores) if t in lb.PAPER_TABLE1]
    paper_rank = sorted(lb.PAPER_TABLE1, key=lambda t: -lb.PAPER_TABLE1[t][2])
    head = ["tracker", "paper CLE px", "our CLE px", "paper DP@20 %", "our DP@20 %"]
    head += ["paper AUC", "our AUC", "paper rank", "our rank"]
    rows = []
    for t in paper_rank:
        p = lb.PAPER_TABLE1[t]
        if t not in scores.trackers or scores.trackers[t].overall.n_sequences == 0:
            rows.append([t, f"{p[0]:.1f}", "-", f"{p[1]:.1f}", "-", f"{p[2]:.3f}", "-"])
            rows[-1] += [str(paper_rank.index(t) + 1), "-"]
            continue
        o, gi = scores.trackers[t].overall, st.overall.get(t) if st else None
        rows.append(
            [
                t,
                f"{p[0]:.1f}",
                stats.fmt_interval(o.cle, gi.cle if gi else None, ".1f"),
                f"{p[1]:.1f}",
                stats.fmt_interval(o.dp, gi.dp if gi else None, ".1f", 100),
                f"{p[2]:.3f}",
                stats.fmt_interval(o.auc, gi.auc if gi else None, ".3f"),
                str(paper_rank.index(t) + 1),
                str(ours.index(t) + 1),
            ]
        )
    out = [
        f"Paper: {lb.PAPER_REF} (their data). Ours: dataset `{scores.dataset.get('name')}` "
        f"(hash {scores.dataset.get('hash')}), {len(scores.sequences)} sequences, protocol "
        f"`{scores.protocol.name}`; brackets are 95 % bootstrap intervals over sequences.\n\n",
        lb._md(head, rows),
    ]
    if st is not None and len(ours) > 1:
        out.append("\nPaired tests among the paper's trackers on our data (a ranked above b):\n\n")
        out.append(lb._md(*stats.pairwise_table(st, ours)))
    return "".join(out)


def short_table(scores) -> tuple[list[str], list[list[str]]]:
    """The terminal leaderboard: ranked, ours with intervals, and the paper's Table 1 beside."""
    from hsuav.eval import leaderboard as lb
    from hsuav.eval import stats

    head = ["tracker", "AUC [95 % CI]", "DP@20 %", "CLE px", "fps", "paper AUC / DP / CLE"]
    rows = []
    st = scores.statistics
    for t in lb.ranked(scores):
        o = scores.trackers[t].overall
        gi = st.overall.get(t) if st else None
        p = lb.PAPER_TABLE1.get(t)
        rows.append(
            [
                t,
                stats.fmt_interval(o.auc, gi.auc if gi else None, ".3f"),
                stats.fmt_interval(o.dp, None, ".1f", 100),
                stats.fmt_interval(o.cle, None, ".1f"),
                stats.fmt_interval(o.fps, None, ".1f"),
                f"{p[2]:.3f} / {p[1]:.1f} / {p[0]:.1f}" if p else "",
            ]
        )
    return head, rows

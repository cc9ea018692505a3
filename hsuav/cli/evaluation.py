"""Evaluation commands: track, bench, score, check, report (hsuav.eval; docs/evaluation.md)."""

from __future__ import annotations

import json
from pathlib import Path

import typer
from rich.table import Table

from hsuav.cli.common import app, console, fail


def _print_summary(title: str, s) -> None:
    table = Table(title=title)
    for col in ("CLE px", "DP@20 %", "AUC", "NP", "fps", "frames scored"):
        table.add_column(col, justify="right")
    table.add_row(
        f"{s.cle:.2f}",
        f"{100 * s.dp:.1f}",
        f"{s.auc:.3f}",
        f"{s.np_auc:.3f}",
        "-" if s.fps != s.fps else f"{s.fps:.1f}",
        str(s.n_frames),
    )
    console.print(table)


@app.command()
def track(
    tracker: str = typer.Argument(..., help="registered tracker name (e.g. kcf)"),
    dataset: Path = typer.Argument(..., help="dataset folder"),
    seq: str = typer.Option(..., "--seq", help="sequence id"),
    out: Path = typer.Option(..., "--out", help="run folder to write results into"),
    param: list[str] = typer.Option(
        None, "--param", help="tracker parameter name=value (repeatable)"
    ),
    plugin: list[str] = typer.Option(
        None, "--plugin", help="module or .py file that registers extra trackers"
    ),
    protocol: str = typer.Option("otb", help="otb | hot"),
) -> None:
    """Run one tracker on one sequence: result files (boxes, per-frame times) and CLE/DP/AUC."""
    from hsuav.dataset import Dataset
    from hsuav.eval import bench as B
    from hsuav.eval import metrics as M
    from hsuav.eval import results as res
    from hsuav.lock import RunLock
    from hsuav.trackers.base import parse_overrides

    plugins = [str(Path(p).resolve()) if p.endswith(".py") else p for p in plugin or []]
    B.load_plugins(plugins)
    overrides = parse_overrides(param)
    M.get_protocol(protocol)
    sequence = Dataset(dataset).sequence(seq)
    with RunLock(out, f"track {tracker} {dataset} --seq {seq}"):
        manifest = B.prepare_manifest(
            out, dataset, [tracker], {tracker: overrides}, None, [seq], plugins
        )
        done = B.run_task(str(dataset), seq, tracker, overrides, str(out), tuple(plugins))
        res.write_manifest(out, manifest)
    boxes, times = res.read_result(out, tracker, seq, sequence.n_frames)
    console.print(
        f"wrote {res.boxes_path(out, tracker, seq)} ({done['frames']} frames, "
        f"initialised on frame {done['init_frame']})"
    )
    from hsuav import groundtruth as gtmod

    gt = sequence.groundtruth
    gt_boxes = gtmod.scored_boxes(gt)
    if (gt["absent"].to_numpy() == 0).sum() > 0:
        s = M.score(boxes, gt_boxes, protocol, times)
        _print_summary(f"{tracker} on {seq} ({protocol})", s)


@app.command()
def bench(
    dataset: Path = typer.Argument(..., help="dataset folder (generated or `hsuav import hot`)"),
    trackers: str = typer.Option(..., "--trackers", help="comma-separated tracker names"),
    out: Path = typer.Option(..., "--out", help="run folder (resumable)"),
    split: str = typer.Option("test", help="dataset split ('all' for every sequence)"),
    scheduler: str = typer.Option(None, help="Dask scheduler address, e.g. tcp://host:8786"),
    workers: int = typer.Option(None, min=1, help="local worker processes (default: CPUs)"),
    param: list[str] = typer.Option(None, "--param", help="tracker.name=value (repeatable)"),
    plugin: list[str] = typer.Option(
        None, "--plugin", help="module or .py file that registers extra trackers"
    ),
    force: bool = typer.Option(
        False, "--force", help="delete this run folder's manifest and results of these trackers"
    ),
) -> None:
    """Every tracker on every sequence, in parallel, into an OTB/got10k-style run folder."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeRemainingColumn,
    )

    from hsuav.eval import bench as B

    names = [t.strip() for t in trackers.split(",") if t.strip()]
    params = B.split_params(param, names)
    with Progress(
        TextColumn("bench"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.description}"),
        TimeRemainingColumn(),
        console=console,
    ) as prog:
        task = prog.add_task("", total=None)

        def progress(done: int, total: int, label: str) -> None:
            prog.update(task, completed=done, total=total, description=label)

        summary = B.bench(
            dataset,
            names,
            out,
            None if split == "all" else split,
            params,
            workers,
            scheduler,
            plugin or [],
            progress,
            force=force,
            notify=lambda line: console.print(line, soft_wrap=True, markup=False),
        )
    console.print(
        f"{len(summary.done)} done, {len(summary.skipped)} already finished (skipped), "
        f"{len(summary.failed)} failed; {summary.frames} frames in "
        f"{summary.wall_seconds:.1f} s wall -> {out}"
    )
    for (t, sid), err in sorted(summary.failed.items()):
        console.print(f"[yellow]failed[/] {t} / {sid}: {err}", soft_wrap=True)


def _read_gt_file(path: Path, base: int):
    """GT boxes (0-based, absent frames NaN) from groundtruth.csv or an OTB-style text file."""
    from hsuav import groundtruth as gtmod
    from hsuav.boxes import from_one_based
    from hsuav.eval import results as res

    if path.suffix == ".csv" and path.is_file() and path.read_text()[:6] == "frame,":
        return gtmod.scored_boxes(gtmod.read(path))
    boxes = res.check_sizes(res.read_box_file(path), path)
    return from_one_based(boxes) if base == 1 else boxes


@app.command()
def score(
    run: Path = typer.Argument(None, help="run folder (omit with --gt/--pred)"),
    gt: Path = typer.Option(
        None, "--gt", help="ground truth: OTB-style x,y,w,h text file or a groundtruth.csv"
    ),
    pred: Path = typer.Option(None, "--pred", help="predicted boxes, OTB-style text file"),
    protocol: str = typer.Option("otb", help="otb | hot"),
    as_json: bool = typer.Option(False, "--json", help="print JSON only"),
    dataset: Path = typer.Option(None, help="dataset of the run (default: the manifest's)"),
    gt_base: int = typer.Option(1, min=0, max=1, help="--gt text file is 1-based (OTB) or 0-based"),
    pred_base: int = typer.Option(
        1, min=0, max=1, help="--pred file is 1-based (OTB) or 0-based (hsuav run files)"
    ),
    times: Path = typer.Option(None, help="per-frame times file for fps (with --pred)"),
) -> None:
    """Score one --gt/--pred pair, or a whole run (metrics.json, leaderboard.csv/.md)."""
    from hsuav.boxes import from_one_based
    from hsuav.eval import leaderboard as lb
    from hsuav.eval import metrics as M
    from hsuav.eval import results as res

    M.get_protocol(protocol)
    if run is None:
        if gt is None or pred is None:
            fail("give a RUN folder, or both --gt and --pred")
        g = _read_gt_file(gt, gt_base)
        p = res.check_sizes(res.read_box_file(pred), pred)
        if len(p) != len(g):
            fail(f"{pred}: {len(p)} boxes but {gt} has {len(g)} frames")
        p = from_one_based(p) if pred_base == 1 else p
        t = res.read_times(times, len(p)) if times is not None else None
        s = M.score(p, g, protocol, t)
        if as_json:
            print(json.dumps(s.to_dict(curves=True), indent=2))
        else:
            _print_summary(f"{pred.name} vs {gt.name} ({protocol})", s)
        return
    if gt is not None or pred is not None:
        fail("give either a RUN folder or --gt/--pred, not both")
    scores = lb.score_run(run, dataset, protocol)
    paths = lb.write_outputs(scores)
    if as_json:  # the whole document, curves included (on disk: metrics.json + its curves file)
        print(json.dumps(scores.to_dict(), indent=1))
        return
    head, rows = lb.overall_table(scores)
    if len(head) > 7:  # fold the paper's three columns into one so the table fits 80 columns
        head = [*head[:7], "paper CLE/DP/AUC"]
        rows = [[*r[:7], "/".join(r[7:]) if r[7] else ""] for r in rows]
    table = Table(title=f"{run} ({protocol})")
    for h in head:
        table.add_column(h, justify="left" if h == "tracker" else "right", overflow="fold")
    for r in rows:
        table.add_row(*r)
    console.print(table)
    console.print("wrote " + ", ".join(str(p) for p in paths))


@app.command()
def check(
    run: Path = typer.Argument(..., help="run folder"),
    baseline: Path = typer.Option(..., "--baseline", help="baseline JSON file"),
    tolerance: str = typer.Option(
        None, help="e.g. auc=0.01,dp=1,cle=1 (AUC units, DP percentage points, CLE pixels)"
    ),
    update: bool = typer.Option(False, "--update", help="write the baseline from this run"),
    protocol: str = typer.Option("otb", help="otb | hot"),
    dataset: Path = typer.Option(None, help="dataset of the run (default: the manifest's)"),
    rule: str = typer.Option(
        "interval",
        help="interval: a drop beyond tolerance must also be more than noise (paired test or "
        "the baseline's 95 % interval); fixed: the tolerance alone (docs/evaluation.md)",
    ),
) -> None:
    """Fail (exit 1) when a tracker's AUC, DP or CLE regressed against a baseline."""
    from hsuav.eval import check as C
    from hsuav.eval import leaderboard as lb

    tol = C.parse_tolerance(tolerance)
    scores = lb.score_run(run, dataset, protocol)
    if update:
        b = C.write_baseline(baseline, scores)
        console.print(f"wrote baseline {baseline} ({len(b['trackers'])} trackers)")
        return
    result = C.check(scores, C.read_baseline(baseline), tol, rule)
    table = Table(title=f"hsuav check {run} against {baseline}")
    for col in ("tracker", "metric", "baseline", "current", "change", "status", "note"):
        table.add_column(col, justify="left" if col in ("tracker", "metric", "note") else "right")
    for r in result.rows:
        table.add_row(
            r.tracker,
            r.metric,
            r.baseline,
            r.current,
            r.delta,
            "[green]ok[/]" if r.ok else "[bold red]FAIL[/]",
            r.note,
        )
    console.print(table, soft_wrap=True)
    if not result.ok:
        fail(
            f"{len(result.failures)} check(s) failed against {baseline} (rule {rule}, tolerance "
            f"auc={tol['auc']:g}, dp={tol['dp']:g}, cle={tol['cle']:g})"
        )
    console.print("[green]all checks passed[/]")


@app.command()
def report(
    run: Path = typer.Argument(..., help="run folder"),
    out: Path = typer.Option(..., "--out", help="report folder"),
    protocol: str = typer.Option("otb", help="otb | hot"),
    dataset: Path = typer.Option(None, help="dataset of the run (default: the manifest's)"),
) -> None:
    """A static HTML report (leaderboard, plots, a page per sequence) that opens from disk."""
    from hsuav.eval import leaderboard as lb
    from hsuav.eval.report import write_report
    from hsuav.paths import check_output_folder

    _, root = lb.resolve_dataset(run, dataset)
    check_output_folder(out, root)
    scores = lb.score_run(run, dataset, protocol)
    index = write_report(scores, root, out)
    console.print(f"report: {index}")

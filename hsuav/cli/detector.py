"""Detector commands: `hsuav detector train|export|eval` and `hsuav export yolo`
(hsuav.trackers.detector; docs/proposed.md). torch is imported only by train and export."""

from __future__ import annotations

import json
from pathlib import Path

import typer
from rich.table import Table

from hsuav.cli.common import app, console, export_app
from hsuav.errors import InputError

detector_app = typer.Typer(help="The proposed tracker's YOLOv5 detector.", no_args_is_help=True)
app.add_typer(detector_app, name="detector")


def _need_torch() -> None:
    from hsuav.errors import SetupError

    try:
        import torch  # noqa: F401
    except ImportError as exc:
        raise SetupError("training needs torch: pip install -e '.[train]'") from exc


@export_app.command("yolo")
def export_yolo(
    dataset: Path = typer.Argument(..., help="dataset folder"),
    out: Path = typer.Option(..., "--out", help="YOLO layout output folder"),
    view: str = typer.Option("fused", help="fused | pseudo_colour | pcaK (1 or 3 channels)"),
) -> None:
    """Dataset -> YOLO layout (images/{train,val,test}, labels/*.txt, data.yaml)."""
    from hsuav.trackers.detector.yolo_export import export_yolo as run

    counts = run(dataset, out, view)
    console.print(f"{sum(counts.values())} frames ({counts}) in {out}")


@detector_app.command("train")
def train(
    dataset: Path = typer.Argument(..., help="dataset folder with train and val splits"),
    out: Path = typer.Option(..., "--out", help="model folder (models/NAME)"),
    view: str = typer.Option("fused", help="fused | pseudo_colour | pcaK"),
    img: int = typer.Option(256, help="square model input, pixels (multiple of 32)"),
    epochs: int = typer.Option(30),
    batch: int = typer.Option(16),
    workers: int = typer.Option(0, help="data loader processes (0: in this process)"),
    threads: int = typer.Option(1, help="torch threads"),
    seed: int = typer.Option(0),
    size: str = typer.Option("n", help="model size: n or s"),
    nbs: int = typer.Option(64, help="nominal batch: gradients accumulate to it (YOLOv5: 64)"),
    frame: int = typer.Option(
        0, help="long side of the frames; > --img trains on --img crops at that scale (0: --img)"
    ),
    optimizer: str = typer.Option("sgd", help="sgd (hyp.scratch-low) or adam (YOLOv5 --adam)"),
    lr0: float = typer.Option(0.0, help="initial learning rate (0: hyp.scratch-low's 0.01)"),
    val_every: int = typer.Option(1, help="validate every N epochs (and the last one)"),
    hyp: list[str] = typer.Option(
        [], "--hyp", help="KEY=VALUE: override a hyp.scratch-low value (repeatable), e.g. obj=25"
    ),
    resume: bool = typer.Option(False, "--resume", help="continue from --out/last.pt"),
    init: Path = typer.Option(
        None, "--init", help="start from this checkpoint's weights (fine-tune; fresh schedule)"
    ),
) -> None:
    """Train YOLOv5 from scratch (or from --init weights) on the rendered data (checkpoint each
    epoch, resumable)."""
    _need_torch()
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from hsuav.trackers.detector.train import TrainConfig
    from hsuav.trackers.detector.train import train as run

    config = TrainConfig(
        dataset=str(dataset),
        view=view,
        img=img,
        epochs=epochs,
        batch=batch,
        seed=seed,
        size=size,
        nbs=nbs,
        frame=frame,
        optimizer=optimizer,
        val_every=val_every,
        init=str(init) if init else "",
    )
    if lr0 > 0:
        config.hyp["lr0"] = lr0
    for item in hyp:
        key, _, value = item.partition("=")
        if key not in config.hyp or not value:
            raise InputError(f"--hyp {item!r}: KEY=VALUE with KEY one of {', '.join(config.hyp)}")
        config.hyp[key] = float(value)
    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.fields[info]}"),
        TimeElapsedColumn(),
        console=console,
    ) as bar:
        task = bar.add_task("epoch", total=None, info="loading frames")

        def progress(epoch, n_epochs, b, nb, losses, metrics):
            info = f"box {losses[0]:.4f} obj {losses[1]:.4f}"
            if metrics is not None:
                info += f" | val mAP50 {metrics['mAP50']:.3f} mAP50-95 {metrics['mAP50_95']:.3f}"
                bar.console.print(f"epoch {epoch + 1}/{n_epochs}: {info}")
            bar.update(
                task, description=f"epoch {epoch + 1}/{n_epochs}", total=nb, completed=b, info=info
            )

        card = run(config, out, resume=resume, workers=workers, progress=progress, threads=threads)
    console.print(
        f"model card {out / 'card.json'}; best epoch {card['best_epoch']}: "
        f"val mAP50 {card['val_best']['mAP50']:.3f}"
    )


@detector_app.command("export")
def export(
    model: Path = typer.Argument(..., help="model folder from `detector train` (or its best.pt)"),
    out: Path = typer.Option(..., "--out", help="ONNX file to write"),
    fixed: str = typer.Option(
        "", "--fixed", help="fixed input HxW, e.g. 512x512 (default: dynamic height and width)"
    ),
) -> None:
    """Export to ONNX (opset 17, dynamic batch and H/W); prints the max abs difference vs torch."""
    _need_torch()
    from hsuav.trackers.detector.export import export_onnx

    hw = None
    if fixed:
        try:
            hw = tuple(int(v) for v in fixed.lower().split("x"))
        except ValueError:
            hw = ()
        if len(hw) != 2:
            raise InputError(f"--fixed {fixed!r}: expected HxW, e.g. 288x512")
    check = export_onnx(model, out, fixed_hw=hw)
    console.print(
        f"{out}: opset {check['opset']}, max abs diff vs torch {check['max_abs_diff']:.2e} "
        f"(boxes {check['max_abs_diff_box_px']:.2e} px, probabilities "
        f"{check['max_abs_diff_prob']:.2e}) on {check['inputs']}"
    )


@detector_app.command("eval")
def evaluate(
    model: Path = typer.Argument(..., help="exported .onnx model"),
    dataset: Path = typer.Argument(..., help="dataset folder"),
    split: str = typer.Option("test", help="split to evaluate"),
    as_json: bool = typer.Option(False, "--json", help="print the report as JSON"),
    out: Path = typer.Option(None, "--out", help="also write the report (JSON) here"),
    shape: str = typer.Option(
        "rect", help="letterbox of a dynamic-input model: rect (the frame's aspect) or square"
    ),
) -> None:
    """Precision, recall, mAP@0.5 and @0.5:0.95: overall, per background, per size band."""
    from hsuav.trackers.detector.evaluate import evaluate_onnx

    rep = evaluate_onnx(model, dataset, split, shape=shape)
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(rep, indent=2) + "\n")
    if as_json:
        print(json.dumps(rep, indent=2))
        return
    runs = ", ".join(f"{h}x{w}" for h, w in rep["input_hw"])
    table = Table(
        title=f"{model.name} on {dataset} ({split}, {rep['frames']} frames, input {runs})"
    )
    for col in ("", "P", "R", "mAP@0.5", "mAP@0.5:0.95", "targets"):
        table.add_column(col, justify="right")
    rows = [("overall", rep["overall"])]
    rows += [(f"background {k}", v) for k, v in rep["background"].items()]
    rows += [(f"size {k}", v) for k, v in rep["size"].items()]
    for name, r in rows:
        table.add_row(
            name,
            *(_fmt(r[k]) for k in ("precision", "recall", "mAP50", "mAP50_95")),
            str(r["n_gt"]),
        )
    console.print(table)


def _fmt(v: float) -> str:
    return "-" if v != v else f"{v:.3f}"

"""Training our YOLOv5 on a rendered dataset (``hsuav detector train``); imports torch.

Recipe: YOLOv5 v6.0 train.py with hyp.scratch-low.yaml (read to learn, values below): SGD
(Nesterov, momentum 0.937) with three parameter groups (BatchNorm weights without weight decay,
other weights with 5e-4 scaled by batch x accumulate / nbs, biases), gradients accumulated to a
nominal batch `nbs` (64 in YOLOv5; a short CPU run may lower it to get more optimiser steps),
linear learning-rate decay from lr0 = 0.01 to lr0 x lrf (lrf 0.01), warm-up over
max(3 epochs, 100 iterations) - capped here at half of all iterations so that a short CPU run
is not all warm-up - with bias lr from 0.1 and momentum from 0.8; loss gains box 0.05,
obj 1.0 x (img / 640)^2, cls 0.5, scaled by 3 / levels; EMA of the weights (decay 0.9999,
ramp tau 2000 updates; hyps ``ema_decay``, ``ema_tau``) is what is validated, saved and exported.
``optimizer="adam"`` is v6.0's ``--adam`` (Adam, betas (momentum, 0.999), same groups and
schedule; lr0 is then usually 1e-3).

Native-resolution crops (``frame`` > ``img``, ours, data.py): frames are resized to a long side
of ``frame``, training samples are img x img windows/mosaics of them, and validation runs on the
whole frame letterboxed as the exported model runs it (rectangular: long side ``frame``, short
side up to a multiple of 32, infer.py; square before session 9). The loss gains follow the
training input size ``img`` (YOLOv5's obj gain (img/640)^2 keeps the per-cell objectness gradient
that of a 640 image: BCE is a mean over img^2 / stride^2 cells).

Every epoch: validation on the 'val' split (mAP@0.5 and @0.5:0.95 with conf 0.001, DIoU-NMS
IoU 0.6, as val.py), then ``last.pt`` is written atomically (model, EMA, optimiser, history),
``best.pt`` when the fitness 0.1 mAP@0.5 + 0.9 mAP@0.5:0.95 improves, ``card.json`` and a line
in ``train.log``. ``resume`` continues after the last finished epoch; the checkpoint must come
from the same config. Determinism: weights are initialised after torch.manual_seed(seed), the
batch order of epoch e is a permutation drawn from a generator seeded with (seed, e), and every
item's augmentation from (seed, e, index) (data.py), so a seed gives the same weights whether
or not the run was interrupted (torch deterministic algorithms on, single process by default).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hsuav.trackers.detector import DetectorError

HYP_SCRATCH_LOW = {
    "lr0": 0.01,
    "lrf": 0.01,
    "momentum": 0.937,
    "weight_decay": 0.0005,
    "warmup_epochs": 3.0,
    "warmup_momentum": 0.8,
    "warmup_bias_lr": 0.1,
    "box": 0.05,
    "cls": 0.5,
    "obj": 1.0,
    "anchor_t": 4.0,
    "hsv_v": 0.4,
    "band_gain": 0.1,  # ours: per-band gain jitter in place of hsv_h / hsv_s (data.py)
    "window_target": 0.5,  # ours: crop windows that hold the target (data.py, --frame > --img)
    "degrees": 0.0,
    "translate": 0.1,
    "scale": 0.5,
    "shear": 0.0,
    "flipud": 0.0,
    "fliplr": 0.5,
    "mosaic": 1.0,
    # ours: YOLOv5's ModelEMA (decay ema_decay x (1 - exp(-updates / ema_tau))) as hyps so that a
    # short run can shorten it: at tau 2000 a 60-epoch run here (325 updates) ends at decay 0.15,
    # i.e. the "EMA" is the last weights (measured on runs/det7: val mAP@0.5 0.273 vs 0.274);
    # ema_decay caps the window (1 / (1 - decay) updates; 10,000 at YOLOv5's 0.9999)
    "ema_tau": 2000.0,
    "ema_decay": 0.9999,
}


@dataclass
class TrainConfig:
    """Everything that decides the weights (the card records it; resume must match it)."""

    dataset: str
    view: str = "fused"
    img: int = 256
    epochs: int = 30
    batch: int = 16
    seed: int = 0
    size: str = "n"
    nbs: int = 64  # nominal batch: gradients are accumulated to it (YOLOv5's NBS)
    frame: int = 0  # long side of the frames; > img: train on img crops (0: = img, YOLOv5's way)
    optimizer: str = "sgd"  # sgd (hyp.scratch-low) or adam (YOLOv5 v6.0 --adam)
    val_every: int = 1  # validate every this many epochs (and the last); checkpoints every epoch
    hyp: dict = field(default_factory=lambda: dict(HYP_SCRATCH_LOW))
    dataset_hash: str = ""
    # start from this checkpoint's EMA weights and anchors (YOLOv5's --weights: fine-tuning),
    # with a fresh optimiser and schedule; "" trains from scratch. init_hash: its SHA-256.
    init: str = ""
    init_hash: str = ""

    @property
    def frame_size(self) -> int:
        """The whole-frame input size: validation, export and inference."""
        return int(self.frame or self.img)

    def identity(self) -> dict:
        """The fields a resumed run must share (the dataset and the initial weights by their
        hashes, not their paths)."""
        d = dataclasses.asdict(self)
        d.pop("dataset")
        d.pop("init")
        return d


def load_init(path: str, size: str, channels: int) -> dict:
    """The checkpoint `path` (last.pt or best.pt of `hsuav detector train`) as fine-tuning
    weights: {'weights': EMA state dict, 'anchors': (3, 3, 2) px, 'hash': SHA-256}. A file that
    is not such a checkpoint, or one of another model size or input channel count, is refused."""
    import hashlib

    import torch

    f = Path(path)
    if not f.is_file():
        raise DetectorError(f"--init {path}: no such checkpoint file")
    try:
        ckpt = torch.load(f, map_location="cpu", weights_only=False)
        weights, anchors, cfg = ckpt["ema"], ckpt["anchors"], ckpt["config"]
    except Exception as exc:  # any unreadable or foreign file: one line, nothing written
        raise DetectorError(f"--init {path}: not a detector checkpoint ({exc})") from exc
    from hsuav.trackers.detector.views import view_channels

    theirs = (cfg.get("size"), view_channels(cfg.get("view", "fused")))
    if theirs != (size, channels):
        raise DetectorError(
            f"--init {path}: a YOLOv5{theirs[0]} with {theirs[1]} input channels, "
            f"this run trains a YOLOv5{size} with {channels}"
        )
    return {
        "weights": weights,
        "anchors": np.asarray(anchors),
        "hash": hashlib.sha256(f.read_bytes()).hexdigest(),
    }


def _atomic_torch_save(obj, path: Path) -> None:
    import torch

    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    torch.save(obj, tmp)
    os.replace(tmp, path)


def _atomic_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


class ModelEMA:
    """Exponential moving average of the weights and buffers (YOLOv5's ModelEMA)."""

    def __init__(self, model, decay: float = 0.9999, tau: float = 2000.0, updates: int = 0):
        import copy

        self.ema = copy.deepcopy(model).eval()
        for p in self.ema.parameters():
            p.requires_grad_(False)
        self.decay, self.tau, self.updates = decay, tau, updates

    def update(self, model) -> None:
        import torch

        self.updates += 1
        d = self.decay * (1 - math.exp(-self.updates / self.tau))
        with torch.no_grad():
            msd = model.state_dict()
            for k, v in self.ema.state_dict().items():
                if v.dtype.is_floating_point:
                    v.mul_(d).add_(msd[k].detach(), alpha=1 - d)


def build_optimizer(model, hyp: dict, weight_decay: float, kind: str = "sgd"):
    """SGD (or Adam) with YOLOv5's three parameter groups: BN weights, other weights (decayed),
    biases."""
    import torch
    from torch import nn

    g_bn, g_w, g_b = [], [], []
    for m in model.modules():
        if hasattr(m, "bias") and isinstance(m.bias, nn.Parameter):
            g_b.append(m.bias)
        if isinstance(m, nn.BatchNorm2d):
            g_bn.append(m.weight)
        elif hasattr(m, "weight") and isinstance(m.weight, nn.Parameter):
            g_w.append(m.weight)
    if kind == "adam":
        opt = torch.optim.Adam(g_bn, lr=hyp["lr0"], betas=(hyp["momentum"], 0.999))
    else:
        opt = torch.optim.SGD(g_bn, lr=hyp["lr0"], momentum=hyp["momentum"], nesterov=True)
    opt.add_param_group({"params": g_w, "weight_decay": weight_decay})
    opt.add_param_group({"params": g_b})
    return opt  # groups: 0 BN weights, 1 weights, 2 biases


def training_boxes_wh(data) -> np.ndarray:
    """(N, 2) box sizes of the training frames at the model input scale."""
    whs = []
    for i in range(len(data)):
        _, boxes = data.load(i)
        if len(boxes):
            whs.append(boxes[:, 2:4] - boxes[:, 0:2])
    return np.concatenate(whs) if whs else np.zeros((0, 2))


def evaluate_torch(model, data, batch: int = 16, conf: float = 0.001, iou: float = 0.6) -> dict:
    """mAP etc. (metrics.summarise) of a torch model on a non-augmented DetectionData (square
    or rectangular items; a batch runs once per input shape in it)."""
    import torch

    from hsuav.trackers.detector.metrics import summarise

    model.eval()
    images = []
    with torch.no_grad():
        for start in range(0, len(data), batch):
            items = [data[i] for i in range(start, min(start + batch, len(data)))]
            for shape in dict.fromkeys(it[0].shape for it in items):  # one run per input shape
                same = [it for it in items if it[0].shape == shape]
                out = model(torch.from_numpy(np.stack([it[0] for it in same]))).numpy()
                images += [
                    _image_result(rows, lab, shape, conf, iou) for rows, (_, lab) in zip(out, same)
                ]
    return summarise(images)


def _image_result(rows, lab, shape, conf: float, iou: float):
    """ImageResult of one (C, H, W) input: decoded rows vs labels normalised to W and H."""
    from hsuav.trackers.detector.infer import postprocess
    from hsuav.trackers.detector.metrics import ImageResult

    hh, ww = shape[1:]
    xyxy, scores = postprocess(rows, conf, iou)
    gt = np.stack(
        [
            (lab[:, 1] - lab[:, 3] / 2) * ww,
            (lab[:, 2] - lab[:, 4] / 2) * hh,
            lab[:, 3] * ww,
            lab[:, 4] * hh,
        ],
        1,
    )
    dets = np.concatenate([xyxy[:, :2], xyxy[:, 2:] - xyxy[:, :2]], 1)
    return ImageResult(gt, dets, scores)


def _log(out: Path, line: str) -> None:
    with open(out / "train.log", "a") as fh:
        fh.write(line + "\n")


def train(
    config: TrainConfig,
    out: Path,
    resume: bool = False,
    workers: int = 0,
    progress=None,
    max_batches: int | None = None,
    threads: int = 1,
) -> dict:
    """Train into `out` (last.pt, best.pt, card.json, train.log); returns the card.

    progress(epoch, epochs, batch, batches, losses (box, obj, cls), metrics or None) is called
    after every batch and after each epoch's validation. max_batches: stop each epoch after this
    many batches (tests only; recorded in the card). threads: torch intra-op threads (1 by
    default: on 2 shared cores, 2 threads made a training step 17-30x slower than 1, measured)."""
    import torch

    from hsuav.trackers.detector.anchors import DEFAULT_ANCHORS, auto_anchors
    from hsuav.trackers.detector.data import DetectionData, collate, dataset_hash, list_frames
    from hsuav.trackers.detector.loss import YoloLoss
    from hsuav.trackers.detector.model import YOLOv5
    from hsuav.trackers.detector.views import check_view, view_channels

    out = Path(out)
    check_view(config.view)
    if config.img % 32 or config.img < 64:
        raise DetectorError(f"--img {config.img}: must be a multiple of 32 and at least 64")
    if config.epochs < 1 or config.batch < 1:
        raise DetectorError("--epochs and --batch must be at least 1")
    if config.frame and (config.frame % 32 or config.frame < config.img):
        raise DetectorError(f"--frame {config.frame}: a multiple of 32, at least --img")
    if config.optimizer not in ("sgd", "adam"):
        raise DetectorError(f"--optimizer {config.optimizer!r}: sgd or adam")
    config.dataset_hash = dataset_hash(config.dataset)
    train_refs = list_frames(config.dataset, "train")
    val_refs = list_frames(config.dataset, "val")
    if not any(r.box is not None for r in train_refs):
        raise DetectorError(
            f"{config.dataset}: the 'train' split has no frame with a visible target "
            f"({len(train_refs)} frames, all negatives): nothing to learn"
        )
    init = None
    if config.init:
        from hsuav.trackers.detector.views import view_channels as _channels

        init = load_init(config.init, config.size, _channels(config.view))
        config.init_hash = init["hash"]
    last = out / "last.pt"
    ckpt = None
    if resume:
        if not last.is_file():
            raise DetectorError(f"{last}: no checkpoint to resume from")
        ckpt = torch.load(last, map_location="cpu", weights_only=False)
        if ckpt.get("config_identity") != config.identity():
            theirs = ckpt.get("config_identity", {})
            diff = sorted(
                k
                for k in set(theirs) | set(config.identity())
                if theirs.get(k) != config.identity().get(k)
            )
            raise DetectorError(
                f"{last}: checkpoint of another config (differs in {', '.join(diff)}); "
                "train into another --out or pass the same options"
            )
    elif last.exists():
        raise DetectorError(f"{out}: already holds a training run (use --resume or another --out)")
    out.mkdir(parents=True, exist_ok=True)

    torch.set_num_threads(max(int(threads), 1))
    torch.use_deterministic_algorithms(True)
    torch.manual_seed(config.seed)
    hyp = dict(config.hyp)
    fs = config.frame_size
    train_data = DetectionData(train_refs, config.view, config.img, True, hyp, config.seed, fs)
    # validated as the exported model runs: whole frames, rectangular letterbox (infer.py)
    val_data = DetectionData(val_refs, config.view, fs, False, hyp, config.seed, rect=True)
    train_data.preload()
    val_data.preload()
    if ckpt is not None:
        anchors, anchor_report = np.asarray(ckpt["anchors"]), ckpt["anchor_report"]
    elif init is not None:  # the weights' heads are fitted to their anchors: keep them
        anchors, anchor_report = init["anchors"], {"from": "--init checkpoint", "init": config.init}
    else:
        anchors, anchor_report = auto_anchors(
            training_boxes_wh(train_data), np.asarray(DEFAULT_ANCHORS), hyp["anchor_t"], config.seed
        )
    model = YOLOv5(config.size, view_channels(config.view), 1, anchors.tolist())
    if init is not None:
        model.load_state_dict(init["weights"])
    elif ckpt is None:
        model.detect.initialise_biases(config.img)
    nl = model.detect.nl
    hyp["box"] *= 3 / nl
    hyp["cls"] *= 1 / 80 * 3 / nl
    hyp["obj"] *= (config.img / 640) ** 2 * 3 / nl
    nbs = max(int(config.nbs), 1)
    accumulate = max(round(nbs / config.batch), 1)
    weight_decay = hyp["weight_decay"] * config.batch * accumulate / nbs
    opt = build_optimizer(model, hyp, weight_decay, config.optimizer)
    ema = ModelEMA(model, decay=hyp["ema_decay"], tau=hyp["ema_tau"])
    history: list[dict] = []
    start_epoch, best_fitness = 0, -1.0
    if ckpt is not None:
        model.load_state_dict(ckpt["model"])
        ema.ema.load_state_dict(ckpt["ema"])
        ema.updates = ckpt["ema_updates"]
        opt.load_state_dict(ckpt["optimizer"])
        start_epoch, best_fitness, history = (
            ckpt["epoch"] + 1,
            ckpt["best_fitness"],
            ckpt["history"],
        )
        if start_epoch >= config.epochs:
            raise DetectorError(f"{last}: all {config.epochs} epochs are already done")
    loss_fn = YoloLoss(model.detect, hyp)
    nb = math.ceil(len(train_data) / config.batch)
    if max_batches:
        nb = min(nb, max_batches)
    total = nb * config.epochs
    nw = min(max(round(hyp["warmup_epochs"] * nb), 100), total // 2)

    def lf(e: float) -> float:
        return (1 - e / config.epochs) * (1.0 - hyp["lrf"]) + hyp["lrf"]

    for epoch in range(start_epoch, config.epochs):
        t0 = time.perf_counter()
        model.train()
        train_data.set_epoch(epoch)
        gen = torch.Generator().manual_seed(config.seed * 100003 + epoch)
        order = torch.randperm(len(train_data), generator=gen).tolist()
        batches = [order[k : k + config.batch] for k in range(0, len(order), config.batch)][:nb]
        if workers > 0:
            loader = torch.utils.data.DataLoader(
                train_data, batch_sampler=batches, num_workers=workers, collate_fn=collate
            )
        else:
            loader = (collate([train_data[i] for i in b]) for b in batches)
        mloss = np.zeros(3)
        last_opt_step = -1
        opt.zero_grad()
        for bi, (imgs, targets) in enumerate(loader):
            ni = bi + nb * epoch
            if ni <= nw:
                xi = [0, nw]
                accumulate = max(1, int(np.interp(ni, xi, [1, nbs / config.batch]).round()))
                for j, g in enumerate(opt.param_groups):
                    g["lr"] = np.interp(
                        ni, xi, [hyp["warmup_bias_lr"] if j == 2 else 0.0, hyp["lr0"] * lf(epoch)]
                    )
                    if "momentum" in g:  # SGD only, as v6.0 (Adam's betas stay)
                        g["momentum"] = np.interp(ni, xi, [hyp["warmup_momentum"], hyp["momentum"]])
            loss, items = loss_fn(model(imgs), targets)
            loss.backward()
            if ni - last_opt_step >= accumulate:
                torch.nn.utils.clip_grad_norm_(model.parameters(), max_norm=10.0)
                opt.step()
                opt.zero_grad()
                ema.update(model)
                last_opt_step = ni
            mloss = (mloss * bi + items.numpy()) / (bi + 1)
            if progress:
                progress(epoch, config.epochs, bi + 1, nb, mloss, None)
        for g in opt.param_groups:
            g["lr"] = hyp["lr0"] * lf(epoch + 1)
        validate = (epoch + 1) % max(config.val_every, 1) == 0 or epoch + 1 == config.epochs
        if validate:
            metrics = evaluate_torch(ema.ema, val_data)
            fitness = 0.1 * _nan0(metrics["mAP50"]) + 0.9 * _nan0(metrics["mAP50_95"])
        else:  # not validated this epoch: no metrics, cannot become best.pt
            metrics = {k: float("nan") for k in ("mAP50", "mAP50_95")}
            fitness = -1.0
        row = {
            "epoch": epoch + 1,
            "box": float(mloss[0]),
            "obj": float(mloss[1]),
            "cls": float(mloss[2]),
            **{f"val_{k}": v for k, v in metrics.items()},
            "seconds": round(time.perf_counter() - t0, 1),
        }
        history.append(row)
        is_best = fitness > best_fitness
        best_fitness = max(best_fitness, fitness)
        state = {
            "epoch": epoch,
            "model": model.state_dict(),
            "ema": ema.ema.state_dict(),
            "ema_updates": ema.updates,
            "optimizer": opt.state_dict(),
            "best_fitness": best_fitness,
            "history": history,
            "anchors": anchors.tolist(),
            "anchor_report": anchor_report,
            "config": dataclasses.asdict(config),
            "config_identity": config.identity(),
        }
        _atomic_torch_save(state, last)
        if is_best:
            _atomic_torch_save(
                {k: state[k] for k in ("ema", "anchors", "config", "epoch")}, out / "best.pt"
            )
        card = model_card(config, history, anchors, anchor_report, len(train_refs), len(val_refs))
        card["max_batches"] = max_batches
        _atomic_text(out / "card.json", json.dumps(card, indent=2) + "\n")
        _log(out, json.dumps(row))
        if progress:
            progress(epoch, config.epochs, nb, nb, mloss, metrics)
    return json.loads((out / "card.json").read_text())


def _nan0(v: float) -> float:
    return 0.0 if v != v else float(v)


def model_card(config, history, anchors, anchor_report, n_train, n_val) -> dict:
    """The card written beside the weights (and embedded in the exported ONNX)."""
    import platform

    import torch

    from hsuav.trackers.detector.views import view_channels

    def fitness(r: dict) -> float:  # an epoch that was not validated (--val-every) is never best
        if r["val_mAP50"] != r["val_mAP50"]:
            return -1.0
        return 0.1 * _nan0(r["val_mAP50"]) + 0.9 * _nan0(r["val_mAP50_95"])

    best = max(history, key=fitness)
    return {
        "model": f"YOLOv5{config.size} v6.0 (hsuav.trackers.detector.model)",
        "view": config.view,
        "img": config.frame_size,
        "train_img": config.img,
        "channels": view_channels(config.view),
        "classes": ["uav"],
        "anchors_px": np.asarray(anchors).tolist(),
        "autoanchor": anchor_report,
        "config": dataclasses.asdict(config),
        "dataset": {
            "path": str(config.dataset),
            "hash": config.dataset_hash,
            "train_frames": n_train,
            "val_frames": n_val,
        },
        "epochs_done": len(history),
        "best_epoch": best["epoch"],
        "val_best": {k[4:]: v for k, v in best.items() if k.startswith("val_")},
        "history": history,
        "software": {"torch": torch.__version__, "python": platform.python_version()},
    }

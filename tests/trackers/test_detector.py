"""The detector end to end on a tiny real render: train (torch) -> export (ONNX) -> onnxruntime
-> eval, plus YOLOv5's pieces with known answers and every bad input the issue lists.

Nothing here depends on the shipped model's numbers: the model is trained here for 2 epochs of
one batch, so only properties (shapes, determinism, resume, export agreement) are checked.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from hsuav import groundtruth as gtmod  # noqa: E402
from hsuav.testing.detector import tiny_config, tiny_detector_dataset, tiny_detector_model  # noqa: E402
from hsuav.trackers.detector import DetectorError  # noqa: E402
from hsuav.trackers.detector.data import DetectionData, list_frames  # noqa: E402
from hsuav.trackers.detector.train import HYP_SCRATCH_LOW, train  # noqa: E402

torch.set_num_threads(1)  # 2 threads on 2 shared cores run many times slower (train.train)


@pytest.fixture(scope="session")
def tiny_det_dataset(tmp_path_factory) -> Path:
    return tiny_detector_dataset(tmp_path_factory.getbasetemp() / "tinydet")


@pytest.fixture(scope="session")
def tiny_model(tiny_det_dataset, tmp_path_factory) -> tuple[Path, Path]:
    """(training folder, exported ONNX) of a 2-epoch model."""
    out, onnx_path, check = tiny_detector_model(tmp_path_factory.getbasetemp() / "tinydet")
    assert check["max_abs_diff"] < 1e-4, check
    return out, onnx_path


def _config(ds: Path, **kw):
    return tiny_config(ds, **kw)


def test_model_shapes_and_strides():
    from hsuav.trackers.detector.model import YOLOv5

    for size, params in (("n", (1.5e6, 2.0e6)), ("s", (6.5e6, 7.5e6))):
        n = sum(p.numel() for p in YOLOv5(size, channels=5).parameters())
        assert params[0] < n < params[1], (size, n)  # yolov5n/s v6.0 sizes (1 class)
    m = YOLOv5("n", channels=5).train()
    raw = m(torch.zeros(2, 5, 64, 96))
    assert [tuple(r.shape) for r in raw] == [(2, 3, 8, 12, 6), (2, 3, 4, 6, 6), (2, 3, 2, 3, 6)]
    m.eval()
    with torch.no_grad():
        assert tuple(m(torch.zeros(1, 5, 64, 64)).shape) == (1, 3 * (64 + 16 + 4), 6)


def test_target_assignment_uses_neighbour_cells_and_anchor_ratio():
    from hsuav.trackers.detector.loss import YoloLoss
    from hsuav.trackers.detector.model import YOLOv5

    anchors = [[[8, 8], [16, 16], [64, 64]]] * 3
    m = YOLOv5("n", anchors=anchors).train()
    loss = YoloLoss(m.detect, {"anchor_t": 4.0, "box": 0.05, "obj": 1.0, "cls": 0.5})
    raw = m(torch.zeros(1, 3, 128, 128))
    # one 12x12 px box centred at (42, 42) px: P3 cell (5.25, 5.25) -> cells (5,5), (4,5), (5,4)
    t = torch.tensor([[0, 0, 42 / 128, 42 / 128, 12 / 128, 12 / 128]])
    _, _, indices, _ = loss.build_targets(raw, t)
    b, a, gj, gi = indices[0]
    cells = {(int(j), int(i)) for j, i in zip(gj, gi)}
    assert cells == {(5, 5), (5, 4), (4, 5)}
    # anchors 8 and 16 are within ratio 4 of 12 px; 64 is not (64 / 12 > 4)
    assert set(a.tolist()) == {0, 1}
    total, items = loss(raw, t)
    assert total.item() > 0 and items.shape == (3,)


def test_ciou_known_answers():
    from hsuav.trackers.detector.loss import bbox_ciou

    b = torch.tensor([[10.0, 10.0, 4.0, 4.0]])
    assert torch.allclose(bbox_ciou(b, b), torch.ones(1), atol=1e-5)
    far = torch.tensor([[30.0, 10.0, 4.0, 4.0]])
    # disjoint, same shape: CIoU = -rho^2 / c^2 = -(20^2) / (24^2 + 4^2)
    assert torch.allclose(bbox_ciou(b, far), torch.tensor([-400 / 592]), atol=1e-4)


def test_augmentation_keeps_boxes_on_target(tiny_det_dataset):
    refs = list_frames(tiny_det_dataset, "train")
    hyp = {
        **HYP_SCRATCH_LOW,
        "mosaic": 0.0,
        "scale": 0.0,
        "translate": 0.0,
        "fliplr": 1.0,
        "hsv_v": 0.0,
        "band_gain": 0.0,
    }
    plain = DetectionData(refs, "fused", 64, False, hyp)
    flipped = DetectionData(refs, "fused", 64, True, hyp)
    img0, lab0 = plain[0]
    img1, lab1 = flipped[0]
    np.testing.assert_allclose(img1, img0[:, :, ::-1], atol=1e-6)  # exact mirror
    np.testing.assert_allclose(lab1[:, 1], 1 - lab0[:, 1], atol=1e-6)
    np.testing.assert_allclose(lab1[:, 2:], lab0[:, 2:], atol=1e-6)
    # the label is where the ground truth says: fused grid = 2 x cube grid, long side 128 -> 64
    x, y, w, h = refs[0].box
    np.testing.assert_allclose(lab0[0, 3:], [w * 2 * 0.5 / 64, h * 2 * 0.5 / 64], atol=1e-5)
    mosaic = DetectionData(refs, "fused", 64, True, HYP_SCRATCH_LOW, seed=1)
    for i in range(len(refs)):
        img, lab = mosaic[i]
        assert img.shape == (3, 64, 64) and np.isfinite(img).all()
        assert ((lab[:, 1:3] >= 0) & (lab[:, 1:3] <= 1)).all()
        again = mosaic[i]  # same (seed, epoch, item): same sample
        np.testing.assert_array_equal(again[0], img)


def test_train_export_infer(tiny_model, tiny_det_dataset):
    from hsuav.trackers.detector.evaluate import evaluate_onnx
    from hsuav.trackers.detector.infer import OnnxDetector

    out, onnx_path = tiny_model
    card = (out / "card.json").read_text()
    for key in ('"dataset"', '"hash"', '"epochs_done": 2', '"view": "fused"', '"history"'):
        assert key in card
    assert (out / "train.log").read_text().count("\n") == 2  # one line per epoch
    det = OnnxDetector(onnx_path)
    assert (det.channels, det.size, det.view) == (3, 64, "fused")
    rows = det.run(np.zeros((3, 3, 64, 64), np.float32))  # dynamic batch
    assert rows.shape[0] == 3 and rows.shape[2] == 6
    from hsuav.dataset import SequenceReader

    ref = list_frames(tiny_det_dataset, "val")[0]
    found = det.detect(SequenceReader(ref.seq_dir).frame(ref.t), conf=0.0)
    assert found.boxes.shape[1] == 4 and np.all(np.diff(found.scores) <= 0)
    rep = evaluate_onnx(onnx_path, tiny_det_dataset, "val")
    assert rep["frames"] == 3 and rep["overall"]["n_gt"] == 3
    assert 0.0 <= rep["overall"]["mAP50"] <= 1.0 and "building" in rep["background"]


def test_crop_training_runs_and_exports_at_the_frame_size(tiny_det_dataset, tmp_path):
    """--frame > --img: the model trains on img crops and is validated/exported on whole frames;
    Adam (YOLOv5's --adam) takes the same path."""
    from hsuav.trackers.detector.export import export_onnx
    from hsuav.trackers.detector.infer import OnnxDetector

    cfg = _config(tiny_det_dataset, img=64, frame=128, epochs=1, optimizer="adam")
    card = train(cfg, tmp_path / "m", max_batches=1)
    assert (card["img"], card["train_img"]) == (128, 64)
    check = export_onnx(tmp_path / "m", tmp_path / "m.onnx")
    # the validation frames at their rectangular shape, then a square batch (dynamic H/W)
    assert check["inputs"][0][2:] == [96, 128] and check["inputs"][1][2:] == [128, 128]
    assert check["max_abs_diff"] < 1e-4
    assert OnnxDetector(tmp_path / "m.onnx").size == 128
    with pytest.raises(DetectorError, match="--frame 96"):
        train(_config(tiny_det_dataset, img=128, frame=96), tmp_path / "bad")
    with pytest.raises(DetectorError, match="--optimizer"):
        train(_config(tiny_det_dataset, optimizer="lbfgs"), tmp_path / "bad")


def test_deterministic_and_resume_after_kill(tiny_det_dataset, tiny_model, tmp_path):
    out_ref, _ = tiny_model

    class Killed(Exception):
        pass

    def kill_after_first_epoch(epoch, epochs, b, nb, losses, metrics):
        if metrics is not None and epoch == 0:
            raise Killed

    with pytest.raises(Killed):
        train(_config(tiny_det_dataset), tmp_path / "m", progress=kill_after_first_epoch)
    assert (tmp_path / "m" / "last.pt").is_file()
    with pytest.raises(DetectorError, match="already holds a training run"):
        train(_config(tiny_det_dataset), tmp_path / "m")
    with pytest.raises(DetectorError, match="another config.*seed"):
        train(_config(tiny_det_dataset, seed=4), tmp_path / "m", resume=True)
    train(_config(tiny_det_dataset), tmp_path / "m", resume=True)
    a = torch.load(out_ref / "last.pt", weights_only=False)
    b = torch.load(tmp_path / "m" / "last.pt", weights_only=False)
    for k, v in a["ema"].items():  # same seed, killed and resumed: the very same weights
        assert torch.equal(v, b["ema"][k]), k
    assert a["history"][-1]["box"] == b["history"][-1]["box"]


def test_bad_inputs(tiny_det_dataset, tiny_model, tmp_path):
    from hsuav.trackers.detector.evaluate import evaluate_onnx
    from hsuav.trackers.detector.infer import OnnxDetector

    _, onnx_path = tiny_model
    with pytest.raises(DetectorError, match="no such model file"):
        OnnxDetector(tmp_path / "missing.onnx")
    bad = tmp_path / "corrupt.onnx"
    bad.write_bytes(onnx_path.read_bytes()[:200])
    with pytest.raises(DetectorError, match="not a valid ONNX model"):
        OnnxDetector(bad)
    with pytest.raises(DetectorError, match="input has 3 channels, view 'pca5' gives 5"):
        OnnxDetector(onnx_path).check_view("pca5")
    with pytest.raises(DetectorError, match="trained on view 'fused'"):
        OnnxDetector(onnx_path).check_view("pseudo_colour")
    from hsuav.errors import InputError

    with pytest.raises(InputError, match="split 'test'"):
        evaluate_onnx(onnx_path, tiny_det_dataset, "test")
    # a training set whose every frame is a negative
    neg = tmp_path / "neg"
    shutil.copytree(tiny_det_dataset, neg)
    for gt_path in (neg / "sequences").glob("sky_train_*/groundtruth.csv"):
        df = gtmod.read(gt_path, None)
        df[list(gtmod.BOX_COLUMNS)] = 0.0
        df["absent"] = 1
        df["visible_fraction"] = 0.0
        gtmod.write(gt_path, df)
    with pytest.raises(DetectorError, match="no frame with a visible target"):
        train(_config(neg), tmp_path / "negmodel")
    assert not (tmp_path / "negmodel").exists()  # nothing written half-way


def test_cli_export_yolo(tiny_det_dataset, tmp_path):
    import yaml

    from hsuav.trackers.detector.yolo_export import export_yolo

    counts = export_yolo(tiny_det_dataset, tmp_path / "yolo", "pseudo_colour")
    assert counts == {"train": 4, "val": 3}
    data = yaml.safe_load((tmp_path / "yolo" / "data.yaml").read_text())
    assert data["names"] == ["uav"] and data["train"] == "images/train" and "test" not in data
    ref = list_frames(tiny_det_dataset, "train")[0]
    stem = f"{Path(ref.seq_dir).name}_{ref.t:06d}"
    cls, cx, cy, w, h = map(
        float, (tmp_path / "yolo/labels/train" / f"{stem}.txt").read_text().split()
    )
    x, y, bw, bh = ref.box
    assert cls == 0 and np.allclose(
        [cx, cy, w, h], [(x + bw / 2) / 64, (y + bh / 2) / 34, bw / 64, bh / 34], atol=1e-5
    )
    import cv2

    assert cv2.imread(str(tmp_path / "yolo/images/train" / f"{stem}.png")).shape == (34, 64, 3)
    with pytest.raises(DetectorError, match="not empty"):
        export_yolo(tiny_det_dataset, tmp_path / "yolo", "pseudo_colour")


def test_cli_train_refuses_an_unknown_hyp_key(tmp_path):
    from typer.testing import CliRunner

    from hsuav.cli import app

    res = CliRunner().invoke(
        app, ["detector", "train", str(tmp_path), "--out", str(tmp_path / "m"), "--hyp", "objx=1"]
    )
    assert res.exit_code == 1 and "--hyp 'objx=1'" in res.output
    assert not (tmp_path / "m").exists()


def test_init_fine_tunes_from_a_checkpoint_and_refuses_foreign_files(
    tiny_det_dataset, tiny_model, tmp_path
):
    """--init: the run starts from the checkpoint's EMA weights and keeps its anchors (a
    learning rate of ~0 leaves them in place); a missing, foreign or mismatched file is one
    DetectorError and nothing is written."""
    import hashlib

    out_ref, _ = tiny_model
    src = out_ref / "last.pt"
    ref = torch.load(src, weights_only=False)
    cfg = _config(tiny_det_dataset, init=str(src))
    cfg.hyp.update(lr0=1e-12, warmup_bias_lr=0.0, warmup_momentum=0.5)
    card = train(cfg, tmp_path / "ft")
    assert card["config"]["init_hash"] == hashlib.sha256(src.read_bytes()).hexdigest()
    got = torch.load(tmp_path / "ft" / "last.pt", weights_only=False)
    assert np.allclose(got["anchors"], ref["anchors"])
    w_ref, w_got = ref["ema"]["detect.m.0.weight"], got["model"]["detect.m.0.weight"]
    assert torch.allclose(w_ref, w_got, atol=1e-6)  # started there, did not move
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a checkpoint")
    for bad, msg in (
        (tmp_path / "missing.pt", "no such checkpoint"),
        (junk, "not a detector checkpoint"),
    ):
        with pytest.raises(DetectorError, match=msg):
            train(_config(tiny_det_dataset, init=str(bad)), tmp_path / "x")
    with pytest.raises(DetectorError, match="YOLOv5n with 3 input channels, this run trains"):
        train(_config(tiny_det_dataset, init=str(src), size="s"), tmp_path / "x")
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("tau", [2000.0, 50.0])
def test_ema_ramp_follows_its_tau(tau):
    """ModelEMA of weights that grow by 1 per update (w_k = k): it follows YOLOv5's ramp
    d_k = 0.9999 (1 - exp(-k / tau)), ema_k = d_k ema_(k-1) + (1 - d_k) k. After a 325-update
    run (runs/det7's length) tau 2000 lags the weights by under one update (no averaging),
    tau 50 by tens of updates (an average over the last epochs)."""
    from hsuav.trackers.detector.train import ModelEMA

    model = torch.nn.Linear(1, 1, bias=False)
    torch.nn.init.zeros_(model.weight)
    ema = ModelEMA(model, tau=tau)
    want, n = 0.0, 325
    for k in range(1, n + 1):
        torch.nn.init.constant_(model.weight, float(k))
        ema.update(model)
        d = 0.9999 * (1 - np.exp(-k / tau))
        want = d * want + (1 - d) * k
    got = ema.ema.weight.item()
    assert got == pytest.approx(want, rel=1e-5)
    assert (n - got < 1.0) if tau == 2000.0 else (n - got > 20.0)
    assert (HYP_SCRATCH_LOW["ema_tau"], HYP_SCRATCH_LOW["ema_decay"]) == (2000.0, 0.9999)

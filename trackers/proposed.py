"""The proposed tracker of Sun et al. (Front. Phys. 12:1341353, 2024, sec. 2.2 and Fig. 8):
front end (PCA+BM3D denoising, PCA pan-sharpening) -> KCF (fHOG) for translation + DSST for
scale -> a failure test on the correlation response -> global re-detection with YOLOv5 when lost.
docs/proposed.md has the design, the parameters and every choice the paper leaves open.

Per frame, while tracking:
  1. Front end on the search region only (``frontend_region="window"``, default) or on the whole
     frame (``"frame"``): the cube crop around the target is denoised (hsuav.trackers.preprocess
     .denoise, PCA+BM3D) and pan-sharpened with the pan crop (fusion.pca_pansharpen), giving a
     local frame on the pan grid. The region holds KCF's whole search window plus a margin, so
     what KCF sees does not depend on the region; only the cost does.
  2. KCF + DSST (hsuav.trackers.dsst.KCFDSST, published parameters) update on the local frame.
  3. Failure test: the response's peak-to-sidelobe ratio (``failure_metric="psr"``) or its peak
     value (``"peak"``) below ``failure_threshold`` means lost. A lost frame is not learned: the
     filters are restored to their state before the frame ("the frame is skipped").
While lost: the ONNX detector (trackers/detector, onnxruntime) runs on the whole frame; each
detection with confidence >= det_conf inside the motion gate (a radius of gate + gate_growth x
frames lost target diagonals around the last good centre) is scored (1 - app_weight) x
confidence + app_weight x appearance, appearance = normalised cross-correlation of its grey
patch with the template of the last good frame; the best one with appearance >= min_appearance
re-initialises KCF and DSST. Until then the last box is reported with confidence 0.

init="gt" (default, OTB protocol) starts on the given box; init="detect" (the paper's) ignores
it and starts on the most confident detection of the first frame (lost until there is one).
Boxes in and out are on the cube grid; internally the filters work on the tracking grid (the
pan grid when fusing).
"""

from __future__ import annotations

import copy
import functools
import math
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path

import numpy as np

from hsuav.boxes import Box
from hsuav.trackers.base import Frame, Prediction, Tracker, TrackerError, register
from hsuav.trackers.dsst import KCFDSST, KCFDSSTParams
from hsuav.trackers.kcf import KCF

# The shipped detector (results/models/README.md: how it was made), package data of hsuav.models
# so that it is there in a wheel install too; a path parameter overrides it.
DEFAULT_MODEL = Path(str(files("hsuav.models") / "detector-n.onnx"))
REGION_MARGIN = 8  # tracking-grid pixels around the search window (fHOG border cells)
TEMPLATE_SIZE = 24  # appearance template side, pixels


@dataclass
class ProposedParams(KCFDSSTParams):
    """KCF's and DSST's published parameters plus the paper's pipeline (docs/proposed.md)."""

    model: str = ""  # ONNX detector; "" = DEFAULT_MODEL
    fuse: bool = True  # PCA pan-sharpening front end (tracking on the pan grid)
    denoise: bool = True  # PCA+BM3D front end
    bm3d_search_window: int = 15  # BM3D's N_S (Dabov 2007: 39; 15 is ~3x faster on a window)
    frontend_region: str = "window"  # window | frame
    scale_filter: bool = True  # DSST (off: KCF alone)
    redetect: bool = True
    init: str = "gt"  # gt | detect
    failure_metric: str = "psr"  # psr | peak
    failure_threshold: float = 4.0  # chosen on the detector set's val split (docs/proposed.md)
    det_conf: float = 0.25
    det_iou: float = 0.45
    app_weight: float = 0.5
    min_appearance: float = 0.2
    gate: float = 3.0
    gate_growth: float = 1.0
    threads: int = 1  # threads of the detector (onnxruntime) and of BM3D (numba)


@functools.lru_cache(maxsize=4)
def _detector(path: str, threads: int):
    """One onnxruntime session per model file and process (a bench reuses it across sequences)."""
    from hsuav.trackers.detector.infer import OnnxDetector

    return OnnxDetector(path, threads=threads)


def _grey_template(cube: np.ndarray, box: tuple[float, float, float, float]) -> np.ndarray | None:
    """Zero-mean, unit-norm grey (pseudo-colour rgb2gray) patch of `box` on the raw cube grid,
    resized to TEMPLATE_SIZE^2; None when the box has no pixel in the frame."""
    import cv2

    from hsuav.views import pseudo_colour_bands

    h, w = cube.shape[:2]
    x0, y0 = max(int(math.floor(box[0])), 0), max(int(math.floor(box[1])), 0)
    x1 = min(int(math.ceil(box[0] + box[2])), w)
    y1 = min(int(math.ceil(box[1] + box[3])), h)
    if x1 - x0 < 1 or y1 - y0 < 1:
        return None
    b1, bm, bp = pseudo_colour_bands(cube.shape[2])
    crop = cube[y0:y1, x0:x1]
    grey = 0.2989 * crop[..., bp] + 0.5870 * crop[..., bm] + 0.1140 * crop[..., b1]
    t = cv2.resize(
        grey.astype(np.float32), (TEMPLATE_SIZE, TEMPLATE_SIZE), interpolation=cv2.INTER_AREA
    )
    t -= t.mean()
    n = float(np.linalg.norm(t))
    return t / n if n > 0 and math.isfinite(n) else None


class _FrontEnd:
    """Denoise + fuse a region of a frame into a local tracking frame (module docstring)."""

    def __init__(self, p: ProposedParams) -> None:
        from hsuav.trackers.preprocess.bm3d import BM3DParams
        from hsuav.trackers.preprocess.denoise import DenoiseParams

        self.p = p
        bm3d = BM3DParams(search_window=int(p.bm3d_search_window))
        bm3d.validate()
        self.denoise_params = DenoiseParams(nan_policy="fill", bm3d=bm3d)

    def grid(self, frame: Frame) -> int:
        return int(frame.pan_scale) if self.p.fuse and frame.pan is not None else 1

    def local(
        self, frame: Frame, region: tuple[int, int, int, int] | None
    ) -> tuple[Frame, int, int]:
        """(local frame on the tracking grid, its x and y offset there). region: cube-grid
        x0, y0, x1, y1 (None = whole frame)."""
        g = self.grid(frame)
        x0, y0, x1, y1 = region if region is not None else (0, 0, frame.width, frame.height)
        cube = frame.cube[y0:y1, x0:x1]
        if self.p.denoise and min(cube.shape[:2]) >= 8:
            import numba

            from hsuav.trackers.preprocess.denoise import denoise_cube

            # BM3D's numba kernels run in parallel; on a small window the thread pool costs more
            # than it gives (32x32 crop, 2 shared cores: 840 ms with 2 threads, 115 ms with 1)
            old = numba.get_num_threads()
            numba.set_num_threads(min(max(int(self.p.threads), 1), old))
            try:
                cube, _ = denoise_cube(cube, self.denoise_params)
            finally:
                numba.set_num_threads(old)
        if g > 1:
            from hsuav.trackers.preprocess.fusion import pca_pansharpen

            pan = frame.pan[y0 * g : y1 * g, x0 * g : x1 * g]
            cube = pca_pansharpen(cube, pan, g, nan_policy="fill")
        local = Frame(
            cube=np.ascontiguousarray(cube, np.float32),
            wavelengths_nm=frame.wavelengths_nm,
            pan=None,
            pan_scale=1,
            index=frame.index,
        )
        return local, x0 * g, y0 * g

    def region(self, frame: Frame, cx: float, cy: float, half_w: float, half_h: float):
        """Cube-grid region holding a tracking-grid window of half sizes around (cx, cy)."""
        if self.p.frontend_region == "frame":
            return None
        g = self.grid(frame)
        m = REGION_MARGIN
        x0 = max(int(math.floor((cx - half_w - m) / g)), 0)
        y0 = max(int(math.floor((cy - half_h - m) / g)), 0)
        x1 = min(int(math.ceil((cx + half_w + m) / g)), frame.width)
        y1 = min(int(math.ceil((cy + half_h + m) / g)), frame.height)
        if x1 - x0 < 2 or y1 - y0 < 2:
            return None
        return x0, y0, x1, y1


@register("proposed", ProposedParams)
class Proposed(Tracker):
    """Sun et al. (2024)'s tracker: front end, KCF + DSST, failure test, YOLOv5 re-detection.

    view: the cube (with the pan frame): the front end builds the fused view itself."""

    view = "cube"

    def __init__(self, params: ProposedParams | None = None) -> None:
        super().__init__(params)
        p = self.params
        if p.frontend_region not in ("window", "frame"):
            raise TrackerError(f"{self.name}: frontend_region must be window or frame")
        if p.init not in ("gt", "detect"):
            raise TrackerError(f"{self.name}: init must be gt or detect, got {p.init!r}")
        if p.failure_metric not in ("psr", "peak"):
            raise TrackerError(f"{self.name}: failure_metric must be psr or peak")
        self.front = _FrontEnd(p)
        self.detector = None
        self.stats = {"frames": 0, "lost_frames": 0, "detector_runs": 0, "redetections": 0}

    # ---------------------------------------------------------------- detector
    def _load_detector(self):
        path = Path(self.params.model) if self.params.model else DEFAULT_MODEL
        self.detector = _detector(str(path), int(self.params.threads))
        return self.detector

    def _detect(self, frame: Frame):
        self.stats["detector_runs"] += 1
        return self.detector.detect(frame, self.params.det_conf, self.params.det_iou)

    # ---------------------------------------------------------------- filters
    def _new_filter(self, white: float) -> KCF:
        """KCF(+DSST) with our parameters; white: the DN that maps to 1 (from the raw frame, so
        that the filter sees the same scale whatever region the front end processed)."""
        p = self.params
        cls = KCFDSST if p.scale_filter else KCF
        kw = {k: getattr(p, k) for k in cls.Params.__dataclass_fields__}
        if p.white_dn <= 0:
            kw["white_dn"] = white
        return cls(cls.Params(**kw))

    def _window_half(self, trk: KCF | None, w: float, h: float) -> tuple[float, float]:
        """Half sizes (tracking grid) of KCF's search window; DSST's largest scale sample
        (a^16 = 1.37 x the target) lies inside it (the window is 1 + padding = 2.5 x)."""
        if trk is None:
            f = 1 + self.params.padding
            return w * f / 2, h * f / 2
        s = trk.img_scale * trk.scale
        return trk.win[0] * s / 2, trk.win[1] * s / 2

    def _start(self, frame: Frame, box: tuple[float, float, float, float]) -> None:
        """(Re-)initialise KCF and DSST on a cube-grid box."""
        g = self.front.grid(frame)
        bx, by, bw, bh = (v * g for v in box)
        hw, hh = self._window_half(None, bw, bh)
        local, ox, oy = self.front.local(
            frame, self.front.region(frame, bx + bw / 2, by + bh / 2, hw, hh)
        )
        from hsuav.trackers.patches import white_level

        self.trk = self._new_filter(white_level(frame.cube))
        self.trk.init(local, Box(bx - ox, by - oy, bw, bh))
        self.trk.cx += ox
        self.trk.cy += oy
        self.g = g
        self.lost = False
        self.lost_for = 0
        self.last_box = tuple(float(v) for v in box)
        self.template = _grey_template(frame.cube, self.last_box)

    def _track(self, frame: Frame) -> tuple[Prediction | None, float]:
        """One KCF(+DSST) step on the front end's local frame; (prediction on the cube grid or
        None when the failure test fails, the test's value)."""
        trk = self.trk
        w, h = trk.target_size()
        region = self.front.region(frame, trk.cx, trk.cy, *self._window_half(trk, w, h))
        local, ox, oy = self.front.local(frame, region)
        saved = self._snapshot(trk)
        trk.cx -= ox
        trk.cy -= oy
        pred = trk.update(local)
        trk.cx += ox
        trk.cy += oy
        value = pred.psr if self.params.failure_metric == "psr" else pred.peak
        if not math.isfinite(value) or value < self.params.failure_threshold:
            self._restore(trk, saved)
            return None, value
        b = pred.box
        box = ((b.x + ox) / self.g, (b.y + oy) / self.g, b.w / self.g, b.h / self.g)
        return Prediction(Box(*box), pred.confidence, pred.peak, pred.psr, dict(pred.extra)), value

    @staticmethod
    def _snapshot(trk: KCF) -> dict:
        state = {k: copy.copy(v) for k, v in vars(trk).items()}
        sf = getattr(trk, "scale_filter", None)
        if sf is not None:
            state["_scale_filter_state"] = {k: copy.copy(v) for k, v in vars(sf).items()}
        return state

    @staticmethod
    def _restore(trk: KCF, state: dict) -> None:
        sf_state = state.pop("_scale_filter_state", None)
        vars(trk).update(state)
        if sf_state is not None:
            vars(trk.scale_filter).update(sf_state)

    # ---------------------------------------------------------------- re-detection
    def _choose(self, frame: Frame, dets) -> tuple[tuple[float, ...], float] | None:
        """The detection to restart on (cube-grid box, score) or None (module docstring)."""
        p = self.params
        best, best_score = None, -math.inf
        for box, conf in zip(dets.boxes, dets.scores):
            box = tuple(float(v) for v in box)
            if box[2] <= 0 or box[3] <= 0:
                continue
            app = 1.0
            if self.last_box is not None:
                lx, ly, lw, lh = self.last_box
                radius = math.hypot(lw, lh) * (p.gate + p.gate_growth * self.lost_for)
                d = math.hypot(box[0] + box[2] / 2 - lx - lw / 2, box[1] + box[3] / 2 - ly - lh / 2)
                if d > radius:
                    continue
            if self.template is not None:
                cand = _grey_template(frame.cube, box)
                app = float(np.vdot(self.template, cand)) if cand is not None else -1.0
                if app < p.min_appearance:
                    continue
            score = (1 - p.app_weight) * float(conf) + p.app_weight * max(app, 0.0)
            if score > best_score:
                best, best_score = (box, float(conf)), score
        return best

    def _lost_prediction(self, frame: Frame) -> Prediction:
        if self.last_box is None:  # init=detect before any detection: claim nothing
            cx, cy = frame.width / 2, frame.height / 2
            return Prediction(Box(cx - 0.5, cy - 0.5, 1.0, 1.0), 0.0, extra={"lost": True})
        x, y, w, h = self.last_box
        w, h = min(w, frame.width), min(h, frame.height)
        x = min(max(x, 0.0), frame.width - w)  # kept inside the frame (base.Tracker contract)
        y = min(max(y, 0.0), frame.height - h)
        return Prediction(Box(x, y, w, h), 0.0, extra={"lost": True})

    # ---------------------------------------------------------------- API
    def init(self, frame: Frame, box: Box) -> None:
        p = self.params
        self.stats = {"frames": 1, "lost_frames": 0, "detector_runs": 0, "redetections": 0}
        self.trk, self.last_box, self.template, self.lost_for = None, None, None, 0
        box = self.check_init_box(frame, box)
        if p.redetect or p.init == "detect":
            self._load_detector()
        if p.init == "detect":
            dets = self._detect(frame)
            self.lost = True
            if len(dets):
                self._start(frame, tuple(float(v) for v in dets.boxes[0]))
            return
        self._start(frame, box.as_tuple())

    def update(self, frame: Frame) -> Prediction:
        p = self.params
        self.stats["frames"] += 1
        if not self.lost:
            pred, value = self._track(frame)
            if pred is not None:
                self.last_box = pred.box.as_tuple()
                t = _grey_template(frame.cube, self.last_box)
                self.template = t if t is not None else self.template
                return pred
            if not p.redetect:  # ablation: no re-detection, hold the box, keep trying KCF
                self.stats["lost_frames"] += 1
                return self._lost_prediction(frame)
            self.lost, self.lost_for = True, 0
        self.stats["lost_frames"] += 1
        self.lost_for += 1
        found = self._choose(frame, self._detect(frame)) if self.detector is not None else None
        if found is None:
            return self._lost_prediction(frame)
        box, conf = found
        self.stats["redetections"] += 1
        self._start(frame, box)
        return Prediction(Box(*box), conf, extra={"redetected": True})


@dataclass
class ProposedNoRedetectParams(ProposedParams):
    redetect: bool = False


@register("proposed-noredetect", ProposedNoRedetectParams)
class ProposedNoRedetect(Proposed):
    """Ablation: no re-detection (a failed frame is not learned; KCF keeps searching)."""


@dataclass
class ProposedNoDSSTParams(ProposedParams):
    scale_filter: bool = False


@register("proposed-nodsst", ProposedNoDSSTParams)
class ProposedNoDSST(Proposed):
    """Ablation: KCF without the DSST scale filter."""


@dataclass
class ProposedNoDenoiseParams(ProposedParams):
    denoise: bool = False


@register("proposed-nodenoise", ProposedNoDenoiseParams)
class ProposedNoDenoise(Proposed):
    """Ablation: no PCA+BM3D denoising."""


@dataclass
class ProposedNoFusionParams(ProposedParams):
    fuse: bool = False


@register("proposed-nofusion", ProposedNoFusionParams)
class ProposedNoFusion(Proposed):
    """Ablation: no pan-sharpening (tracking on the cube grid)."""


@dataclass
class ProposedInitDetectParams(ProposedParams):
    init: str = "detect"


@register("proposed-detect", ProposedInitDetectParams)
class ProposedInitDetect(Proposed):
    """The paper's start: the first confident detection instead of the given box."""

    starts_on_detection = True  # the given box is not used (tests/trackers/test_contract.py)

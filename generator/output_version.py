"""The generator's output version: which rendering of a config a dataset holds.

A dataset's identity (:func:`hsuav.dataset.dataset_identity`) is its config hash *and* the
version of the generator code that rendered it. The config hash alone does not say which
rendering a folder holds: the same config rendered by a changed renderer, scene, planner or
camera model gives other frames or other ground truth under the same hash, and a baseline
recorded on one rendering would silently pair with another (it happened: a trajectory change
left results/ci_baseline.json's dataset hash unchanged).

**Bump OUTPUT_VERSION** (by one) with every change that alters what ``hsuav generate`` writes
for an unchanged config: frame values (renderer, materials, sky, backgrounds, camera and noise
model, quantisation) or ground truth (planner, trajectories, events, boxes, attributes).
Refactors that keep the output keep the version. The guard is
tests/generator/test_output_version.py: it renders tests/data/tiny.yaml (96x56, 3 frames) and
compares its fingerprint (per-band statistics with a tolerance, ground-truth columns) with the one
recorded for this version in tests/data/generator_fingerprints.json, and fails when the output
changed without a bump. After bumping, record the new version's fingerprint with::

    .venv/bin/python tests/generator/test_output_version.py --record

Recording refuses to overwrite a version's fingerprint with a different one (bump first).

Where it is used: dataset.json and every meta.json record it as ``generator_output_version``;
``generate`` refuses to continue a folder rendered by another version; the dataset hash that bench
runs and baselines carry includes it, and ``hsuav check`` and ``hsuav reproduce`` name it when
they refuse a pairing.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hsuav.identity import IdentityError

# History: 1, the first recorded version (session 3's scenes, auto-exposure, visibility redraws);
# 2, motion-blurred frames of stratified-sampler presets (default, high) render each sub-frame at
# RenderQuality.subframe_spp (never below the sampler's strata floor) instead of spp / subframes.
# Draft frames (independent sampler), and so tests/data/tiny.yaml's fingerprint, are unchanged.
# 3, the auto-exposure meters a film binned 2x2 and 3x3 median-filtered against MC noise; coated
# glazing without negative radiance (plastic's nonlinear series); building facade clutter
# (soiling, brickwork, window frames, sills, blinds; generator/facade.py); the glass background's
# distant skyline.
# 4, session 5: rotor discs whose per-face opacity follows rotor speed x the frame's exposure
# (the auto-exposure meters a cube preview of frame 0), position lights (position_lights.py),
# building balconies and room cavities, curtain-wall pane interiors and spandrels, wood
# understorey, the sky view's town horizon; blurred control-variate frames render each sub-frame
# at RenderQuality.subframe_spp from the sharp count (default/high only).
# 5, session 6: rotor-disc faces below 1e-4 opacity leave the geometry each sub-frame (no solid
# disc shadows) and ground truth counts a disc face only where it is >= 0.5 opaque over the
# frame's exposure (boxes, distractor boxes and the BC flag too); the AE preview renders at a
# quarter of the samples; an independent-sampler sub-frame renders >= 1 sample; background
# sub-streams (clutter, pane interiors, skyline, horizon, understorey) spawn from the layout
# stream; the building view's street, parked cars, rainwater goods, street trees and town.
# 6, session 8: camera pans and tripod jitter are an image shift of the sensor (principal-point
# offset in 0.5-px steps, CameraPointing.image_shift) instead of a turn of the boresight, so
# ground truth of pan and jitter sequences moves with the new model; their frames take the
# clean-background control variate (default/high), its clean background rendered once over
# the pan's whole window (super-resolved 2x2 on the cube where a shift is a half pixel). Camera
# tracking is an image shift too (its frames take the control variate while the shift window
# stays within plan.MAX_WINDOW_AREA frames); default and spectral render 16 clean-background
# renders per half (was 8), high 64 (was 32).
# 7, session 9: at presets with a budget (default, high, spectral) the clean background's render
# count is measured per pose (StaticBackground.clean_renders) and control-variate frames render
# the difference again at the full count in boxes around the movers (mover_window.py); draft
# and legacy frames, and so tests/data/tiny.yaml's fingerprint, are unchanged.
OUTPUT_VERSION = 7
FIELD = "generator_output_version"  # the key in dataset.json, meta.json, identities, baselines


class OutputVersionError(IdentityError):
    """A folder rendered by another generator output version than this code renders."""


def describe(version: Any) -> str:
    """'version N', or what it means that none is recorded."""
    if version is None:
        return "an unrecorded version (made before hsuav recorded generator output versions)"
    return f"version {version}"


def check_output_version(folder: Path | str, recorded: Any, where: str = "dataset.json") -> None:
    """Refuse to continue `folder` when `recorded` (read from its `where`) is not
    OUTPUT_VERSION, naming both."""
    if recorded != OUTPUT_VERSION:
        raise OutputVersionError(
            f"{folder}: {where} says it was rendered by generator output {describe(recorded)}, "
            f"this generator renders version {OUTPUT_VERSION} (frames or ground truth differ for "
            "the same config); rerun with --force to rebuild it, or write to another folder"
        )

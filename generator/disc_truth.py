"""Which rotor-disc faces ground truth counts as target (hsuav.generator.world: the mask,
box and silhouette of each frame).

A disc face counts where its blade coverage over the frame's whole exposure is at least
uav.TRUTH_OPACITY (0.5): the blades cover it at least half the time. Fainter faces are
collapsed onto their motor centre (uav.drop_faces), so a ray through them goes on to whatever
lies behind, and they leave the target's box and silhouette (the centre lies inside the
target anyway). Times in seconds, vertices in metres (world frame). The planner
(hsuav.generator.plan_visibility) still counts the whole disc: it runs before the exposure is
known, and its counts only decide whether a draw shows the target.
"""

from __future__ import annotations

import numpy as np

from hsuav.generator import uav


def planned_exposure_s(plan, k: int) -> float:
    """Frame k's exposure before any auto-exposure: a motion-blur frame's blur exposure, else
    the configured exposure times the exposure-step factor."""
    if plan.subframes[k] > 1:
        return float(plan.blur_exposure[k])
    return plan.cam.config.exposure_s * float(plan.exposure_factor[k])


def frame_opacity(part: uav.Part, t_mid: float, exposure_s: float) -> np.ndarray:
    """(F,) a rotor-disc part's face opacities over the exposure centred on t_mid."""
    return uav.disc_opacity(part, t_mid - exposure_s / 2, t_mid + exposure_s / 2)


def truth_vertices(
    mover, t: float, t_mid: float, exposure_s: float, threshold: float = uav.TRUTH_OPACITY
) -> list[np.ndarray]:
    """The mover's part vertices at t with the disc faces whose opacity over the exposure
    centred on t_mid is below `threshold` collapsed (uav.drop_faces); other parts as they are.
    threshold 0 keeps every face (the whole disc geometry: the planner's visibility rule)."""
    return [
        uav.drop_faces(p, v, frame_opacity(p, t_mid, exposure_s) >= threshold) if p.rotors else v
        for p, v in zip(mover.parts, mover.vertices(t))
    ]

"""Which rotor-disc faces ground truth counts as target (hsuav.generator.world: the mask,
box and silhouette of each frame).

A disc face counts where its blade coverage over the frame's whole exposure is at least
uav.TRUTH_OPACITY (0.5): the blades cover it at least half the time. Fainter faces are
collapsed onto their motor centre (uav.drop_faces), so a ray through them goes on to whatever
lies behind, and they leave the mover's silhouette and box. The box spans only the vertices of
counted faces (box_points): the collapsed faces' point, the disc centre 1 cm above the motor,
lies outside the airframe (up to 1 cm, ahead of a fixed wing's nose), so keeping it would
stretch the box. The same rule boxes the distractors (World.distractor_boxes, the BC flag).
Times in seconds, vertices in metres (world frame). The planner
(hsuav.generator.plan_visibility) still counts the whole disc: it runs before the exposure is
known, and its counts only decide whether a draw shows the target.
"""

from __future__ import annotations

import numpy as np

from hsuav.generator import uav


def frame_opacity(part: uav.Part, t_mid: float, exposure_s: float) -> np.ndarray:
    """(F,) a rotor-disc part's face opacities over the exposure centred on t_mid."""
    return uav.disc_opacity(part, t_mid - exposure_s / 2, t_mid + exposure_s / 2)


def counted(
    mover, t: float, t_mid: float, exposure_s: float, threshold: float = uav.TRUTH_OPACITY
) -> list[tuple[np.ndarray, np.ndarray | None]]:
    """Per part of the mover at t: its vertices with the disc faces whose opacity over the
    exposure centred on t_mid is below `threshold` collapsed (uav.drop_faces), and for a disc
    part the (F,) bool mask of the faces counted (None for other parts, counted whole).
    threshold 0 keeps every face (the whole disc geometry: the planner's visibility rule)."""
    out: list[tuple[np.ndarray, np.ndarray | None]] = []
    for p, v in zip(mover.parts, mover.vertices(t)):
        if p.rotors:
            keep = frame_opacity(p, t_mid, exposure_s) >= threshold
            out.append((uav.drop_faces(p, v, keep), keep))
        else:
            out.append((v, None))
    return out


def box_points(mover, parts_counted: list[tuple[np.ndarray, np.ndarray | None]]) -> np.ndarray:
    """(M, 3) the vertices the mover's amodal box spans, from `counted`: every vertex of a
    plain part, of a disc part only the vertices of counted faces (none when all dropped)."""
    return np.concatenate(
        [
            v if keep is None else v[np.unique(p.faces[keep])]
            for p, (v, keep) in zip(mover.parts, parts_counted)
        ]
    )

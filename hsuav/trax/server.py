"""An hsuav tracker as a TraX server (``hsuav trax-server TRACKER``), with vot-trax's Server.

The server announces rectangles, file-path images and the ``color`` channel; its metadata says
``hsuav.cube = npy``, so an hsuav client sends the cube path with every frame (hsuav.trax.frames).
A client that sends only the colour image (the VOT toolkit) is served when the cube file lies
beside it, as in ``hsuav export vot``. The cube and pan files an hsuav client rewrites in place
are mapped once per sequence and copied out per frame (hsuav.trax.frames.NpyMaps). Each
initialisation creates a fresh tracker (the VOT
toolkit reuses one process for several sequences). Answers are the tracker's box with a
``confidence`` property. An error ends the session with ``quit`` and the reason, which the
client reports; the server's own messages go to stderr, since stdout carries the protocol.
"""

from __future__ import annotations

import math
import sys
from typing import TextIO

from hsuav.boxes import Box
from hsuav.errors import InputError


class TraxServerError(InputError):
    """A request the server cannot serve (no cube, unsupported region); names it."""


def _box_of(region) -> Box:
    from trax.region import Region

    if region.type == Region.RECTANGLE:
        return Box(*(float(v) for v in region.bounds()))
    if region.type == Region.POLYGON:
        xs, ys = zip(*list(region))
        return Box(min(xs), min(ys), max(xs) - min(xs), max(ys) - min(ys))
    raise TraxServerError(f"initialisation region of type {region.type} is not supported")


def _answer(box: Box, confidence: float):
    from trax.region import Rectangle

    props = {} if not math.isfinite(confidence) else {"confidence": f"{confidence:.6g}"}
    return [(Rectangle.create(*box.as_tuple()), props)]


def serve(tracker: str, overrides: dict | None = None, log: TextIO | None = None) -> int:
    """Serve `tracker` over TraX on stdin/stdout until the client quits; returns an exit code."""
    from trax import TraxStatus
    from trax.image import Image
    from trax.region import Region
    from trax.server import Server

    from hsuav.trackers.base import create, make_params
    from hsuav.trax.frames import NpyMaps, load_frame, sequence_info

    log = log or sys.stderr
    make_params(tracker, overrides)  # bad name or parameter: refused before the hello
    server = Server(
        [Region.RECTANGLE],
        [Image.PATH],
        ["color"],
        tracker_name=tracker,
        tracker_description=f"hsuav tracker {tracker}",
        tracker_family="hsuav",
        metadata={"hsuav.cube": "npy"},
    )
    trk, info, t, maps = None, {}, 0, NpyMaps()
    try:
        while True:
            req = server.wait()
            if req.type == TraxStatus.QUIT:
                break
            colour = req.image.get("color") if req.image else None
            path = colour.path() if colour is not None else None
            props = dict(req.properties.dict()) if req.properties is not None else {}
            if req.type == TraxStatus.INITIALIZE:
                info = sequence_info(path, props)
                t = int(props.get("hsuav.frame", 0))
                maps = NpyMaps()  # a new sequence: its files are mapped afresh
                frame = load_frame(path, props, info, t, maps)
                if not req.objects:
                    raise TraxServerError("initialisation without a region")
                box = _box_of(req.objects[0][0])
                trk = create(tracker, overrides)
                trk.init(frame, box)
                server.status(_answer(box, 1.0))
            else:
                if trk is None:
                    raise TraxServerError("frame before initialisation")
                t = int(props.get("hsuav.frame", t + 1))
                pred = trk.update(load_frame(path, props, info, t, maps))
                server.status(_answer(pred.box, pred.confidence))
    except Exception as exc:  # reported to the client as the quit reason, and on stderr
        reason = f"{type(exc).__name__}: {exc}"
        print(f"hsuav trax-server {tracker}: {reason}", file=log, flush=True)
        try:
            server.quit(reason=reason)
        except Exception:
            pass
        return 1
    try:
        server.quit()
    except Exception:
        pass
    return 0

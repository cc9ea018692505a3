"""`hsuav report`: a static HTML report of a scored run that opens from the file system.

Layout (every link relative, no server, no network, no external script or font)::

    <out>/index.html                 leaderboard, breakdowns, plots, the list of sequences
    <out>/report.js, report.css      table sorting (click a header); styling
    <out>/plots/*.png|svg            hsuav.eval.plots curve plots (PNG shown, SVG linked)
    <out>/sequences/<seq>.html       per-sequence scores, a frame strip and an animation
    <out>/sequences/<seq>_strip.png|svg, <seq>.gif
    <out>/metrics.json, metrics_curves.json.gz, leaderboard.csv, leaderboard.md
"""

from __future__ import annotations

import html
from pathlib import Path

import numpy as np

from hsuav import groundtruth as gtmod
from hsuav.eval import leaderboard as lb
from hsuav.eval import plots, stats
from hsuav.eval import results as res

CSS = """body{font-family:sans-serif;margin:1.5em;max-width:75em;color:#222}
table{border-collapse:collapse;margin:0.5em 0 1.5em}th,td{border:1px solid #ccc;padding:3px 7px;
text-align:right}th{background:#eee;cursor:pointer}td:first-child,th:first-child{text-align:left}
.plots img{width:32em;max-width:100%;margin:0 1em 1em 0}.note{color:#666;font-size:90%}
img.strip{max-width:100%}img.anim{image-rendering:pixelated}
"""

JS = """// Click a table header to sort by that column (numbers numerically, '-' last).
(function () {
  function key(cell) {
    var t = cell.textContent.trim(), v = parseFloat(t);
    return isNaN(v) ? t : v;
  }
  function sortBy(table, col, asc) {
    var body = table.tBodies[0], rows = Array.prototype.slice.call(body.rows);
    rows.sort(function (a, b) {
      var x = key(a.cells[col]), y = key(b.cells[col]);
      if (typeof x !== typeof y) { return typeof x === 'number' ? -1 : 1; }
      return (x < y ? -1 : x > y ? 1 : 0) * (asc ? 1 : -1);
    });
    rows.forEach(function (r) { body.appendChild(r); });
  }
  document.querySelectorAll('table.sortable').forEach(function (table) {
    Array.prototype.forEach.call(table.tHead.rows[0].cells, function (th, col) {
      th.addEventListener('click', function () {
        var asc = th.getAttribute('data-asc') !== '1';
        th.setAttribute('data-asc', asc ? '1' : '0');
        sortBy(table, col, asc);
      });
    });
  });
  document.documentElement.setAttribute('data-report-ready', '1');
})();
"""


def _table(head: list[str], rows: list[list[str]], links: dict[str, str] | None = None) -> str:
    e = html.escape
    out = [
        '<table class="sortable"><thead><tr>'
        + "".join(f"<th>{e(h)}</th>" for h in head)
        + "</tr></thead><tbody>"
    ]
    for r in rows:
        cells = []
        for i, c in enumerate(r):
            if i == 0 and links and c in links:
                cells.append(f'<td><a href="{e(links[c])}">{e(c)}</a></td>')
            else:
                cells.append(f"<td>{e(c)}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    return "".join(out) + "</tbody></table>\n"


def _page(title: str, body: str, up: str = "") -> str:
    return (
        f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{html.escape(title)}</title>"
        f'<link rel="stylesheet" href="{up}report.css"></head><body>\n{body}\n'
        f'<script src="{up}report.js"></script></body></html>\n'
    )


def _sequence_table(scores: lb.RunScores, sid: str) -> tuple[list[str], list[list[str]]]:
    head = ["tracker", "CLE px", "DP@20 %", "AUC", "NP", "fps", "status"]
    rows = []
    for t in lb.ranked(scores):
        ts = scores.trackers[t]
        s = ts.per_sequence.get(sid)
        if s is None:
            status = "failed: " + ts.failed[sid] if sid in ts.failed else "missing"
            rows.append([t, "-", "-", "-", "-", "-", status])
        else:
            rows.append(
                [
                    t,
                    lb._f(s.cle, ".1f"),
                    lb._f(100 * s.dp, ".1f"),
                    lb._f(s.auc, ".3f"),
                    lb._f(s.np_auc, ".3f"),
                    lb._f(s.fps, ".1f"),
                    "ok",
                ]
            )
    return head, rows


def _animation(
    seq,
    boxes: dict[str, np.ndarray],
    colours: dict,
    path: Path,
    max_frames: int = 60,
    scale: int = 3,
) -> Path:
    """Animated GIF of the sequence with GT (white) and tracker boxes, nearest upscaling."""
    import cv2
    from PIL import Image

    from hsuav import groundtruth as gtmod

    gt = gtmod.boxes(seq.groundtruth)
    absent = seq.groundtruth["absent"].to_numpy() != 0
    step = max(1, int(np.ceil(seq.n_frames / max_frames)))
    images = []

    def rect(img, b, col):
        x, y, w, h = (float(v) * scale for v in b)
        cv2.rectangle(
            img,
            (int(round(x)), int(round(y))),
            (int(round(x + w)) - 1, int(round(y + h)) - 1),
            col,
            1,
        )

    for t in range(0, seq.n_frames, step):
        img = np.ascontiguousarray(
            np.repeat(np.repeat(plots.frame_rgb(seq, t), scale, 0), scale, 1)
        )
        if not absent[t]:
            rect(img, gt[t], (255, 255, 255))
        for name, b in boxes.items():
            if np.isfinite(b[t]).all() and b[t][2] > 0 and b[t][3] > 0:
                rect(img, b[t], tuple(int(255 * c) for c in colours[name][:3]))
        cv2.putText(img, f"#{t + 1}", (3, 12), cv2.FONT_HERSHEY_PLAIN, 0.8, (255, 255, 0), 1)
        images.append(Image.fromarray(img))
    images[0].save(path, save_all=True, append_images=images[1:], duration=120, loop=0)
    return path


def write_report(scores: lb.RunScores, dataset_root: Path, out: Path, strip_count: int = 4) -> Path:
    """Write the report; returns index.html."""
    from hsuav.dataset import Dataset

    out = Path(out)
    (out / "sequences").mkdir(parents=True, exist_ok=True)
    (out / "report.css").write_text(CSS)
    (out / "report.js").write_text(JS)
    lb.write_outputs(scores, out)
    plot_files = plots.run_plots(scores, out / "plots")
    colours = plots.tracker_colours(list(scores.trackers))
    ds = Dataset(dataset_root)
    e = html.escape

    seq_links = {}
    for sid in scores.sequences:
        seq = ds.sequence(sid)
        boxes = {
            t: res.read_result(scores.run, t, sid, seq.n_frames)[0]
            for t in scores.trackers
            if sid in scores.trackers[t].per_sequence
        }
        plots.strip(
            seq,
            boxes,
            out / "sequences" / f"{sid}_strip",
            colours=colours,
            frames=plots.strip_frames(seq.n_frames, _init(seq), strip_count),
        )
        _animation(seq, boxes, colours, out / "sequences" / f"{sid}.gif")
        legend = ", ".join(
            f'<span style="color:rgb({",".join(str(int(255 * c)) for c in colours[t][:3])})">'
            f"{e(t)}</span>"
            for t in boxes
        )
        body = (
            f'<p><a href="../index.html">&larr; leaderboard</a></p><h1>{e(sid)}</h1>'
            f"<p>{seq.n_frames} frames, {seq.width}x{seq.height}x{seq.n_bands}, background "
            f"{e(scores.backgrounds.get(sid, 'unknown'))}</p>"
            + _table(*_sequence_table(scores, sid))
            + f'<h2>Frames</h2><p class="note">Ground truth dashed white; {legend}.</p>'
            f'<p><a href="{e(sid)}_strip.svg"><img class="strip" src="{e(sid)}_strip.png" '
            f'alt="frame strip of {e(sid)}"></a></p>'
            f'<h2>Animation</h2><p><img class="anim" src="{e(sid)}.gif" '
            f'alt="animation of {e(sid)}"></p>'
        )
        (out / "sequences" / f"{sid}.html").write_text(_page(f"hsuav: {sid}", body, "../"))
        seq_links[sid] = f"sequences/{sid}.html"

    d = scores.dataset
    parts = [
        f"<h1>hsuav leaderboard: {e(scores.run.name)}</h1>",
        f"<p>Dataset <b>{e(str(d.get('name')))}</b> (hash {e(str(d.get('hash')))}), "
        f"{len(scores.sequences)} sequences; protocol <b>{e(scores.protocol.name)}</b>: "
        f"{e(scores.protocol.description)}. Absent ground-truth frames are excluded from every "
        f"metric; scores are sequence means. Paper columns: {e(lb.PAPER_REF)} (their data, "
        f"not this dataset).</p>",
        '<p class="note">Data: <a href="metrics.json">metrics.json</a> (its curves: '
        '<a href="metrics_curves.json.gz">metrics_curves.json.gz</a>), '
        '<a href="leaderboard.csv">leaderboard.csv</a>, '
        '<a href="leaderboard.md">leaderboard.md</a>. Click a column header to sort.</p>',
        "<h2>Overall</h2>",
        _table(*lb.overall_table(scores)),
        "<h2>Per background (AUC / DP@20 %)</h2>",
        _table(*lb.breakdown_table(scores, "background")),
        "<h2>Per attribute (AUC / DP@20 %)</h2>",
        _table(*lb.breakdown_table(scores, "attribute")),
    ]
    if scores.statistics:  # bracketed numbers are intervals; say how, and test the pairs
        st = scores.statistics
        parts += [
            "<h2>Is the difference more than noise? (paired tests)</h2>",
            f'<p class="note">Brackets: {100 * st.level:g} % intervals, {e(st.method)}; '
            f"{st.n_resamples} resamples, seed {st.seed}. Separated: Holm-adjusted p &lt; "
            f"{stats.ALPHA:g}. Shaded bands in the plots: the same intervals, pointwise.</p>",
            _table(*stats.pairwise_table(st, lb.ranked(scores))),
        ]
    parts += ["<h2>Plots</h2>"]
    for group, files in plot_files.items():
        parts.append(f'<h3>{e(group)}</h3><div class="plots">')
        for kind in ("success", "precision"):
            png, svg = files[kind]
            parts.append(
                f'<a href="plots/{e(svg.name)}"><img src="plots/{e(png.name)}" '
                f'alt="{kind} plot, {e(group)}"></a>'
            )
        parts.append("</div>")
    parts.append("<h2>Sequences</h2>")
    parts.append(
        _table(
            ["sequence", "background", "frames scored (best tracker)"],
            [
                [
                    sid,
                    scores.backgrounds.get(sid, "unknown"),
                    str(
                        max(
                            (
                                ts.per_sequence[sid].n_frames
                                for ts in scores.trackers.values()
                                if sid in ts.per_sequence
                            ),
                            default=0,
                        )
                    ),
                ]
                for sid in scores.sequences
            ],
            seq_links,
        )
    )
    index = out / "index.html"
    index.write_text(_page("hsuav leaderboard", "\n".join(parts)))
    return index


def _init(seq) -> int:
    gt = seq.groundtruth
    t0 = gtmod.init_frame(gtmod.boxes(gt), gt["absent"].to_numpy())
    return 0 if t0 is None else t0

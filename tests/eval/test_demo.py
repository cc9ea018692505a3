"""`hsuav demo` and `hsuav reproduce` end to end on a real rendered test-sized dataset.

The demo job (bench the paper's trackers, score with intervals, plots, report, HOT scores,
previews) runs on tests/data/tiny.yaml, whose rendering is the suite's shared `rendered_demo`
dataset copied into the demo folder (generate finds it complete and renders nothing). The report
is opened in headless chromium (tests/eval/test_report.py's harness) and every tracker must be
in its rendered leaderboard. Then the refusals: a folder of another dataset, a run made with
other tracker parameters."""

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from hsuav.eval import reproduce as R
from hsuav.generator.output_version import FIELD, OUTPUT_VERSION
from tests.hostile.conftest import run_cli

ROOT = Path(__file__).resolve().parents[2]
TINY = ROOT / "tests" / "data" / "tiny.yaml"
TWO = ROOT / "tests" / "data" / "two.yaml"


def hsuav(*args):
    return subprocess.run(
        [sys.executable, "-m", "hsuav.cli", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=900,
        env={**os.environ, "COLUMNS": "200"},
    )


@pytest.fixture(scope="module")
def demo(rendered_demo, tmp_path_factory):
    out = tmp_path_factory.mktemp("demo") / "demo"
    shutil.copytree(rendered_demo, out / "dataset")
    r = hsuav("demo", "--out", out, "--config", TINY, "--workers", "1", "--resamples", "200")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    return out, r.stdout


def test_demo_prints_the_leaderboard_and_where_everything_is(demo):
    out, stdout = demo
    names, missing = R.available(list(R.PAPER_TRACKERS))
    assert "proposed" in names or "proposed not available" in stdout
    table = stdout[stdout.index("OTB protocol") : stdout.index("artefacts")]
    for t in names:
        assert re.search(rf"\b{re.escape(t)}\b", table), t
    artefacts = stdout[stdout.index("artefacts") :]
    # the report's index comes first, then the tables, plots and data
    assert artefacts.index("report") < artefacts.index("leaderboard (OTB)")
    assert str(out / "report" / "index.html") in artefacts
    for p in ("report/index.html", "report/plots/success_overall.svg", "hot_protocol/metrics.json"):
        assert (out / p).is_file(), p
    m = json.loads((out / "report" / "metrics.json").read_text())
    assert set(m["trackers"]) == set(names) and m["statistics"]["n_resamples"] == 200
    record = json.loads((out / "reproduction.json").read_text())
    assert record["config_hash"] and set(record["trackers"]) == set(names)
    assert json.loads((out / "hot_protocol" / "metrics.json").read_text())["protocol"] == "hot"


def test_demo_exports_hot_and_previews_and_the_export_imports_back(demo, tmp_path):
    """The demo's HOT export and previews (was test_cli's own demo run on a fresh render: the
    same command on the same config, so it shares this module's run)."""
    out, stdout = demo
    sid = "building_test_000"
    assert (out / "hot" / sid / "HSI" / "0003.png").is_file()
    assert (out / "preview" / f"{sid}_0000_pseudo.png").is_file()
    assert (out / "preview" / f"{sid}.gif").is_file()
    assert "HOT export" in stdout
    rt = hsuav("import", "hot", out / "hot", "--out", tmp_path / "back")
    assert rt.returncode == 0, rt.stderr
    assert hsuav("validate", tmp_path / "back", "--deep").returncode == 0


def test_demo_report_in_chromium_shows_every_tracker(demo, tmp_path):
    from tests.eval.test_report import browse, problems

    out, _ = demo
    names, _ = R.available(list(R.PAPER_TRACKERS))
    pages, errors = browse(out / "report" / "index.html", tmp_path)
    assert problems(pages) == [] and errors == []
    # the DOM after report.js ran, as chromium renders it: every tracker in the leaderboard
    from tests.eval.test_report import FLAGS, chromium

    dom = subprocess.run(
        [
            chromium(),
            *FLAGS,
            f"--user-data-dir={tmp_path / 'p2'}",
            (out / "report" / "index.html").as_uri(),
        ],
        capture_output=True,
        text=True,
        timeout=180,
    ).stdout
    overall = dom[dom.index("<h2>Overall</h2>") : dom.index("<h2>Per background")]
    shown = set(re.findall(r"<tr><td>([^<]+)</td>", overall))
    assert shown == set(names), (shown, names)


def test_export_writes_the_committed_tables(demo, tmp_path):
    out, _ = demo
    files = R.export_tables(R.Layout(out), tmp_path / "paper")
    rel = {str(p.relative_to(tmp_path / "paper")) for p in files}
    for name in (
        "leaderboard.md",
        "leaderboard.csv",
        "metrics.json",
        "metrics_curves.json.gz",
        "hot/leaderboard.md",
        "hot/metrics_curves.json.gz",
        "per_background.csv",
        "per_attribute.csv",
        "dataset.json",
        "plots/success_overall.png",
        "plots/precision_overall.svg",
    ):
        assert name in rel, name
    ident = json.loads((tmp_path / "paper" / "dataset.json").read_text())
    assert ident["dataset"]["generator_version"] and ident["dataset"]["hash"]
    assert "path" not in ident["dataset"]
    head, *rows = (tmp_path / "paper" / "per_background.csv").read_text().splitlines()
    assert rows and all(",background," in r for r in rows)


def test_reproduce_resumes_and_refuses_another_dataset_or_other_parameters(demo, tmp_path):
    out, _ = demo
    # resuming the finished demo folder renders and tracks nothing
    r = hsuav("reproduce", "--config", TINY, "--out", out, "--trackers", "csk", "--workers", "1")
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    assert "0 rendered" in r.stdout and "1 already complete" in r.stdout

    # the refusals run in this process (tests/hostile's runner, the same central handler; a
    # subprocess each cost ~8 s under load): one clean line each
    def refused(*args) -> str:
        o = run_cli("reproduce", "--config", *args)
        assert o.clean_failure() is None, f"{o.clean_failure()}: {o.stdout[-2000:]}{o.stderr}"
        return o.error_lines[0]

    # a folder holding another config's dataset: refused before anything is rendered
    line = refused(TWO, "--out", out, "--trackers", "csk")
    assert "holds dataset 'tiny'" in line and "use another --out" in line

    # the same config rendered by another generator output version: refused, naming both
    ver = tmp_path / "ver"
    shutil.copytree(out / "dataset", ver / "dataset")
    index = json.loads((ver / "dataset" / "dataset.json").read_text())
    (ver / "dataset" / "dataset.json").write_text(json.dumps({**index, FIELD: 0}))
    line = refused(TINY, "--out", ver, "--trackers", "csk")
    assert f"generator output version 0, this generator renders version {OUTPUT_VERSION}" in line

    # a run folder made with other parameters for a tracker: refused, nothing mixed
    other = tmp_path / "other"
    shutil.copytree(out / "dataset", other / "dataset")
    b = hsuav(
        "bench",
        other / "dataset",
        "--trackers",
        "csk",
        "--param",
        "csk.padding=2",
        "--out",
        other / "run",
        "--workers",
        "1",
    )
    assert b.returncode == 0, b.stdout + b.stderr
    before = sorted(p.name for p in (other / "run" / "csk").iterdir())
    line = refused(TINY, "--out", other, "--trackers", "csk")
    assert "tracker 'csk' was run with other parameters" in line and "padding" in line
    assert sorted(p.name for p in (other / "run" / "csk").iterdir()) == before
    assert not (other / "report").exists()

    # an unknown tracker and a dataset folder given as --out
    assert "unknown tracker(s) nope" in refused(TINY, "--out", other, "--trackers", "nope")
    line = refused(TINY, "--out", other / "dataset", "--trackers", "csk")
    assert "holds a dataset itself" in line


def test_the_sequence_summary_counts_attributes_on_present_frames_only():
    """A hand-written four-frame ground truth: frame 2 is absent and carries OCC and OV flags
    (an out-of-view frame does), so they must not count; of the three present frames one is
    OCC (33.3 %), two FM (66.7 %), none OV. Boxes 10x4, 12x6, 20x8 px on the present frames:
    medians 12.0 x 6.0, area 72.0; speeds 1, 3, 8 px/frame: median 3.0, max 8.0."""
    import pandas as pd

    g = pd.DataFrame(
        {
            "absent": [0, 0, 1, 0],
            "w": [10.0, 12.0, 0.0, 20.0],
            "h": [4.0, 6.0, 0.0, 8.0],
            "speed_px": [1.0, 3.0, 50.0, 8.0],
            **{a: [0, 0, 0, 0] for a in R.ATTRIBUTE_COLUMNS},
        }
    )
    g.loc[[1, 2], "OCC"] = 1
    g.loc[2, "OV"] = 1
    g.loc[[0, 3], "FM"] = 1
    row = dict(zip(R.SUMMARY_COLUMNS, R.summary_row("seq_a", "wood", g), strict=True))
    assert row["sequence"] == "seq_a" and row["background"] == "wood" and row["frames"] == "4"
    assert row["absent_pct"] == "25.0"
    assert (row["target_w_px_median"], row["target_h_px_median"]) == ("12.0", "6.0")
    assert row["target_area_px_median"] == "72.0"
    assert (row["speed_px_median"], row["speed_px_max"]) == ("3.0", "8.0")
    assert (row["OCC_pct_present"], row["OV_pct_present"], row["FM_pct_present"]) == (
        "33.3",
        "0.0",
        "66.7",
    )
    assert row["SV_pct_present"] == "0.0"


def test_the_sequence_summary_has_a_row_per_sequence(rendered_demo):
    import io

    import pandas as pd

    from hsuav.dataset import Dataset

    table = pd.read_csv(io.StringIO(R.sequence_summary(rendered_demo)))
    assert list(table.columns) == list(R.SUMMARY_COLUMNS)
    assert list(table["sequence"]) == list(Dataset(rendered_demo).ids())

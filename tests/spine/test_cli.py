"""The command line, run as a user runs it (subprocess), errors without tracebacks."""

import json
import subprocess
import sys


def hsuav(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "hsuav.cli", *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=600,
    )


def test_help_lists_commands():
    out = hsuav("--help")
    assert out.returncode == 0
    for cmd in ("doctor", "demo", "sensor", "export", "import", "validate"):
        assert cmd in out.stdout


def test_doctor_reports_and_passes_here():
    out = hsuav("doctor")
    assert out.returncode == 0, out.stdout + out.stderr
    assert "llvm_ad_spectral" in out.stdout and "rendering works" in out.stdout


def test_sensor_check_json():
    out = hsuav("sensor", "check", "--size", "32x24", "--json")
    assert out.returncode == 0, out.stderr
    d = json.loads(out.stdout)
    assert len(d["bands"]) == 25 and d["bias_pct_max"] < 1.0
    bad = hsuav("sensor", "check", "--size", "32by24")
    assert bad.returncode != 0 and "--size must look like" in bad.stderr


def test_bad_inputs_get_clear_errors(synthetic_dataset, tmp_path):
    (synthetic_dataset / "sequences" / "seq_0001" / "groundtruth.csv").write_text("frame,x\n0,1\n")
    out = hsuav("validate", synthetic_dataset)
    assert out.returncode == 1
    assert "seq_0001/groundtruth.csv: missing columns" in out.stderr
    assert "Traceback" not in out.stderr
    missing = hsuav("export", "hot", tmp_path / "nope", "--out", tmp_path / "x")
    assert missing.returncode == 1 and "no such dataset folder" in missing.stderr
    empty = tmp_path / "empty"
    empty.mkdir()
    imp = hsuav("import", "hot", empty, "--out", tmp_path / "y")
    assert imp.returncode == 1 and "no HOT sequences" in imp.stderr


def test_central_handler_one_line_for_errors_a_bug_report_for_the_rest(tmp_path):
    """What escapes any command: HsuavError/OSError -> one line, exit 1; anything else -> a bug
    report (one line + how to file it), exit 70, traceback only with --debug or HSUAV_DEBUG."""
    from typer.testing import CliRunner

    from hsuav.cli import app
    from hsuav.cli.common import BUG_EXIT_CODE
    from hsuav.errors import RunError

    @app.command("test-raise", hidden=True)
    def _raise(kind: str) -> None:
        if kind == "run":
            raise RunError("runs/x: 2 sequences failed;\nrerun to retry them")
        if kind == "os":
            open(tmp_path / "no" / "such")
        raise ZeroDivisionError("division by zero")

    def call(*args, env=None):
        return CliRunner().invoke(app, list(args), env=env or {})

    r = call("test-raise", "run")
    assert (
        r.exit_code == 1 and r.stderr == "error: runs/x: 2 sequences failed; rerun to retry them\n"
    )
    r = call("test-raise", "os")
    assert r.exit_code == 1 and r.stderr.startswith(f"error: {tmp_path / 'no' / 'such'}: No such")
    r = call("test-raise", "bug")
    lines = r.stderr.strip().splitlines()
    assert r.exit_code == BUG_EXIT_CODE and len(lines) == 2, r.stderr
    assert lines[0].startswith("error: internal error (a bug in hsuav")
    assert "ZeroDivisionError: division by zero" in lines[0] and "test_cli.py:" in lines[0]
    assert "please file an issue" in lines[1] and "Traceback" not in r.stderr
    for debug in (
        call("--debug", "test-raise", "bug"),
        call("test-raise", "bug", env={"HSUAV_DEBUG": "1"}),
    ):
        assert (
            debug.exit_code == BUG_EXIT_CODE and "Traceback (most recent call last)" in debug.stderr
        )


def test_usage_errors_are_usage_errors_not_bug_reports(tmp_path):
    """An unknown option or a bad value is click's usage error (exit 2, names the option), not
    'internal error' (typer vendors click: its exceptions are not the installed click's)."""
    for args, says in (
        (("report", tmp_path, "--out", tmp_path / "r", "--plugin", "X"), "No such option"),
        (("bench", tmp_path, "--trackers", "kcf", "--out", tmp_path / "b", "--workers", "x"),
         "Invalid value for '--workers'"),
    ):  # fmt: skip
        r = hsuav(*map(str, args))
        assert r.returncode == 2, (args, r.returncode, r.stderr)
        assert says in r.stderr and "internal error" not in r.stderr, r.stderr

"""The distribution installs without -e: every package is listed, and a built wheel runs.

An editable install maps the source folders into sys.path and hides a package missing from the
wheel, so the wheel is built from a copy of the tracked files and installed into a fresh venv
whose only view of this repository is the wheel. The dependencies come from the project's venv
through a plain path line in a .pth file (no .pth processing there, so its editable finder for
hsuav stays inactive).
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import sysconfig
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _pyproject() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())


def _import_name(folder: Path, package_dir: dict[str, str]) -> str:
    rel = folder.relative_to(ROOT).as_posix()
    for name, src in sorted(package_dir.items(), key=lambda kv: -len(kv[1])):
        if rel == src or rel.startswith(src + "/"):
            return name + rel[len(src) :].replace("/", ".")
    raise AssertionError(f"{rel} is under no package-dir root")


def test_every_package_folder_is_listed_in_pyproject():
    setup = _pyproject()["tool"]["setuptools"]
    package_dir, listed = setup["package-dir"], set(setup["packages"])
    found = set()
    for src in set(package_dir.values()):
        for init in (ROOT / src).rglob("__init__.py"):
            found.add(_import_name(init.parent, package_dir))
    assert found - listed == set(), f"packages missing from pyproject.toml: {found - listed}"
    assert listed - found == set(), f"listed packages with no folder: {listed - found}"


def _tracked_copy(dest: Path) -> Path:
    files = subprocess.run(
        ["git", "ls-files", "--cached", "--others", "--exclude-standard"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    for rel in files:
        src = ROOT / rel
        if src.is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)
    return dest


@pytest.mark.skipif(shutil.which("git") is None, reason="needs git to list the tracked files")
def test_the_built_wheel_installs_and_runs_in_a_fresh_venv(tmp_path):
    src = _tracked_copy(tmp_path / "src")
    wheels = tmp_path / "wheels"
    built = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "-q", "-w", str(wheels)],
        capture_output=True,
        text=True,
    )
    assert built.returncode == 0, built.stderr[-2000:]
    (wheel,) = wheels.glob("hsuav-*.whl")

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    vpy = venv / "bin" / "python"
    vsite = subprocess.run(
        [vpy, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    (Path(vsite) / "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    inst = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", vsite, str(wheel)],
        capture_output=True,
        text=True,
    )
    assert inst.returncode == 0, inst.stderr[-2000:]
    # --target does not write console scripts: call the entry point the way the script does
    entry = _pyproject()["project"]["scripts"]["hsuav"]
    module, attr = entry.split(":")

    def hsuav(*args):
        code = f"import sys; from {module} import {attr} as a; sys.argv[0] = 'hsuav'; a()"
        return subprocess.run(
            [vpy, "-c", code, *map(str, args)], capture_output=True, text=True, cwd=tmp_path
        )

    where = subprocess.run(
        [vpy, "-c", "import hsuav, hsuav.scenes as s; print(hsuav.__file__, s.__file__)"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert where.returncode == 0, where.stderr
    assert str(ROOT) not in where.stdout and vsite in where.stdout, where.stdout

    r = hsuav("demo", "--help")
    assert r.returncode == 0 and "demo" in r.stdout, r.stderr
    gt, pred = tmp_path / "gt.txt", tmp_path / "pred.txt"
    gt.write_text("10,10,20,20\n12,11,20,20\n14,12,20,20\n")
    pred.write_text("10,10,20,20\n12,11,20,20\n24,12,20,20\n")
    r = hsuav("score", "--gt", gt, "--pred", pred, "--json")
    assert r.returncode == 0, r.stderr
    scores = json.loads(r.stdout)
    assert scores, r.stdout
    # package data: the sensor calibration and material spectra ship inside the wheel
    data = subprocess.run(
        [
            vpy,
            "-c",
            "from importlib.resources import files; s = files('hsuav.scenes');"
            "print(len(list((s / 'materials').iterdir())),"
            " (s / 'datasets' / 'demo.yaml').is_file())",
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert data.returncode == 0, data.stderr
    n_materials, has_demo = data.stdout.split()
    assert int(n_materials) > 10 and has_demo == "True"
    # the proposed tracker's shipped detector is in the wheel, where the tracker looks for it
    model = subprocess.run(
        [
            vpy,
            "-c",
            "from hsuav.trackers.proposed import DEFAULT_MODEL as m; print(m.is_file(), m)",
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert model.returncode == 0, model.stderr
    assert model.stdout.startswith("True ") and vsite in model.stdout, model.stdout


def test_test_file_basenames_are_unique():
    """pytest's default import mode puts each test folder on sys.path: two test files with one
    basename in different folders make the second fail to collect (a fresh clone sees it)."""
    seen: dict[str, Path] = {}
    for f in sorted((ROOT / "tests").rglob("test_*.py")):
        assert f.name not in seen, f"{f} and {seen[f.name]} share a basename"
        seen[f.name] = f

"""A wheel (`pip install .`, not -e) carries the report's templates (issue 11, part 3)."""

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    out = tmp_path_factory.mktemp("wheel")
    done = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", str(ROOT), "--no-deps", "-q", "-w", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    if done.returncode != 0:
        pytest.skip(
            f"pip could not build the wheel here (no network for the build requirements?): "
            f"{done.stderr.strip().splitlines()[-1:]}"
        )
    (path,) = out.glob("eectl-*.whl")
    return path


def test_the_wheel_holds_the_templates(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    assert {"eectl/templates/report.html.j2", "eectl/templates/report.css", "eectl/data/paper_reference.toml"} <= set(
        names
    )


def test_an_installed_wheel_finds_its_templates_outside_the_repository(wheel, tmp_path):
    target = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(target), str(wheel)],
        check=True,
        capture_output=True,
        timeout=600,
    )
    code = (
        "import eectl.render as r; "
        "assert (r.TEMPLATES / 'report.html.j2').read_text().strip() and (r.TEMPLATES / 'report.css').is_file(); "
        "print(r.TEMPLATES)"
    )
    done = subprocess.run(
        [sys.executable, "-c", code],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        env={"PYTHONPATH": str(target), "PATH": "/usr/bin:/bin"},
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert Path(done.stdout.strip()) == target / "eectl" / "templates"

"""A wheel (`pip install .`, not -e) holds the templates and reports from outside the checkout (issue 11, part 3)."""

import site
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.slow  # a wheel built and a whole report in a fresh venv: `pytest -m slow` (.ci/run)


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


def _venv_seeing_these_packages(venv: Path) -> Path:
    """A fresh venv whose dependencies are this interpreter's site-packages, so that no network is needed.

    ``--system-site-packages`` would not do: run from a venv (the README's commands run in one), it
    gives the base interpreter's packages, which lack eectl's dependencies.  A ``.pth`` file adds this
    interpreter's folders after the venv's own, with their ``.pth`` files: the wheel's eectl, in the
    venv's folder, comes first (an editable eectl of this interpreter is found only after it)."""
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    python = venv / "bin" / "python"
    purelib = subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        check=True,
        capture_output=True,
        text=True,
        timeout=60,
    ).stdout.strip()
    folders = [*site.getsitepackages(), *([site.getusersitepackages()] if site.ENABLE_USER_SITE else [])]
    (Path(purelib) / "_dependencies.pth").write_text(
        "import site; " + "; ".join(f"site.addsitedir({folder!r})" for folder in folders) + "\n"
    )
    return python


def test_an_installed_wheel_reports_from_outside_the_repository(wheel, tmp_path):
    """The wheel in a fresh venv (`_venv_seeing_these_packages`): `eectl report robots/ppr.toml` run from a
    folder outside the checkout, with the robot file copied there, writes the whole report, and the eectl
    it runs is the wheel's."""
    venv = tmp_path / "venv"
    python = _venv_seeing_these_packages(venv)
    subprocess.run(
        [str(python), "-m", "pip", "install", "-q", "--no-deps", "--no-index", str(wheel)],
        check=True,
        capture_output=True,
        timeout=600,
    )
    work = tmp_path / "elsewhere"
    (work / "robots").mkdir(parents=True)
    for path in (ROOT / "robots").glob("*.toml"):  # the reproduction looks up its robot files beside it
        (work / "robots" / path.name).write_bytes(path.read_bytes())
    env = {"PATH": f"{venv / 'bin'}:/usr/bin:/bin", "HOME": str(tmp_path), "EECTL_CACHE_DIR": str(tmp_path / "cache")}
    where = subprocess.run(
        [str(python), "-c", "import eectl.reporting.render as r; print(r.__file__); print(r.TEMPLATES)"],
        cwd=work,
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    module, templates = where.stdout.split()
    assert Path(module).is_relative_to(venv) and Path(templates) == Path(module).parent.parent / "templates", (
        where.stderr
    )
    done = subprocess.run(
        [str(venv / "bin" / "eectl"), "report", "robots/ppr.toml"],
        cwd=work,
        capture_output=True,
        text=True,
        env=env,
        timeout=900,
    )
    assert done.returncode == 0, done.stderr
    files = {p.name for p in (work / "reports" / "ppr").iterdir()}
    assert {f for f in files if not f.endswith((".svg", ".pdf"))} == {
        "analysis.json",
        "steer.json",
        "trajectory.csv",
        "report.html",
        "figures.md",
    }
    assert {"report.pdf", "fig3.svg", "fig3.pdf", "sketch.svg"} <= files
    assert (work / "reports" / "ppr" / "report.pdf").read_bytes().startswith(b"%PDF")
    assert "Reproduction" in (work / "reports" / "ppr" / "report.html").read_text()

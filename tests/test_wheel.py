"""The wheel works, not only the checkout: conf/ inside it, and the app runs from an empty folder in a fresh venv."""

import json
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.e2e


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """The project's wheel, built as pip builds it (isolated build environment)."""
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w", str(out), str(ROOT)],
                   check=True, capture_output=True, timeout=300)
    return next(out.glob("fpid-*.whl"))


def test_the_wheel_carries_every_config_file_and_the_sweeper(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    configs = {f"fpid/conf/{path.relative_to(ROOT / 'conf')}" for path in (ROOT / "conf").rglob("*.yaml")}
    assert configs and configs <= names
    assert "hydra_plugins/fpid_sweeper/fpid_sweeper.py" in names
    assert not any(name.startswith(("tests/", "runs/")) for name in names)


def test_the_installed_wheel_runs_the_paper_experiment_from_an_empty_folder(wheel, tmp_path):
    """A fresh venv with the wheel alone (its dependencies seen from this venv, so the test takes seconds)."""
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120)
    python = venv / "bin" / "python"
    subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "--quiet",
                    str(wheel)], check=True, capture_output=True, timeout=300)
    site = Path(subprocess.run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                               check=True, capture_output=True, text=True).stdout.strip())
    # a path line, not a site dir: this venv's .pth files (the editable checkout's among them) are not read
    (site / "dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    empty = tmp_path / "empty"
    empty.mkdir()
    where = subprocess.run([str(python), "-c", "import fpid, fpid.settings.location as c; print(fpid.__file__); "
                            "print(c.CONFIG_DIR); print(fpid.compose('paper').experiment_name)"],
                           cwd=empty, check=True, capture_output=True, text=True).stdout.split()
    assert where[0].startswith(str(site)) and where[1].startswith(str(site)) and where[2] == "paper"
    command = [str(python), "-m", "fpid.run", "+experiment=paper", "optimizer.budget=60", "progress=false"]
    result = subprocess.run(command, cwd=empty, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-2000:]
    runs = list((empty / "runs" / "paper").iterdir())
    assert len(runs) == 1 and (runs[0] / "metrics.parquet").is_file() and (runs[0] / "figures").is_dir()
    record = json.loads((runs[0] / "run.json").read_text())
    assert record["status"] == "complete" and record["package_version"] == "0.1.0" and "git_commit" not in record

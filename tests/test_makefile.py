"""The Makefile's set-up: PYTHON=... with an existing .venv of another Python rebuilds it, and says so."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.e2e  # every test here starts processes (the app, a sweep, make)

ROOT = Path(__file__).resolve().parents[1]


def test_another_python_rebuilds_the_venv(tmp_path):
    shutil.copy(ROOT / "Makefile", tmp_path / "Makefile")
    (tmp_path / "pyproject.toml").write_text("")
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(tmp_path / ".venv")], check=True)
    other = tmp_path / "python9"
    other.write_text("#!/bin/sh\necho 9.9.9\n")  # answers the version question as another Python would
    other.chmod(0o755)
    result = subprocess.run(["make", "-n", "setup", f"PYTHON={other}"], cwd=tmp_path, capture_output=True, text=True)
    assert "rebuilding .venv" in result.stdout and "9.9.9" in result.stdout
    assert not (tmp_path / ".venv").exists()
    same = subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(tmp_path / ".venv")], check=True)
    assert same.returncode == 0
    result = subprocess.run(["make", "-n", "setup", f"PYTHON={tmp_path / '.venv' / 'bin' / 'python'}"], cwd=tmp_path,
                            capture_output=True, text=True)
    assert "rebuilding" not in result.stdout and (tmp_path / ".venv").exists()

"""The paper run's files are the ones recorded before the layers moved: byte for byte, and value for value."""

import hashlib
import json
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pandas as pd
import pytest
from mcap.reader import make_reader

ROOT = Path(__file__).resolve().parent.parent
RECORD = json.loads((ROOT / "tests" / "data" / "paper_run_digests.json").read_text())
pytestmark = pytest.mark.e2e


def content_digest(path: Path) -> str:
    """SHA-256 of a run file's values (columns, dtypes, numbers; MCAP topics and messages), not of its bytes."""
    digest = hashlib.sha256()
    if path.suffix == ".parquet":
        frame = pd.read_parquet(path)
        for column in frame.columns:
            values = frame[column]
            digest.update(column.encode())
            digest.update(str(values.dtype).encode())
            numeric = pd.api.types.is_numeric_dtype(values) or pd.api.types.is_bool_dtype(values)
            digest.update(values.to_numpy().tobytes() if numeric else "\x00".join(map(str, values)).encode())
        return digest.hexdigest()
    with open(path, "rb") as stream:
        for _, channel, message in make_reader(stream).iter_messages(log_time_order=False):
            digest.update(channel.topic.encode())
            digest.update(message.data)
    return digest.hexdigest()


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory) -> Path:
    directory = tmp_path_factory.mktemp("paper") / "run"
    subprocess.run([sys.executable, "-m", "fpid.run", "+experiment=paper", "progress=false", "figures=false",
                    f"hydra.run.dir={directory}"], cwd=ROOT, check=True, capture_output=True, timeout=300)
    return directory


@pytest.mark.parametrize("name", sorted(RECORD["content"]))
def test_the_paper_run_holds_the_recorded_values(paper_run, name):
    assert content_digest(paper_run / name) == RECORD["content"][name]


@pytest.mark.parametrize("name", sorted(RECORD["bytes"]))
def test_the_paper_run_files_are_the_recorded_bytes(paper_run, name):
    installed = {package: metadata.version(package) for package in RECORD["versions"]}
    if installed != RECORD["versions"]:
        pytest.skip(f"recorded with {RECORD['versions']}, installed {installed}: the writers' bytes may differ")
    assert hashlib.sha256((paper_run / name).read_bytes()).hexdigest() == RECORD["bytes"][name]

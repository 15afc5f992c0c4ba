"""run.json: the command as typed, and a resumed run's first start and summed wall time."""

import json
import sys
import types

from fpid.store.provenance import RunRecord, command_line


def test_a_module_run_is_recorded_as_python_dash_m(monkeypatch):
    monkeypatch.setitem(sys.modules, "__main__", types.SimpleNamespace(__spec__=types.SimpleNamespace(name="fpid.run")))
    monkeypatch.setattr(sys, "argv", ["/somewhere/fpid/run.py", "+experiment=paper", "seed=3"])
    assert command_line() == ["python", "-m", "fpid.run", "+experiment=paper", "seed=3"]


def test_a_resumed_run_keeps_its_first_start_and_sums_its_wall_time(tmp_path):
    earlier = {"status": "interrupted", "start": "2026-01-02T03:04:05+0000", "end": "2026-01-02T03:04:17+0000",
               "wall_s": 12.0}
    (tmp_path / "run.json").write_text(json.dumps(earlier))
    (tmp_path / "checkpoint.json").write_text("{}")  # the earlier segment's checkpoint: this is a resume
    record = RunRecord(tmp_path, ["resume=true"])
    record.finish("complete")
    written = json.loads((tmp_path / "run.json").read_text())
    assert written["start"] == earlier["start"] and written["status"] == "complete"
    assert 12.0 <= written["wall_s"] < 12.0 + 60
    assert written["segment_starts"][0] == earlier["start"] and len(written["segment_starts"]) == 2


def test_a_fresh_run_starts_its_own_record(tmp_path):
    (tmp_path / "run.json").write_text(json.dumps({"start": "2026-01-02T03:04:05+0000", "wall_s": 12.0}))
    record = RunRecord(tmp_path, [])  # no checkpoint beside it: not a resume of that run
    record.finish("complete")
    written = json.loads((tmp_path / "run.json").read_text())
    assert written["start"] != "2026-01-02T03:04:05+0000" and written["wall_s"] < 12.0
    assert len(written["segment_starts"]) == 1

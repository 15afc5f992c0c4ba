"""analysis.box: the three boxes tuned with de_cma, their best runs, seeds and envelope shares, written."""

import pandas as pd
import pytest

from analysis.box import BOXES, box_config, box_study


def test_the_boxes_widen_the_papers_and_keep_its_lower_bounds():
    paper = box_config("paper", 0, 60, 1).bounds
    for name in ("wide", "wider"):
        wide = box_config(name, 0, 60, 1).bounds
        for key in BOXES[name]:
            assert wide[key][0] == paper[key][0] and wide[key][1] > paper[key][1], (name, key)


@pytest.mark.e2e
def test_the_study_writes_one_row_per_box(tmp_path):
    table = box_study(tmp_path, budget=60, seeds=2, workers=1)
    assert table.box.tolist() == list(BOXES)
    runs = pd.read_parquet(tmp_path / "runs.parquet")
    assert len(runs) == 6 and (runs.groupby("box").J.min().to_numpy() == table.J.to_numpy()).all()
    assert table["envelope: feasible and stable"].between(0, 1).all()
    assert table["seeds reaching it"].str.endswith("of 2").all()
    assert (tmp_path / "report.md").read_text().startswith("# The box decides the answer")

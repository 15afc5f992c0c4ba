"""analysis.calibrate: residuals on known values, and the same seed gives the same calibration."""

import pandas as pd
import pytest

from analysis.calibrate import CHOICES, TARGET, calibrate, main, objective_value, residuals, within_targets


def test_residuals_are_relative_and_sr_has_a_free_band():
    exact = residuals(TARGET)
    assert all(value == 0.0 for value in exact.values())
    off = residuals({**TARGET, "ITAE": TARGET["ITAE"] * 1.1, "Sr": TARGET["Sr"] + 0.0003})
    assert off["r_ITAE"] == pytest.approx(0.1) and off["r_Sr"] == 0.0
    far = residuals({**TARGET, "Sr": TARGET["Sr"] - 0.0014})
    assert far["r_Sr"] == pytest.approx(1.0)  # 0.001 beyond the free 0.0004
    assert objective_value({**off, "r_Sr": 0.0}) == pytest.approx(0.01)
    rows = pd.DataFrame([exact, off, {**exact, "r_Ts": 0.06}])
    assert within_targets(rows).tolist() == [True, False, False]


@pytest.mark.e2e
def test_same_seed_same_calibration(tmp_path, capsys):
    small = {"generations": 6, "population": 4, "bins": 1, "workers": 1, "budget": 120}
    first = calibrate(tmp_path / "a", seed=3, **small)
    capsys.readouterr()
    main([str(tmp_path / "b"), "--seed", "3", "--generations", "6", "--population", "4", "--bins", "1",
          "--workers", "1", "--budget", "120"])
    said = capsys.readouterr()
    for stage in ("stage 1/3: baseline fit (DE)", "stage 2/3: tuning the finalists (de_cma)",
                  "stage 3/3: how flat the optimum is"):  # a bar per stage, none silent
        assert stage in said.err
    written = said.out.strip().splitlines()[-1]
    assert all(path.name in written for path in (tmp_path / "b").iterdir())  # the closing line names every file
    for name in ("calibration.parquet", "finalists.parquet"):
        assert pd.read_parquet(tmp_path / "a" / name).equals(pd.read_parquet(tmp_path / "b" / name))
    finals = pd.read_parquet(tmp_path / "a" / "finalists.parquet")
    best = finals.loc[finals.total_objective.idxmin()]
    for name in CHOICES:  # what ships is the chosen candidate as the YAML block writes it, re-evaluated
        assert first[name] == float(f"{best[name]:.4g}")
    text = (tmp_path / "a" / "report.md").read_text()
    assert "How flat the optimum is" in text and "## Shipped" in text
    assert f"  u_max: {first.u_max:.4g}" in text and f"| ITAE | 0.2631 | {first.ITAE:.4g}" in text

"""The studies run, briefly, so that none goes stale."""
import csv
import subprocess
import sys

import pytest

from conftest import ROOT


def test_the_paper_fit_writes_its_trials_best_candidates_and_scenarios(tmp_path):
    pytest.importorskip("optuna")
    out = subprocess.run([sys.executable, str(ROOT / "studies" / "paper_fit.py"), "--trials", "3", "--seeds", "2",
                          "--duration", "30", "--out", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    rows = list(csv.DictReader(open(tmp_path / "trials.csv")))
    assert len(rows) == 3
    # The first trial is the project's defaults.
    assert (rows[0]["eq16_rate_term"], rows[0]["table2"], float(rows[0]["step_height"])) == ("exact", "as-read", 20.0)
    assert all(0 <= int(r["claims_held"]) <= 8 for r in rows)
    assert "| paper | 0 | 8 |" in (tmp_path / "best.md").read_text()
    assert {"cell", "factor", "measure", "value"} == set(next(csv.DictReader(open(tmp_path / "sensitivity.csv"))))
    for case in ("case1", "case2"):
        assert "eq16_rate_term" in (tmp_path / f"{case}.yaml").read_text()
    # The same search again: the same trials (a fixed sampler seed, runs deterministic by seed).
    again = tmp_path / "again"
    subprocess.run([sys.executable, str(ROOT / "studies" / "paper_fit.py"), "--trials", "3", "--seeds", "2",
                    "--duration", "30", "--out", str(again)], check=True, capture_output=True, timeout=300)
    assert (again / "trials.csv").read_text() == (tmp_path / "trials.csv").read_text()

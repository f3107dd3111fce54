"""The studies run, briefly, so that none goes stale."""
import csv
import subprocess
import sys

import pytest

from conftest import ROOT

FIT = ROOT / "studies" / "paper_fit.py"


def fit(*args, timeout=300):
    return subprocess.run([sys.executable, str(FIT), *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)


def test_the_paper_fit_writes_its_trials_best_candidates_and_scenarios(tmp_path):
    pytest.importorskip("optuna")
    brief = ["--trials", "3", "--seeds", "2", "--duration", "30"]
    out = fit(*brief, "--out", tmp_path, "--scenarios", tmp_path / "scenarios")
    assert out.returncode == 0, out.stderr
    rows = list(csv.DictReader(open(tmp_path / "trials.csv")))
    assert len(rows) == 3
    # The first trial is the project's defaults, instant links included.
    first = rows[0]
    assert (first["eq16_rate_term"], first["table2"], float(first["step_height"])) == ("exact", "as-read", 20.0)
    assert (float(first["case1_towers_x"]), float(first["comms_period"]), float(first["comms_delay"])) == (200, 0, 0)
    assert all(0 <= int(r["claims_held"]) <= 8 for r in rows)
    assert "| paper | 0 | 8 |" in (tmp_path / "best.md").read_text()
    assert {"cell", "factor", "measure", "value"} == set(next(csv.DictReader(open(tmp_path / "sensitivity.csv"))))
    # The shipped scenarios load, and are the best candidate's (the script checks it against
    # the canonical scenario with the candidate's overrides, and fails otherwise).
    import wingflock

    for case in ("case1", "case2"):
        text = (tmp_path / "scenarios" / f"{case}.yaml").read_text()
        assert "# fitted: eq. 16's tau_i is undefined" in text
        wingflock.load_scenario(tmp_path / "scenarios" / f"{case}.yaml")
    # The same search again: the same trials (a fixed sampler seed, runs deterministic by seed).
    again = tmp_path / "again"
    assert fit(*brief, "--out", again, "--scenarios", again).returncode == 0
    assert (again / "trials.csv").read_text() == (tmp_path / "trials.csv").read_text()


def test_a_search_space_of_one_factor_holds_the_others_at_their_defaults(tmp_path):
    pytest.importorskip("optuna")
    space = tmp_path / "space.yaml"
    space.write_text("c_o: {low: 2, high: 8, log: true}\n")
    out = fit("--trials", "2", "--seeds", "1", "--duration", "10", "--space", space, "--out", tmp_path,
              "--scenarios", tmp_path)
    assert out.returncode == 0, out.stderr
    rows = list(csv.DictReader(open(tmp_path / "trials.csv")))
    assert float(rows[0]["c_o"]) == 2.0  # the default, 1, is outside: the range's nearest end
    assert all(2.0 <= float(r["c_o"]) <= 8.0 and r["eq16_rate_term"] == "exact" for r in rows)
    text = (tmp_path / "case1.yaml").read_text()
    assert "c_o" in text and "fitted: eq. 16" not in text and "comms:" not in text


@pytest.mark.parametrize("space, message", [
    ("c_oo: {low: 1, high: 2}\n",
     "space.yaml:1:1: c_oo: not a factor of the fit (expected one of eq16_rate_term, table1, table2, "
     "step_height, step_shift, case1_towers_x, case1_towers_y, tower_radius, c_o, eta, rho0, comms_period, "
     "comms_delay); "
     "did you mean `c_o`?"),
    ("step_height: {low: 40, high: 10}\n",
     "space.yaml:1:14: step_height: the range [40, 10] is empty (expected low < high)"),
    ("eq16_rate_term: {choices: []}\n",
     "space.yaml:1:27: eq16_rate_term.choices: empty (expected a list of at least one choice)"),
    ("eq16_rate_term: {choices: [exact, once]}\n",
     "space.yaml:1:35: eq16_rate_term.choices: `once` is not a reading of eq. 16's tau_i, never defined "
     "(expected one of exact, one, none); did you mean `one`?"),
    ("table2: {low: 1, high: 2}\n",
     "space.yaml:1:9: table2: a choice of readings, not a range (expected choices among as-read, symbol-list)"),
    ("case1_towers_x: {low: 100, high: 400}\n",
     "space.yaml:1:17: case1_towers_x: [100, 400] leaves [40, 260], what the fit admits for case 1's towers' x [m]"),
    ("c_o: {low: 0, high: 4, log: true}\n",
     "space.yaml:1:6: c_o: [0, 4] leaves [0.001, 1000], what the fit admits for the improved APF's gain [1/s^2]"),
    ("tower_radius: {low: 4, hi: 8}\n",
     "space.yaml:1:24: tower_radius.hi: unknown key (expected low or high or log)"),
    ("comms_delay: {low: 0, high: \"0.1\"}\n",
     "space.yaml:1:29: comms_delay.high: `0.1` is not a number"),
])
def test_a_bad_search_space_is_refused_at_its_line_before_any_run(tmp_path, space, message):
    path = tmp_path / "space.yaml"
    path.write_text(space)
    out = fit("--space", path, "--out", tmp_path / "out", "--scenarios", tmp_path / "sc", timeout=60)
    assert out.returncode != 0
    assert out.stderr.strip() == f"paper_fit: error: {path.parent}/{message}"
    assert not (tmp_path / "out").exists() and not (tmp_path / "sc").exists()

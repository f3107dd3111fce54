"""A sweep's results.h5 reads back with h5py into the table results.csv holds."""
import subprocess

import numpy as np
import pytest

from conftest import PAPER, ROOT


def test_results_h5_holds_results_csv(wingflock_program, tmp_path):
    h5py = pytest.importorskip("h5py")
    pd = pytest.importorskip("pandas")
    sweep = tmp_path / "s.yaml"
    sweep.write_text(f"scenarios: [{PAPER / 'case1.yaml'}]\nseeds: 3\nset: {{simulation.duration: 2}}\n"
                     "grid:\n  control.r: [25, 30.5]\n")
    subprocess.run([str(wingflock_program), "sweep", str(sweep), "-o", str(tmp_path / "out")],
                   check=True, cwd=ROOT, capture_output=True)
    csv = pd.read_csv(tmp_path / "out" / "results.csv", float_precision="round_trip")
    with h5py.File(tmp_path / "out" / "results.h5") as f:
        g = f["results"]
        columns = g.attrs["columns"].split(",")
        assert columns == list(csv.columns)
        table = pd.DataFrame({c: g[c].asstr()[()] if g[c].dtype.kind == "O" else g[c][()] for c in columns})
        assert f.attrs["sweep"] == sweep.read_text()
        scenarios = f["cells"]["scenario"].asstr()[()]
    assert len(table) == 12
    assert table["run"].dtype == np.int64 and table["control.r"].dtype == np.float64
    for c in columns:
        if table[c].dtype.kind in "if":
            np.testing.assert_array_equal(table[c].to_numpy(float), csv[c].to_numpy(float), err_msg=c)
        else:
            assert list(table[c]) == list(csv[c]), c
    assert len(scenarios) == 4 and "r: 30.5" in scenarios[1]

"""Every script in examples/python runs, briefly, so that none goes stale."""
import os
import subprocess
import sys

from conftest import ROOT

EXAMPLES = ROOT / "examples" / "python"


def run_example(name, *args, cwd):
    out = subprocess.run([sys.executable, str(EXAMPLES / name), *map(str, args)], cwd=cwd,
                         capture_output=True, text=True, env=dict(os.environ), timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_table3_cell_prints_the_cell_and_draws_its_figure(tmp_path):
    out = run_example("table3_cell.py", "--seeds", 3, "--duration", 5, "--out", tmp_path / "f.png",
                      cwd=tmp_path)
    assert "case1, 3 seeds" in out and "kappa_bar" in out and "proposed" in out
    assert (tmp_path / "f.png").stat().st_size > 10_000


def test_custom_controller_flies_beside_the_paper(tmp_path):
    out = run_example("custom_controller.py", "--seeds", 2, "--duration", 5, cwd=tmp_path)
    assert "spring_flocking+lm-apf" in out and "proposed" in out


def test_seed_sweep_agrees_across_threads_and_dask(tmp_path):
    out = run_example("seed_sweep.py", "--seeds", 3, "--duration", 3, cwd=tmp_path)
    assert "all three agree" in out

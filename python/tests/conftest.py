import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "scenarios" / "paper"


@pytest.fixture(scope="session")
def wingflock_program():
    """The wingflock program of the build the package under test came from."""
    import wingflock

    program = Path(wingflock.__file__).resolve().parents[2] / "wingflock"
    if not program.is_file():
        pytest.skip(f"no wingflock program beside the package ({program})")
    return program


@pytest.fixture
def run_cli(wingflock_program, tmp_path):
    """Runs `wingflock run` into a fresh folder and returns the folder."""

    def run(*args):
        folder = tmp_path / f"run{len(list(tmp_path.iterdir()))}"
        subprocess.run([str(wingflock_program), "run", *map(str, args), "-o", str(folder)],
                       check=True, cwd=ROOT, capture_output=True, env=dict(os.environ))
        return folder

    return run

"""The notebooks in notebooks/ run top to bottom on the CPU (small sizes; a few minutes in all)."""
from __future__ import annotations

from pathlib import Path

import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))


def execute(path: Path, timeout: int = 600):
    """Run a notebook in a fresh kernel (cwd: notebooks/); return the executed notebook."""
    import nbformat
    from nbclient import NotebookClient
    nb = nbformat.read(path, as_version=4)
    NotebookClient(nb, timeout=timeout, kernel_name="python3",
                   resources={"metadata": {"path": str(path.parent)}}).execute()
    return nb


def test_there_are_notebooks():
    assert [p.name for p in NOTEBOOKS] == ["01_pipeline_tour.ipynb", "02_trial_sweep.ipynb", "03_scan.ipynb"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs(path):
    nb = execute(path)
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
              if o.get("output_type") == "error"]
    assert not errors

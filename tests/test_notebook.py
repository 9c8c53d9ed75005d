"""``examples/tour.ipynb`` runs from top to bottom at its tiny size (``BTLANG_TOUR_TINY=1``) in a
real Jupyter kernel (nbclient), draws its figures, prints the figures the API gives for the same
inputs, and is kept in the repository without outputs."""

from pathlib import Path

import pytest

import btlang

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
TOUR = EXAMPLES / "tour.ipynb"


def code_cells(nb) -> list:
    return [c for c in nb.cells if c.cell_type == "code"]


def test_the_tour_is_stored_without_outputs():
    nb = nbformat.read(TOUR, as_version=4)
    nbformat.validate(nb)
    assert code_cells(nb)
    for cell in code_cells(nb):
        assert cell.outputs == [] and cell.execution_count is None


def test_the_tour_runs_at_its_tiny_size_and_draws_its_figures(tmp_path, monkeypatch):
    monkeypatch.setenv("BTLANG_TOUR_TINY", "1")
    monkeypatch.setenv("TMPDIR", str(tmp_path))  # the tour's run directory goes here
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    nb = nbformat.read(TOUR, as_version=4)
    client = nbclient.NotebookClient(nb, timeout=120, kernel_name="python3",
                                     resources={"metadata": {"path": str(EXAMPLES)}})
    client.execute()  # raises CellExecutionError, naming the cell, if any cell fails
    outputs = [o for c in code_cells(nb) for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) == 4  # fitness histogram, trails, the run's curve, the champion's trails
    text = "".join(o.get("text", "") for o in outputs if o.output_type == "stream")
    tree = btlang.load(EXAMPLES / "806768.bt")
    expected = btlang.simulate(tree, btlang.SimConfig(seconds=3), sims=8, seed=0, logs=1)
    assert repr(expected) in text  # the tour printed what the API gives here for the same inputs
    assert "typo.bt:2:16: error: unknown node or define 'frobnicate'" in text
    runs = [p.parent for p in tmp_path.rglob("run.sqlite")]
    assert len(runs) == 1 and btlang.open_run(runs[0]).generations == 2

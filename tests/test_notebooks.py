"""The notebooks run top to bottom on a fresh install and show the figures they promise.

Executing alone is not enough: a library that switched matplotlib to Agg would leave every
figure of a session unshown and the notebook would still run. So each notebook's count of
``image/png`` outputs is asserted, one per figure it draws.
"""

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"
FIGURES = {
    "01_dynamics.ipynb": 2,
    "02_adaptive_control.ipynb": 2,
    "03_maximum_payload.ipynb": 7,  # three runs at capacity, margin, capacities, optimal, boxes
    "04_another_arm_ur5.ipynb": 3,  # the estimate, the laws against the trajectory, tracking
    "05_maps.ipynb": 4,  # workspace (3 methods), capacity against T, motors, a UR5
    "06_identify.ipynb": 2,  # the motion and the torques, the capacity of the shape
    "07_palletising.ipynb": 2,  # the heaviest box per place, the cycle time per box
}


def test_every_notebook_is_listed():
    assert sorted(p.name for p in NOTEBOOKS.glob("*.ipynb")) == sorted(FIGURES)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(FIGURES))
def test_notebook_runs_and_shows_its_figures(name, monkeypatch):
    # the maps notebook's grids coarser (4x4 for 11x11): every figure is still drawn, in a
    # tenth of the time (its 11x11 optimal workspace alone took 4-8 minutes of a CI run)
    monkeypatch.setenv("PAYLOAD_NOTEBOOK_QUICK", "1")
    nb = nbformat.read(NOTEBOOKS / name, as_version=4)
    client = NotebookClient(
        nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(NOTEBOOKS)}}
    )
    client.execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    images = sum("image/png" in o.get("data", {}) for o in outputs)
    assert images == FIGURES[name], f"{name} showed {images} figures, promises {FIGURES[name]}"

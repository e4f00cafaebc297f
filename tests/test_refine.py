"""Refined workspace maps (payload.maps.refine): a coarse lattice, boxes split where a
halfway point disagrees with its corners, the other cells interpolated."""

import itertools
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from payload.exceptions import PayloadError
from payload.maps import define_workspace, run_map
from payload.maps import execute as execute_module
from payload.maps.refine import _weights, coarse_stride, refine_map


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 3), st.integers(0, 10_000))
def test_the_interpolation_is_multilinear(d, seed):
    """The corners' weights at any point of a box sum to one and reproduce a function
    linear in each axis (a + b x + c y + e x y ...) exactly."""
    rng = np.random.default_rng(seed)
    box = tuple(
        (int(a), int(a) + int(w))
        for a, w in zip(rng.integers(0, 50, d), rng.integers(1, 9, d), strict=True)
    )
    point = tuple(int(rng.integers(a, b + 1)) for a, b in box)
    weights = _weights(box, point)
    assert weights.sum() == pytest.approx(1.0, abs=1e-12) and np.all(weights >= -1e-15)
    coefficients = rng.normal(size=2**d)

    def f(p):  # multilinear: a product term per subset of the axes
        return sum(c * np.prod([p[i] for i in range(d) if (k >> i) & 1])
                   for k, c in enumerate(coefficients))  # fmt: skip

    corners = list(itertools.product(*[(a, b) for a, b in box]))
    assert weights @ np.array([f(c) for c in corners]) == pytest.approx(f(point), abs=1e-9)


def _fake_map(monkeypatch, field, status):
    """run_map replaced by a function of the grid index (capacity ``field``, ``status``),
    counting the cells asked for."""
    asked = []

    def fake(definition, *, only, **_):
        shape = tuple(definition.grid["shape"])
        rows = []
        for cell in sorted(only):
            p = np.unravel_index(cell, shape)
            s = status(p)
            rows.append({"cell": cell, "method": definition.methods[0], "status": s,
                         "capacity": field(p) if s == "found" else np.nan,
                         "x": 0.0, "y": 0.0, "z": 0.0})  # fmt: skip
        asked.extend(only)
        return SimpleNamespace(frame=pd.DataFrame(rows), resumed=0)

    monkeypatch.setattr(execute_module, "run_map", fake)
    return asked


def test_a_smooth_field_is_interpolated_and_a_status_edge_resolved(monkeypatch):
    """On a 65x65 grid, a smooth capacity with an unreachable disc: every cell's status is
    the field's (the edge resolved to one grid step), the capacity within 0.05 kg where the
    check is 0.025, at under half the cells; a linear field in four coarse boxes' cells."""
    definition = define_workspace(grid="65x65")

    def status(p):
        return "unreachable" if (p[0] - 20) ** 2 + (p[1] - 40) ** 2 < 100 else "found"

    def field(p):
        return 10.0 + 3.0 * np.sin(p[0] / 20.0) * np.cos(p[1] / 25.0)

    asked = _fake_map(monkeypatch, field, status)
    result = refine_map(definition)
    frame = result.frame.set_index("cell")
    assert len(frame) == 65 * 65 == len(set(frame.index))
    assert len(asked) == len(set(asked)) == int((frame["refined"] == "computed").sum())
    assert len(asked) < 0.5 * 65 * 65
    truth = [np.unravel_index(c, (65, 65)) for c in frame.index]
    assert list(frame["status"]) == [status(p) for p in truth]
    found = frame["status"] == "found"
    error = np.abs(
        frame["capacity"][found] - [field(p) for p, f in zip(truth, found, strict=True) if f]
    )
    assert error.max() <= 0.05
    _fake_map(monkeypatch, lambda p: 2.0 + 0.5 * p[0] - 0.25 * p[1], lambda p: "found")
    linear = refine_map(definition, tolerance=1e-9)
    computed = int((linear.frame["refined"] == "computed").sum())
    assert computed == 9 + 16  # the 3x3 corners and one check of the four boxes: all leaves


def test_the_computed_cells_are_the_uniform_maps_and_a_store_resumes(tmp_path):
    """The paper's arm by the trajectory method (no guesses: bitwise): each computed cell is
    the uniform map's, every status the same; run again on its store, nothing is computed
    and the same map comes back."""
    definition = define_workspace("trajectory", grid="9x9")
    uniform = run_map(definition, workers=0, progress=False).frame.set_index("cell")
    store = tmp_path / "store"
    refined = refine_map(definition, workers=0, store=store, progress=False)
    frame = refined.frame.set_index("cell")
    computed = frame["refined"] == "computed"
    np.testing.assert_array_equal(frame["capacity"][computed], uniform["capacity"][computed])
    assert (frame["status"] == uniform["status"]).all()
    again = refine_map(definition, workers=0, store=store, progress=False)
    assert again.resumed == int(computed.sum())
    pd.testing.assert_frame_equal(again.frame, refined.frame)


def test_refine_is_for_workspace_maps_and_bounded():
    with pytest.raises(PayloadError, match="at least 3 points per axis"):
        coarse_stride((2, 40))
    assert coarse_stride((65, 65)) == 32 and coarse_stride((17, 17, 9)) == 4
    with pytest.raises(PayloadError, match="refine tolerance must be in"):
        refine_map(define_workspace(grid="5x5"), tolerance=0.0)
    run = [sys.executable, "-m", "payload", "map", "duration", "--refine"]
    out = subprocess.run(run, capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "--refine is for workspace maps" in out.stderr
    assert out.stderr.count("\n") == 1


def test_a_levels_cell_takes_its_guess_from_the_nearest_answered_cell_in_its_row():
    """The uniform map's rule where the cell before is in the batch (its answer, or none
    where it has none); else the nearest answered cell before it in its row (a refined
    map's level), never one of another row."""
    from payload.maps.cells import _Neighbours

    definition = define_workspace(grid="5x8")  # rows of 8 points
    near = _Neighbours(definition)
    method = definition.methods[0]

    def cell(point):
        return {"cell": point, "method": method}

    near.add(cell(8), {"status": "found", "capacity": 3.0})
    near.add(cell(9), {"status": "infeasible_at_zero", "capacity": None})
    assert near.guess(cell(10)) is None  # the cell before seen, without an answer
    assert near.guess(cell(12)) == 3.0  # 11 not in the batch: 8, the nearest answered
    near.add(cell(12), {"status": "found", "capacity": 4.0})
    assert near.guess(cell(14)) == 4.0
    assert near.guess(cell(17)) is None  # the next row: nothing of its own yet
    assert near.guess(cell(16)) is None  # the first of its row


def test_the_figure_marks_a_refined_maps_computed_cells(monkeypatch):
    """Each computed cell a dot at its goal, none for the interpolated ones; a uniform map's
    figure has no such marks."""
    import matplotlib

    matplotlib.use("Agg")
    from payload.maps.figures import plot_workspace
    from payload.maps.result import MapResult

    definition = define_workspace(grid="17x17")
    _fake_map(monkeypatch, lambda p: 2.0 + 0.5 * p[0] - 0.25 * p[1], lambda p: "found")
    refined = refine_map(definition, tolerance=1e-9)
    computed = refined.frame[refined.frame["refined"] == "computed"]

    def dots(result):
        figure = plot_workspace(result)
        lines = [ln for ln in figure.axes[0].lines if ln.get_label() == "computed (refined map)"]
        return lines[0].get_xydata() if lines else None

    xy = dots(refined)
    index = ["xyz".index(a) for a in definition.grid["axes"]]
    targets = [definition.points[int(c)]["target"] for c in computed["cell"]]  # one method
    want = np.array(sorted((t[index[0]], t[index[1]]) for t in targets))
    np.testing.assert_allclose(np.array(sorted(map(tuple, xy))), want, atol=1e-12)
    assert len(xy) == len(computed) < 17 * 17
    uniform = MapResult(definition, refined.frame.drop(columns=["refined", "level"]))
    assert dots(uniform) is None

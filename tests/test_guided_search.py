"""A bisection from a guessed bracket (a map's neighbouring answers): the same answer as
from the full bracket, to the resolution, whatever the guess, on any monotonic oracle; and
a workspace map's cells the same as without guesses, to the resolution, with fewer
simulations, and the same to the bit however the map is batched."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from payload import InfeasibleAtZero
from payload.maps import define_workspace, run_map
from payload.methods.search import search
from payload.methods.verdict import Verdict


def _oracle(capacity: float):
    def oracle(m: float) -> Verdict:
        ok = m <= capacity
        return Verdict(m, ok, 0.0 if ok else 1.0, None, "ok" if ok else "too heavy", None)

    return oracle


@settings(max_examples=200, deadline=None, derandomize=True)
@given(
    capacity=st.floats(0.0, 150.0),
    guess=st.floats(0.0, 500.0),
    resolution=st.sampled_from([0.01, 0.05, 0.2]),
)
def test_the_guess_changes_no_answer(capacity, guess, resolution):
    plain = search(_oracle(capacity), upper=60.0, resolution=resolution)
    guided = search(_oracle(capacity), upper=60.0, resolution=resolution, guess=guess)
    assert guided.at_least == plain.at_least
    assert guided.capacity <= capacity + 1e-12 and capacity - guided.capacity <= resolution
    assert abs(guided.capacity - plain.capacity) <= resolution


def test_a_good_guess_saves_simulations_and_zero_is_still_checked():
    plain = search(_oracle(23.456), upper=60.0, resolution=0.01)
    guided = search(_oracle(23.456), upper=60.0, resolution=0.01, guess=23.0)
    assert guided.n_simulations <= plain.n_simulations - 6
    assert guided.evaluations[-1].payload == 0.0  # the last check is m = 0
    with pytest.raises(InfeasibleAtZero):
        search(lambda m: Verdict(m, False, 1.0, None, "never", None), guess=5.0)


@pytest.mark.slow
def test_a_map_with_guesses_has_the_same_cells_and_fewer_simulations():
    import payload.maps.cells as cells

    definition = define_workspace("bisection", grid="12x12")
    guided = run_map(definition, workers=0, progress=False).frame
    saved = cells._Neighbours.guess
    try:
        cells._Neighbours.guess = lambda self, cell: None
        plain = run_map(definition, workers=0, progress=False).frame
    finally:
        cells._Neighbours.guess = saved
    assert (guided["status"] == plain["status"]).all()
    both = guided["capacity"].notna()
    diff = np.abs(guided["capacity"][both] - plain["capacity"][both])
    assert diff.max() <= 0.01
    assert guided["evaluations"].sum() < 0.95 * plain["evaluations"].sum()
    # a row is never split: the same answers, to the bit, however the map is batched
    other = run_map(definition, workers=0, progress=False, batch=5).frame
    assert other["capacity"].fillna(-1.0).equals(guided["capacity"].fillna(-1.0))

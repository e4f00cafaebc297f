"""The bisection's steps (Brent's, on the verdicts' excess) and its guess (a map's
neighbouring answers): the same answer as halving the full bracket, to the resolution,
whatever the excess and the guess, on any monotonic oracle; halving itself where verdicts
have no excess; and a workspace map's cells the same as before, to the resolution, in at
most half the simulations, and the same to the bit however the map is batched."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from payload import InfeasibleAtZero
from payload.config.options import ClosedLoopOptions
from payload.maps import define_workspace, run_map
from payload.methods.search import search
from payload.methods.verdict import Verdict, excess


def _oracle(capacity: float, shape=None):
    """Feasible up to ``capacity``; ``shape(m)``, if given, the excess (any function with
    the verdict's sign will do: the search must not depend on it beyond its sign)."""

    def oracle(m: float) -> Verdict:
        ok = m <= capacity
        e = None if shape is None else shape(m)
        return Verdict(m, ok, 0.0 if ok else 1.0, None, "ok" if ok else "too heavy", None, e)

    return oracle


def _smooth(capacity: float):
    """An excess like the closed loop's: the margin growing as the square past capacity."""
    return lambda m: excess((m / max(capacity, 1e-9)) ** 2)


def _halving(capacity: float, upper: float, resolution: float):
    """The plain bisection's answer: the full bracket halved (its ends grown by doubling)."""
    lo, hi = 0.0, upper
    while hi <= capacity:
        lo, hi = hi, 2.0 * hi
    while hi - lo > resolution:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if mid <= capacity else (lo, mid)
    return lo


@settings(max_examples=200, deadline=None, derandomize=True)
@given(
    capacity=st.floats(0.0, 150.0),
    guess=st.none() | st.floats(0.0, 500.0),
    resolution=st.sampled_from([0.01, 0.05, 0.2]),
    shape=st.sampled_from(["none", "smooth", "noisy"]),
    seed=st.integers(0, 2**32 - 1),
)
def test_neither_the_excess_nor_the_guess_changes_the_answer(
    capacity, guess, resolution, shape, seed
):
    rng = np.random.default_rng(seed)
    # "noisy": an excess with the right sign and nothing else of the truth in it
    noisy = lambda m: math.copysign(rng.uniform(1e-6, 10.0), m - capacity - 1e-300)  # noqa: E731
    excess_of = {"none": None, "smooth": _smooth(capacity), "noisy": noisy}[shape]
    oracle = _oracle(capacity, excess_of)
    found = search(oracle, upper=60.0, resolution=resolution, guess=guess)
    assert not found.at_least and found.monotonic
    lo, hi = found.bracket
    assert lo == found.capacity <= capacity < hi and hi - lo <= resolution
    assert abs(found.capacity - _halving(capacity, 60.0, resolution)) <= resolution
    # Brent's safeguard: never many more simulations than halving, whatever the excess
    halvings = 2 + 3 + math.ceil(math.log2(max(60.0, 2 * capacity) / resolution))
    assert found.n_simulations <= 3 * halvings


def test_without_an_excess_the_steps_are_halvings():
    res = search(_oracle(23.456), upper=60.0, resolution=0.01, verify=0)
    assert res.n_simulations == 2 + math.ceil(math.log2(60.0 / 0.01))
    middle = [e.payload for e in res.evaluations[2:]]
    assert middle[0] == pytest.approx(30.0) and middle[1] == pytest.approx(15.0)


def test_a_smooth_excess_and_a_good_guess_save_simulations():
    halving = search(_oracle(23.456), upper=60.0, resolution=0.01)
    smooth = search(_oracle(23.456, _smooth(23.456)), upper=60.0, resolution=0.01)
    guided = search(_oracle(23.456, _smooth(23.456)), upper=60.0, resolution=0.01, guess=23.0)
    assert halving.n_simulations == 18  # 0, 60, 13 halvings, 3 verifications
    assert smooth.n_simulations <= halving.n_simulations - 8
    assert guided.n_simulations <= smooth.n_simulations - 3  # no verification
    for res in (smooth, guided):
        assert abs(res.capacity - halving.capacity) <= 0.01
        assert res.evaluations[0].payload == 0.0  # m = 0 is checked first
    with pytest.raises(InfeasibleAtZero):
        search(lambda m: Verdict(m, False, 1.0, None, "never", None), guess=5.0)


def test_a_map_takes_half_the_simulations_of_halving_and_the_same_cells(monkeypatch):
    """Speed II's figure: the paper's 16x16 bisection workspace map in at most 0.5x the
    simulations of the plain halving bisection without guesses (the map's own count, which
    is deterministic), every cell within the resolution of its answer."""
    import payload.maps.cells as cells
    import payload.methods.search as searching

    definition = define_workspace("bisection", grid="16x16")
    now = run_map(definition, workers=0, progress=False).frame
    with monkeypatch.context() as before:  # the search as it was: halving, no guesses
        before.setattr(searching, "_signed", lambda v: -1.0 if v.feasible else 1.0)
        before.setattr(cells._Neighbours, "guess", lambda self, cell: None)
        halved = run_map(definition, workers=0, progress=False).frame
    assert (now["status"] == halved["status"]).all()
    found = now["status"] == "found"
    assert found.sum() >= 50
    assert np.abs(now["capacity"][found] - halved["capacity"][found]).max() <= 0.01
    assert now["evaluations"].sum() <= 0.5 * halved["evaluations"].sum()
    # a row is never split: the same answers, to the bit, however the map is batched
    other = run_map(definition, workers=0, progress=False, batch=5).frame
    assert other["capacity"].fillna(-1.0).equals(now["capacity"].fillna(-1.0))
    assert other["evaluations"].equals(now["evaluations"])


def test_a_tracking_laws_search_starts_near_the_trajectory_capacity():
    """Where the first bound is the default, a law that follows the quintic starts its
    bisection at 1.3 times the trajectory capacity (plus two resolutions): the same answer
    to the resolution as from 20 kg, in fewer simulations; the paper's law (a step), a bound
    given and a guess keep theirs."""
    import dataclasses

    from payload.config.setup import from_options
    from payload.methods.closed_loop import first_upper
    from payload.methods.registry import run

    setup = from_options(robot="ur10", duration=0.8, resolution=0.02)
    options = setup.options_for(ClosedLoopOptions)
    c = run(setup, "trajectory").capacity
    assert first_upper(setup.problem, options, setup.controller) == pytest.approx(
        1.3 * c + 0.04, rel=1e-12)  # fmt: skip
    near = run(setup, "bisection")
    far = run(from_options(robot="ur10", duration=0.8, resolution=0.02, upper=20.0 + 1e-9),
              "bisection")  # fmt: skip
    assert abs(near.capacity - far.capacity) <= 0.02 and near.evaluations < far.evaluations
    for change in ({"upper": 15.0}, {"guess": 5.0}):
        other = dataclasses.replace(options, **change)
        assert first_upper(setup.problem, other, setup.controller) == other.upper
    paper = from_options(robot="ur10", duration=0.8, law="adaptive_pd")
    po = paper.options_for(ClosedLoopOptions)
    assert first_upper(paper.problem, po, paper.controller) == po.upper == 20.0

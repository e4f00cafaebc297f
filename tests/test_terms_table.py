"""The compiled laws' terms along a quintic from series tabulated once per run
(``cpp/terms_table.hpp``, ``adaptive.native.TERMS_TABLE``) against the direct pass at each
time: DCAL's inverse dynamics terms and the paper's laws' gravity terms at q_d, every
estimate, on random quintics and set points of three arms, at random times and states.

The series are held to 1e-13 of each term's scale when built; the demand they give is held
here to 1e-12 of each joint's scale (its largest demand over the times drawn, at least a
thousandth of the largest joint's), the demand's other terms being the same computation."""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from adaptive import AdaptivePD, PDGravity, native, quintic, set_points, simulate
from adaptive.tracking import DesiredCompensation
from adaptive.trajectory import as_reference
from payload.config.scenarios import get_scenario
from payload.config.setup import from_options

if os.environ.get("REQUIRE_NATIVE") != "1":
    pytestmark = pytest.mark.skipif(
        not native.available(), reason=f"the compiled loop is not built: {native.BUILD_ERROR}"
    )

ARMS = {
    "fig5_gravity": from_options(get_scenario("fig5"), gravity=9.81, law="dcal"),
    "ur5": from_options(robot="ur5", law="dcal"),
    "panda": from_options(robot="panda", law="dcal"),
}
LAWS = ("dcal-mass", "dcal-moments", "dcal-rigid", "adaptive-mass", "adaptive-moments", "pd")


def _law(setup, name: str):
    law = setup.controller
    if name.startswith("dcal"):
        return DesiredCompensation(law.kp, law.kv, law.lam, law.gamma, law.kn, theta0=0.5,
                                   bounds=law.bounds, estimate=name.split("-")[1])  # fmt: skip
    if name == "pd":
        return PDGravity(law.kp, law.kv, payload_guess=1.5)
    return AdaptivePD(law.kp, law.kv, 1.0, 0.1, estimate=name.split("-")[1])


def _nz(name: str) -> int:
    return {"mass": 1, "moments": 4, "rigid": 10}.get(name.split("-")[-1], 0)


def _demands(arm, law, ref, ts, xs, table: bool):
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(native, "TERMS_TABLE", table)
        return native.demands(arm, law, ref, ts, xs)


def _within(got: np.ndarray, want: np.ndarray) -> None:
    scale = np.abs(want).max(axis=0)
    scale = np.maximum(scale, 1e-3 * scale.max())
    worst = float((np.abs(got - want) / scale).max())
    assert worst <= 1e-12, f"the series are {worst:.1e} of the scale from the direct pass"


@settings(max_examples=40, deadline=None, derandomize=True)
@given(
    arm_name=st.sampled_from(list(ARMS)),
    law_name=st.sampled_from(LAWS),
    kind=st.sampled_from(["quintic", "set_points"]),
    duration=st.floats(0.2, 4.0),
    seed=st.integers(0, 2**32 - 1),
)
def test_the_series_give_the_direct_terms(arm_name, law_name, kind, duration, seed):
    setup = ARMS[arm_name]
    arm, law = setup.arm, _law(setup, law_name)
    rng = np.random.default_rng(seed)
    lo, hi = arm.position_limits
    lo, hi = np.where(np.isfinite(lo), lo, -np.pi), np.where(np.isfinite(hi), hi, np.pi)
    points = rng.uniform(lo, hi, size=(3, arm.nv))
    if kind == "quintic":
        ref, horizon = quintic(points[0], points[1], duration), duration
    else:
        ref, horizon = set_points(points, 0.2, duration), 0.2 + 2 * (duration + 0.2)
    n, nz = arm.nv, _nz(law_name)
    ts = np.sort(rng.uniform(-0.1, horizon + 0.1, 300))
    xs = np.hstack([rng.uniform(lo, hi, (ts.size, n)), rng.normal(0, 1, (ts.size, n)),
                    rng.normal(0, 2, (ts.size, nz))])  # fmt: skip
    got, passes = _demands(arm, law, ref, ts, xs, True)
    want, none = _demands(arm, law, ref, ts, xs, False)
    assert passes > 0 and none == 0
    _within(got, want)


@pytest.mark.parametrize("law_name", ["dcal-mass", "adaptive-mass"])
def test_no_series_where_the_reference_is_not_a_quintic(law_name):
    """Samples (linear between them: their terms are not smooth) and a set point: the
    direct pass, to the bit."""
    setup = ARMS["ur5"]
    arm, law = setup.arm, _law(setup, law_name)
    t = np.linspace(0.0, 1.0, 20)
    q = setup.task.q0 + np.outer(t, setup.task.qf - setup.task.q0)
    rng = np.random.default_rng(3)
    ts = np.sort(rng.uniform(0.0, 1.2, 50))
    xs = np.hstack([rng.normal(0, 1, (50, 2 * arm.nv)), rng.normal(0, 1, (50, 1))])
    for ref in (as_reference((t, q), arm.nv), as_reference(setup.task.qf, arm.nv)):
        got, passes = _demands(arm, law, ref, ts, xs, True)
        want, _ = _demands(arm, law, ref, ts, xs, False)
        assert passes == 0
        np.testing.assert_array_equal(got, want)


def test_the_tables_cost_a_few_passes_where_the_run_takes_thousands():
    """UR5's quintic of the benchmarks (1.5 s): the tables' direct passes (pieces of degree
    19 and their checks) are a few percent of Dormand-Prince's evaluations."""
    setup = ARMS["ur5"]
    arm, law = setup.arm, _law(setup, "dcal-mass")
    ref = quintic([0.0, -1.2, 1.5, -1.9, -1.57, 0.0], [2.0, -0.6, 0.6, -1.2, -0.8, 1.0], 1.5)
    _, passes = _demands(arm, law, ref, [0.7], np.zeros((1, 2 * arm.nv + 1)), True)
    run = simulate(arm, law, ref.at(0.0)[0], ref, 1.8, payload=2.0, motor=setup.motor,
                   engine="compiled")  # fmt: skip
    assert 0 < passes <= 0.05 * run.nfev


def test_a_stretch_the_series_cannot_follow_keeps_the_direct_pass():
    """A quintic of 480 turns a joint in 1 s: no 32 pieces of degree 19 follow its terms,
    so the table gives up on that stretch (its passes spent) and the demand is the direct
    pass's to the bit."""
    setup = ARMS["ur5"]
    arm, law = setup.arm, _law(setup, "dcal-mass")
    q0 = np.zeros(arm.nv)
    ref = quintic(q0, q0 + 3000.0, 1.0)
    rng = np.random.default_rng(4)
    ts = np.sort(rng.uniform(0.0, 1.0, 40))
    xs = rng.normal(0, 1, (40, 2 * arm.nv + 1))
    got, passes = _demands(arm, law, ref, ts, xs, True)
    want, _ = _demands(arm, law, ref, ts, xs, False)
    assert passes >= 20 * (2**6 - 1)  # every level tried, 1 to 32 pieces
    np.testing.assert_array_equal(got, want)

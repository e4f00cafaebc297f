"""The compiled closed loop (adaptive.native) against the Python loop, the reference.

Fixed-step RK4 takes the same steps in both, so there the two must agree to rounding (1e-10
rad) in every case, saturated or not: the plant, the laws, the motors and the references are
the same. Dormand-Prince chooses its steps, and a saturated run's step sequence can change
with the last bit of the state (a step accepted or cut one way or the other): the Python loop
itself then moves by up to ~1e-6 rad (its tolerance) when q0 moves by 1e-15 rad. The two
loops are held to 1e-10 rad on every unsaturated run and wherever a saturated one is that
well conditioned, and elsewhere to within a few times the Python loop's own spread under
such perturbations.
"""

from __future__ import annotations

import contextlib
import os
import threading
from collections.abc import Iterator

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from adaptive import (
    AdaptivePD,
    ControlLaw,
    PDGravity,
    RunStatus,
    SimulationError,
    native,
    quintic,
    set_points,
    simulate,
)
from adaptive.laws import BoundLaw
from adaptive.tracking import DesiredCompensation, SlotineLi
from payload import setup
from payload.config.scenarios import get_scenario
from robot import Arm, DimensionError, MotorLimits

if os.environ.get("REQUIRE_NATIVE") != "1":
    pytestmark = pytest.mark.skipif(
        not native.available(), reason=f"the compiled loop is not built: {native.BUILD_ERROR}"
    )

UR5 = ([0.0, -1.2, 1.5, -1.9, -1.57, 0.0], [2.0, -0.6, 0.6, -1.2, -0.8, 1.0], 1.5)
PANDA = ([0, -0.5, 0, -2.0, 0, 1.6, 0.8], [1.5, 0.5, 0.8, -1.0, 1.0, 2.5, -0.5], 1.5)


def test_the_compiled_loop_is_built():
    assert native.available(), native.BUILD_ERROR


def _setups():
    return {
        "fig5": setup.from_options(get_scenario("fig5")),
        "fig5_gravity": setup.from_options(get_scenario("fig5"), gravity=9.81),
        "ur5": setup.from_options(
            robot="ur5", q0=UR5[0], qf=UR5[1], duration=UR5[2], law="adaptive_pd"
        ),
        "panda": setup.from_options(
            robot="panda", q0=PANDA[0], qf=PANDA[1], duration=PANDA[2], law="adaptive_pd"
        ),
    }


SETUPS = _setups()


def _laws(law: AdaptivePD) -> dict[str, ControlLaw]:
    return {
        "adaptive": law,
        "unprojected": AdaptivePD(law.kp, law.kv, law.gamma, law.eps0, theta0=0.5),
        "moments": AdaptivePD(law.kp, law.kv, law.gamma, law.eps0, estimate="moments"),
        "pd": PDGravity(law.kp, law.kv, payload_guess=1.0),
    }


def _references(task) -> dict[str, object]:
    T = task.duration
    t = np.linspace(0.0, T, 40)
    q = task.q0 + (task.qf - task.q0) * (t / T)[:, None] ** 2
    return {
        "set_point": task.qf,
        "quintic": quintic(task.q0, task.qf, T),
        "set_points": set_points([task.q0, task.qf, task.q0], 0.1, T / 2),
        "samples": (t, q),
    }


def _motors(arm: Arm) -> dict[str, MotorLimits]:
    U = arm.effort_limit
    return {
        "constant": MotorLimits.constant(U),
        "line": MotorLimits.speed_torque(U, U / 4, drive="line"),
        "current_limited": MotorLimits.speed_torque(U, U / 4),
    }


def _cases(arms, laws, references, motors, payloads):
    # on each arm, law i with reference i, motor i and payload i (i = 0, 1, 2)
    for arm_name in arms:
        for row in zip(laws, references, motors, payloads, strict=False):
            yield (arm_name, *row)
    # every law x reference x motor once on the paper's arm with gravity
    for law_name in laws:
        for ref_name in references:
            for motor_name in motors:
                yield "fig5_gravity", law_name, ref_name, motor_name, 7.3


def _run(arm_name, law_name, ref_name, motor_name, m, engine, *, dq=0.0, **options):
    s = SETUPS[arm_name]
    law = _laws(s.controller)[law_name]
    ref = _references(s.task)[ref_name]
    motor = _motors(s.arm)[motor_name]
    return simulate(
        s.arm,
        law,
        s.task.q0 + dq,
        ref,
        s.task.horizon,
        payload=m,
        motor=motor,
        engine=engine,
        **options,
    )


ALL = list(
    _cases(
        ["fig5", "ur5", "panda"],
        ["adaptive", "unprojected", "moments", "pd"],
        ["set_point", "quintic", "set_points", "samples"],
        ["constant", "line", "current_limited"],
        [2.0, 7.3, 15.0],
    )
)


@pytest.mark.parametrize("saturate", [True, False])
@pytest.mark.parametrize("case", ALL, ids=["-".join(map(str, c)) for c in ALL])
def test_rk4_agrees_with_the_python_loop_to_rounding(case, saturate):
    a = _run(*case, "python", method="rk4", dt=2e-3, saturate=saturate)
    b = _run(*case, "compiled", method="rk4", dt=2e-3, saturate=saturate)
    assert a.status == b.status and a.t.shape == b.t.shape
    assert (a.nfev, a.nsteps) == (b.nfev, b.nsteps)
    assert np.abs(a.q - b.q).max() <= 1e-10
    assert np.abs(a.v - b.v).max() <= 1e-8
    assert np.abs(a.tau - b.tau).max() <= 1e-7
    if a.theta_hat is not None:
        assert np.abs(a.theta_hat - b.theta_hat).max() <= 1e-10


@pytest.mark.parametrize("saturate", [True, False])
@pytest.mark.parametrize("case", ALL, ids=["-".join(map(str, c)) for c in ALL])
def test_dopri5_agrees_with_the_python_loop(case, saturate):
    a = _run(*case, "python", saturate=saturate)
    b = _run(*case, "compiled", saturate=saturate)
    assert a.status == b.status == RunStatus.COMPLETED and a.t.shape == b.t.shape
    gap = float(np.abs(a.q - b.q).max())
    if not saturate:  # smooth but for a sampled reference's samples, where steps end
        assert gap <= 1e-10
        return
    if gap <= 1e-10:
        return
    # chaotic: the loops' integration compared with the terms by the same direct pass
    with _direct_terms():
        gap = float(np.abs(a.q - _run(*case, "compiled", saturate=saturate).q).max())
    # the Python loop's own spread when q0 moves by 1e-15 rad
    spread = max(
        float(np.abs(a.q - _run(*case, "python", dq=dq, saturate=saturate).q).max())
        for dq in (1e-15, -1e-15)
    )
    assert spread > 1e-11, f"well conditioned (spread {spread:.1e}) yet {gap:.1e} apart"
    assert gap <= 5.0 * spread, f"{gap:.1e} apart, the Python loop's own spread {spread:.1e}"


@pytest.mark.slow
@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    arm_name=st.sampled_from(["fig5_gravity", "ur5"]),
    law_name=st.sampled_from(["adaptive", "unprojected", "moments", "pd"]),
    ref_name=st.sampled_from(["set_point", "quintic", "set_points"]),
    motor_name=st.sampled_from(["constant", "line", "current_limited"]),
    payload=st.floats(0.0, 30.0),
    offset=st.floats(-1.0, 1.0),
    saturate=st.booleans(),
)
def test_rk4_agrees_anywhere(arm_name, law_name, ref_name, motor_name, payload, offset, saturate):
    """Any payload, start and law: fixed steps, so the two loops agree to rounding."""
    case = (arm_name, law_name, ref_name, motor_name, payload)
    options = dict(method="rk4", dt=5e-3, saturate=saturate, dq=offset)
    a = _run(*case, "python", **options)
    b = _run(*case, "compiled", **options)
    assert a.status == b.status and a.t.shape == b.t.shape
    if a.status == RunStatus.COMPLETED:
        assert np.abs(a.q - b.q).max() <= 1e-10 * max(1.0, np.abs(a.q).max())


def test_most_dopri5_cases_agree_to_1e_10():
    """The paper's scenarios (g = 0) and the unsaturated runs: within 1e-10 rad."""
    for law_name in ("adaptive", "pd"):
        for ref_name in ("set_point", "quintic"):
            for m in (0.0, 3.0, 12.0):
                a = _run("fig5", law_name, ref_name, "constant", m, "python")
                b = _run("fig5", law_name, ref_name, "constant", m, "compiled")
                assert np.abs(a.q - b.q).max() <= 1e-10
                assert a.nfev == b.nfev
    for arm_name in ("ur5", "panda"):
        a = _run(arm_name, "adaptive", "set_point", "constant", 2.0, "python", saturate=False)
        b = _run(arm_name, "adaptive", "set_point", "constant", 2.0, "compiled", saturate=False)
        assert np.abs(a.q - b.q).max() <= 1e-10


TRACKING = {
    name: {law: setup.from_options(robot=name, q0=task[0], qf=task[1], duration=task[2],
                                   law=law)
           for law in ("dcal", "slotine_li")}
    for name, task in (("ur5", UR5), ("panda", PANDA))
}  # fmt: skip
TRACKING["fig5_gravity"] = {
    law: setup.from_options(get_scenario("fig5"), gravity=9.81, law=law)
    for law in ("dcal", "slotine_li")
}


def _tracking_law(law: ControlLaw, estimate: str, theta0: float) -> ControlLaw:
    """The setup's tracking law (its default gains) estimating ``estimate`` from θ̂(0)."""
    if isinstance(law, DesiredCompensation):
        return DesiredCompensation(law.kp, law.kv, law.lam, law.gamma, law.kn, theta0=theta0,
                                   bounds=law.bounds, estimate=estimate)  # fmt: skip
    return SlotineLi(law.k, law.lam, law.gamma, theta0=theta0, bounds=law.bounds,
                     estimate=estimate)  # fmt: skip


@contextlib.contextmanager
def _direct_terms() -> Iterator[None]:
    """The compiled laws' terms along a quintic by a direct pass at each time, as the Python
    loop computes them (adaptive.native.TERMS_TABLE off): a chaotic run is compared with the
    Python loop's own spread under a 1e-15 rad change of q0, and the tables' rounding (their
    own test: tests/test_terms_table.py) would be a perturbation of another kind."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(native, "TERMS_TABLE", False)
        yield


def _tracking_run(arm_name, law_name, estimate, ref_name, motor_name, m, engine, *, dq=0.0,
                  **options):  # fmt: skip
    s = TRACKING[arm_name][law_name]
    law = _tracking_law(s.controller, estimate, theta0=0.5)
    ref = _references(s.task)[ref_name]
    motor = _motors(s.arm)[motor_name]
    return simulate(s.arm, law, s.task.q0 + dq, ref, s.task.horizon, payload=m, motor=motor,
                    engine=engine, **options)  # fmt: skip


def _tracking_cases():
    estimates, refs = ("mass", "moments", "rigid"), ("quintic", "set_point", "set_points",
                                                     "samples")  # fmt: skip
    motors = ("constant", "line", "current_limited")
    for law_name in ("dcal", "slotine_li"):
        # every estimate x reference x motor on the paper's arm with gravity
        for i, estimate in enumerate(estimates):
            for j, ref_name in enumerate(refs):
                yield "fig5_gravity", law_name, estimate, ref_name, motors[(i + j) % 3], 4.0
        # each estimate on the real arms, with the quintic, a motor and a payload each
        for arm_name in ("ur5", "panda"):
            for i, estimate in enumerate(estimates):
                yield arm_name, law_name, estimate, "quintic", motors[i], (1.0, 3.0, 6.0)[i]


TRACKING_CASES = list(_tracking_cases())
# Slotine-Li in the Python loop on Panda takes 2-4 s a run
_TRACKING_PARAMS = [
    pytest.param(c, id="-".join(map(str, c)),
                 marks=[pytest.mark.slow] if c[:2] == ("panda", "slotine_li") else [])
    for c in TRACKING_CASES
]  # fmt: skip


@pytest.mark.parametrize("saturate", [False, True])
@pytest.mark.parametrize("case", _TRACKING_PARAMS)
def test_the_tracking_laws_rk4_agree_with_the_python_loop(case, saturate):
    """DCAL and Slotine-Li, every estimate, reference and motor, fixed steps: 1e-10 rad;
    a run that diverges (Panda's stiff wrist unsaturated) stops at the same sample in both.

    A run whose estimate winds up (the torque riding the motor's bound, or the ten
    parameters of a rigid payload drifting along directions the motion does not excite)
    can be chaotic: the Python loop itself then moves by far more than 1e-10 rad when q0
    moves by 1e-15 rad, and the two loops are held to a few times that spread, as the
    default integrator's saturated runs are. The well-conditioned runs are held to 1e-10
    without that allowance below."""
    options = dict(method="rk4", dt=2e-3, saturate=saturate)
    a = _tracking_run(*case, "python", **options)
    b = _tracking_run(*case, "compiled", **options)
    assert (a.engine, b.engine) == ("python", "compiled")
    assert a.status == b.status and a.t.shape == b.t.shape
    assert (a.nfev, a.nsteps) == (b.nfev, b.nsteps)
    if a.status == RunStatus.DIVERGED:  # both stop at the same sample (above), as they should
        return
    gap = float(np.abs(a.q - b.q).max())
    if gap <= 1e-10:
        scale = max(1.0, float(np.abs(a.theta_hat).max()))
        assert np.abs(a.theta_hat - b.theta_hat).max() <= 1e-10 * scale
        return
    with _direct_terms():  # chaotic: the same terms, by the same pass (_direct_terms)
        gap = float(np.abs(a.q - _tracking_run(*case, "compiled", **options).q).max())
    spread = max(
        float(np.abs(a.q - _tracking_run(*case, "python", dq=dq, **options).q).max())
        for dq in (1e-15, -1e-15)
    )
    assert spread > 1e-11, f"well conditioned (spread {spread:.1e}) yet {gap:.1e} apart"
    assert gap <= 5.0 * spread, f"{gap:.1e} apart, the Python loop's own spread {spread:.1e}"


@pytest.mark.slow
@pytest.mark.parametrize("law_name", ["dcal", "slotine_li"])
def test_the_well_conditioned_tracking_runs_agree_to_1e_10(law_name):
    """Every UR5 case, saturated or not, and the mass on the paper's arm unsaturated:
    1e-10 rad with no allowance. (Panda's wrist makes its loop stiff: RK4 at 1-2 ms
    diverges and Dormand-Prince runs at its stability limit, where the Python loop's own
    steps move its answer by ~1e-8 rad when q0 moves by 1e-15: it is held to that spread.)"""
    cases = [c for c in TRACKING_CASES if c[1] == law_name and c[0] == "ur5"]
    for case in cases:
        for saturate in (False, True):
            a = _tracking_run(*case, "python", method="rk4", dt=2e-3, saturate=saturate)
            b = _tracking_run(*case, "compiled", method="rk4", dt=2e-3, saturate=saturate)
            assert np.abs(a.q - b.q).max() <= 1e-10, (case, saturate)
    for arm_name in ("fig5_gravity",):
        case = (arm_name, law_name, "mass", "quintic", "constant", 2.0)
        a = _tracking_run(*case, "python", method="rk4", dt=2e-3, saturate=False)
        b = _tracking_run(*case, "compiled", method="rk4", dt=2e-3, saturate=False)
        assert a.status == b.status == RunStatus.COMPLETED
        assert np.abs(a.q - b.q).max() <= 1e-10, case
        assert np.abs(a.theta_hat - b.theta_hat).max() <= 1e-10, case


@pytest.mark.parametrize("law_name", ["dcal", "slotine_li"])
@pytest.mark.parametrize("arm_name", ["fig5_gravity", "ur5"])
def test_the_tracking_laws_dopri5_agree_unsaturated(arm_name, law_name):
    """The default integrator, unsaturated (so the same steps): 1e-10 rad, the same steps."""
    case = (arm_name, law_name, "mass", "quintic", "constant", 2.0)
    a = _tracking_run(*case, "python", saturate=False)
    b = _tracking_run(*case, "compiled", saturate=False)
    assert a.status == b.status == RunStatus.COMPLETED
    assert (a.nfev, a.nsteps) == (b.nfev, b.nsteps)
    assert np.abs(a.q - b.q).max() <= 1e-10
    assert np.abs(a.theta_hat - b.theta_hat).max() <= 1e-10


def test_the_stops_are_the_same():
    s = SETUPS["fig5_gravity"]
    law = s.controller
    # the step budget
    runs = [
        simulate(s.arm, law, s.task.q0, s.task.qf, 1.0, payload=2.0, max_steps=40, engine=e)
        for e in ("python", "compiled")
    ]
    assert [r.status for r in runs] == [RunStatus.OUT_OF_BUDGET] * 2
    assert runs[0].message == runs[1].message and runs[0].t.shape == runs[1].t.shape
    # divergence: the paper's printed update law (eq 35)
    eq35 = AdaptivePD(law.kp, law.kv, law.gamma * 50, law.eps0, update="eq35")
    runs = [
        simulate(s.arm, eq35, s.task.q0, s.task.qf, 5.0, payload=2.0, saturate=False, engine=e)
        for e in ("python", "compiled")
    ]
    assert runs[0].status == runs[1].status == RunStatus.DIVERGED
    assert runs[0].message.split(" at t")[0] == runs[1].message.split(" at t")[0]
    assert abs(runs[0].t[-1] - runs[1].t[-1]) <= 0.01


def test_the_engine_option():
    s = SETUPS["fig5"]
    args = (s.arm, s.controller, s.task.q0, s.task.qf, 0.5)
    with pytest.raises(SimulationError, match="engine must be one of auto, compiled, python"):
        simulate(*args, engine="fast")
    # a reference given as callables runs in the Python loop; "compiled" says why it cannot
    qf = s.task.qf
    callables = (lambda t: qf, lambda t: 0 * qf, lambda t: 0 * qf)
    with pytest.raises(SimulationError, match="Python callables runs in the Python loop"):
        simulate(*args[:3], callables, 0.5, engine="compiled")
    auto = simulate(*args[:3], callables, 0.5)
    python = simulate(*args[:3], callables, 0.5, engine="python")
    np.testing.assert_array_equal(auto.q, python.q)
    assert (auto.engine, python.engine) == ("python", "python")
    assert simulate(*args).engine == simulate(*args, engine="compiled").engine == "compiled"


class _Mine(ControlLaw):
    """A law of one's own: the Python loop runs it."""

    def bind(self, arm, reference):
        class Bound(BoundLaw):
            z0 = np.zeros(0)

            def torque(self, t, q, v, z):
                return -10.0 * q - v

        return Bound()


def test_a_law_of_ones_own_runs_in_the_python_loop():
    s = SETUPS["fig5"]
    args = (s.arm, _Mine(), s.task.q0, s.task.qf, 0.3)
    np.testing.assert_array_equal(simulate(*args).q, simulate(*args, engine="python").q)
    with pytest.raises(SimulationError, match="runs in the Python loop"):
        simulate(*args, engine="compiled")


def test_threads_share_an_arm_safely():
    s = SETUPS["ur5"]
    ref = quintic(s.task.q0, s.task.qf, s.task.duration)
    want = simulate(s.arm, s.controller, s.task.q0, ref, 1.0, payload=2.0).q
    got: list[np.ndarray] = []

    def one():
        got.append(simulate(s.arm, s.controller, s.task.q0, ref, 1.0, payload=2.0).q)

    threads = [threading.Thread(target=one) for _ in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert len(got) == 4
    for q in got:
        np.testing.assert_array_equal(q, want)


def test_the_twin_model_is_the_arm():
    """The compiled model's accelerations are Pinocchio's (UR5, the paper's arm, Panda)."""
    import pinocchio as pin

    rng = np.random.default_rng(1)
    for name in ("fig5", "ur5", "panda"):
        arm = SETUPS[name].arm
        twin = native.native_arm(arm)
        data = arm.model.createData()
        for _ in range(20):
            q, v, tau = rng.normal(size=(3, arm.nv))
            want = pin.aba(arm.model, data, q, v, tau)
            np.testing.assert_allclose(twin.aba(q, v, tau), want, rtol=1e-12, atol=1e-9)


@settings(max_examples=15, deadline=None, derandomize=True)
@given(name=st.sampled_from(["ur5", "panda", "paper"]), seed=st.integers(0, 2**31 - 1))
def test_slotine_li_terms_share_the_abas_first_pass(name, seed):
    """Slotine-Li's reference terms in one recursion, on the first pass of ABA kept at (q, v)
    (cpp/dynamics.cpp), against the two RNEA passes of adaptive.tracking.reference_torques;
    the ABA after them at the same (q, v) takes that pass, and is Pinocchio's and the same
    to the bit as one made afresh (after a call at another state, with other torques)."""
    import pinocchio as pin

    from adaptive.tracking import _Regressors, reference_torques

    arm = Arm.paper() if name == "paper" else Arm.from_example_robot_data(name)
    twin = native.native_arm(arm)
    terms = _Regressors(arm, "mass")
    data = arm.model.createData()
    rng = np.random.default_rng(seed)
    for _ in range(3):
        q, v, w, a, tau, elsewhere = rng.normal(size=(6, arm.nv))
        kappa, phi = twin.slotine_li_terms(q, v, w, a)
        want_kappa, want_phi = reference_torques(terms, q, v, w, a)
        np.testing.assert_allclose(kappa, want_kappa, rtol=0,
                                   atol=1e-12 * np.abs(want_kappa).max())  # fmt: skip
        np.testing.assert_allclose(phi, want_phi[:, 0], rtol=0,
                                   atol=1e-12 * np.abs(want_phi).max())  # fmt: skip
        shared = twin.aba(q, v, tau)
        np.testing.assert_allclose(shared, pin.aba(arm.model, data, q, v, tau), rtol=1e-12,
                                   atol=1e-9)  # fmt: skip
        again = twin.aba(q, v, 2.0 * tau)  # the first pass made again (the last one spent)
        np.testing.assert_allclose(again, pin.aba(arm.model, data, q, v, 2.0 * tau),
                                   rtol=1e-12, atol=1e-9)  # fmt: skip
        twin.aba(elsewhere, v, tau)
        np.testing.assert_array_equal(twin.aba(q, v, tau), shared)
        # the terms at the state of the last ABA take its kinematics: the same bits
        np.testing.assert_array_equal(twin.slotine_li_terms(q, v, w, a)[0], kappa)
    with pytest.raises(ValueError, match="nv values"):
        twin.slotine_li_terms(q[:1], v, w, a)


@settings(max_examples=15, deadline=None, derandomize=True)
@given(name=st.sampled_from(["ur5", "panda", "paper"]),
       estimate=st.sampled_from(["moments", "rigid"]), seed=st.integers(0, 2**31 - 1))  # fmt: skip
def test_slotine_li_parameter_terms_are_the_two_passes(name, estimate, seed):
    """Slotine-Li estimating the payload's moments or rigid body: the payload joint's body
    regressor in the same recursion as its torques (cpp/dynamics.cpp), mapped to the
    payload's parameters, against adaptive.tracking.reference_torques' two RNEA passes and
    two regressors, to 1e-12 of their scale (the parameters' map acts on that body's ten
    columns alone, which the law checks before it takes this form; the runs of either loop
    agree: test_the_tracking_laws_rk4_agree_with_the_python_loop)."""
    from adaptive.tracking import _PARAMETERS, _Regressors, reference_torques

    arm = Arm.paper() if name == "paper" else Arm.from_example_robot_data(name)
    twin = native.native_arm(arm)
    terms = _Regressors(arm, estimate)
    k = _PARAMETERS[estimate]
    block = arm.parameter_map(k)
    rng = np.random.default_rng(seed)
    for _ in range(3):
        q, v, w, a = rng.normal(size=(4, arm.nv))
        kappa, y = twin.slotine_li_parameter_terms(q, v, w, a)
        want_kappa, want_phi = reference_torques(terms, q, v, w, a)
        start = 10 * (arm.model.frames[arm.payload_frame_id].parentJoint - 1)
        phi = np.asarray(y) @ block[start : start + 10]
        np.testing.assert_allclose(kappa, want_kappa, rtol=0,
                                   atol=1e-12 * np.abs(want_kappa).max())  # fmt: skip
        np.testing.assert_allclose(phi, want_phi, rtol=0,
                                   atol=1e-12 * np.abs(want_phi).max())  # fmt: skip
        assert not np.any(block[:start]) and not np.any(block[start + 10 :])


def test_the_twin_gravity_terms_are_the_arms():
    """G0 and Phi_g along a moving reference (one gravity pass, the payload's backward pass)
    and G0 + Phi_g m on the output grid (one pass) are the regressor's, for any mass of the
    estimate: also minus the payload link's own (no body left at the joint: two passes)."""
    rng = np.random.default_rng(2)
    for name in ("fig5", "ur5", "panda"):
        arm = SETUPS[name].arm
        twin = native.native_arm(arm)
        own = arm.payload_body_inertia(0.0).mass / arm.payload_unit_inertia().mass
        for _ in range(10):
            q = rng.uniform(-np.pi, np.pi, arm.nv)
            phi, g0 = arm.gravity_terms(q)
            got_phi, got_g0 = twin.gravity_terms(q)
            scale = np.abs(g0).max() + np.abs(phi).max()
            np.testing.assert_allclose(got_phi, phi, rtol=0, atol=1e-13 * scale)
            np.testing.assert_allclose(got_g0, g0, rtol=0, atol=1e-13 * scale)
            for m in (0.0, 2.5, 40.0, -1.0, -own, -own * (1 + 1e-9)):
                got = twin.gravity(q, m)
                assert np.isfinite(got).all()
                np.testing.assert_allclose(
                    got, g0 + m * phi, rtol=0, atol=1e-12 * (1 + abs(m)) * scale
                )


def test_the_twin_payload_positions_are_the_arms():
    """The payload frame's positions by the compiled forward kinematics are Pinocchio's, on
    the tip of each arm and on a frame attached with an offset, on a wall-mounted arm too;
    a wrong shape is the arm's own error."""
    from robot import DimensionError

    rng = np.random.default_rng(3)
    arms = [SETUPS[name].arm for name in ("fig5", "ur5", "panda")]
    arms.append(Arm.from_example_robot_data("ur5", mount="wall"))
    arms.append(
        Arm.from_example_robot_data(
            "panda", payload_frame="held", attach_to="panda_link5", offset=(0.05, -0.02, 0.1)
        )
    )
    for arm in arms:
        qs = rng.uniform(-np.pi, np.pi, (50, arm.nq))
        want = arm.payload_positions(qs)
        np.testing.assert_allclose(native.payload_positions(arm, qs), want, rtol=0, atol=1e-13)
    with pytest.raises(DimensionError, match="shape"):
        native.payload_positions(arms[1], np.zeros((3, 2)))


@settings(max_examples=300, deadline=None, derandomize=True)
@given(
    seed=st.integers(0, 2**32 - 1),
    rows=st.integers(0, 30),
    joints=st.integers(1, 7),
    spread=st.sampled_from([0.5, 1.0, 3.0]),
)
def test_the_compiled_limit_check_is_the_numpy_one(seed, rows, joints, spread):
    """payload.problem.limits.first_out in compiled code and in numpy: the same sample, joint and
    kind on random motions, with unlimited joints (inf), values on a bound +- the slack,
    and NaN."""
    from adaptive.kernels import first_limit_violation
    from payload.problem.limits import LIMIT_TOL

    rng = np.random.default_rng(seed)
    lower = rng.uniform(-2.0, 0.0, joints)
    upper = rng.uniform(0.0, 2.0, joints)
    vmax = rng.uniform(0.5, 2.0, joints)
    free = rng.random(joints) < 0.2
    lower[free], upper[free] = -np.inf, np.inf
    vmax[rng.random(joints) < 0.2] = np.inf
    q = rng.normal(0.0, spread, (rows, joints))
    v = rng.normal(0.0, spread, (rows, joints))
    if rows:
        edge = rng.random((rows, joints)) < 0.1
        q[edge] = np.broadcast_to(upper + LIMIT_TOL * rng.choice([-0.5, 2.0]), q.shape)[edge]
        q[rng.random((rows, joints)) < 0.03] = np.nan
    got = first_limit_violation(q, v, (lower, upper, vmax), LIMIT_TOL)
    want = first_limit_violation(q, v, (lower, upper, vmax), LIMIT_TOL, compiled=False)
    assert got == want


_LONG_RUNS = {
    # 2e7 Dormand-Prince steps of at most 1 us on the paper's arm: about 2 minutes
    "dopri5": """
import numpy as np
from adaptive import AdaptivePD, simulate
from robot import Arm
law = AdaptivePD([250.0, 90.0], [80.0, 16.0], 20.0, 2.0)
q0 = np.array([0.2674, 1.4328])
print("started", flush=True)
simulate(Arm.paper(), law, q0, q0 + [1.5, 0.0], 100.0, payload=3.0, dt=0.01, max_step=1e-6,
         max_steps=20_000_000, engine="compiled")
print("finished", flush=True)
""",
    # RK4 at its limit of 2e6 steps on a Panda: about 15 s
    "rk4": """
import numpy as np
from adaptive import AdaptivePD, simulate
from robot import Arm
arm = Arm.from_example_robot_data("panda")
q0 = np.array([0, -0.5, 0, -2.0, 0, 1.6, 0.8])
print("started", flush=True)
simulate(arm, AdaptivePD(200.0, 20.0, 1.0, 1.0), q0, q0 + 0.3, 100.0, payload=1.0, dt=0.01,
         substeps=200, method="rk4", engine="compiled")
print("finished", flush=True)
""",
}


@pytest.mark.slow
@pytest.mark.parametrize("method", ["dopri5", "rk4"])
def test_ctrl_c_stops_a_long_compiled_run(method):
    """The compiled loop runs without the GIL; it looks for Ctrl-C every few thousand steps,
    so a run of seconds to minutes ends at once with KeyboardInterrupt (before, Python saw
    the signal only when the run returned)."""
    import signal
    import subprocess
    import sys
    import time

    from conftest import interruptible

    p = subprocess.Popen(
        [sys.executable, "-c", _LONG_RUNS[method]],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=interruptible,
    )
    assert p.stdout.readline().strip() == "started"
    time.sleep(1.0)  # inside the compiled run by now
    p.send_signal(signal.SIGINT)
    try:
        out, err = p.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        p.kill()
        pytest.fail("the compiled run did not stop on SIGINT within 10 s")
    assert p.returncode != 0 and "KeyboardInterrupt" in err and "finished" not in out


def test_without_the_compiled_loop_the_python_loop_runs(monkeypatch):
    """A package built without a compiler: auto runs the Python loop, compiled says why."""
    monkeypatch.setattr(native, "_native", None)
    monkeypatch.setattr(native, "BUILD_ERROR", "adaptive._native is not installed (test)")
    assert not native.available()
    s = SETUPS["fig5"]
    args = (s.arm, s.controller, s.task.q0, s.task.qf, 0.3)
    assert simulate(*args).engine == "python"
    with pytest.raises(SimulationError, match=r"not built \(adaptive._native is not installed"):
        simulate(*args, engine="compiled")


@settings(max_examples=20, deadline=None, derandomize=True)
@given(name=st.sampled_from(["ur5", "panda", "kinova", "paper"]), seed=st.integers(0, 2**31 - 1))
def test_the_torque_parts_are_the_arms(name, seed):
    """native.torque_parts (RNEA and the 1 kg payload's share in compiled code) against
    Arm.torque_parts (two RNEA passes in Python): τ0 to rounding, Φ (there the difference of
    two passes) to 1e-13 of its scale; the trajectory method, the cycles and the path's
    timing take it."""
    arm = Arm.paper() if name == "paper" else Arm.from_example_robot_data(name)
    q, v, a = np.random.default_rng(seed).normal(size=(3, 200, arm.nv))
    tau0, phi = arm.torque_parts(q, v, a)
    got0, got_phi = native.torque_parts(arm, q, v, a)
    np.testing.assert_allclose(got0, tau0, rtol=0, atol=1e-13 * np.abs(tau0).max())
    np.testing.assert_allclose(got_phi, phi, rtol=0, atol=1e-13 * np.abs(phi).max())
    with pytest.raises(DimensionError):
        native.torque_parts(arm, q[:, :1], v, a)

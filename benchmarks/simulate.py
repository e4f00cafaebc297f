"""Benchmark: one 1.5 s closed-loop simulation of the paper's arm, against peers.

The compiled loop (the default) against the Python loop (``engine="python"``), in one run, on
the paper's arm and on a UR5; MuJoCo's ``rollout`` of the arm's MJCF twin
(``benchmarks/mujoco_twin.py``; its accelerations checked against ``pin.aba`` first) at the
largest RK4 timestep that is as accurate as ours.
Prints the median wall time over repeats, the cost per output step and per right-hand-side
evaluation, the accuracy against a fine reference (RK4 at dt/10), the same for fixed-step RK4
at dt, and, when ``roboticstoolbox-python`` is installed (``pip install .[bench]``), the same
saturated PD loop through its ``fdyn`` (DH model of the same arm with ``payload()``,
scipy RK45 at its default and at tight tolerances), with ratios measured in this one run.
``fdyn`` interpolates its steps linearly onto the output grid: its error is given on that
grid and, fairly, at its own steps (against a reference at dt/100 interpolated by cubic
Hermite, ours likewise). The tracking laws' rows (``--tracking`` alone) compare the compiled
DCAL and Slotine-Li on a UR5 with their ABA floor and with their own terms' floor.

    python benchmarks/simulate.py [--repeats 21] [--tracking]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from adaptive import AdaptivePD, native, quintic, simulate
from payload import setup
from robot import Arm

Q0 = np.array([0.2674, 1.4328])
QF = Q0 + np.array([np.pi / 2, 0.0])
KP, KV, U = np.array([250.0, 90.0]), np.array([80.0, 16.0]), np.array([25.0, 9.0])
PAYLOAD, DURATION, DT = 3.0, 1.5, 1e-3
UR5 = ([0.0, -1.2, 1.5, -1.9, -1.57, 0.0], [2.0, -0.6, 0.6, -1.2, -0.8, 1.0], 1.5)


def median_time(fn, repeats: int) -> float:
    fn()  # warm up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def hermite(t: np.ndarray, run) -> np.ndarray:
    """q of a run at times t by cubic Hermite interpolation of its samples (q, q̇)."""
    from scipy.interpolate import CubicHermiteSpline

    return CubicHermiteSpline(run.t, run.q, run.v, axis=0)(t)


def peer(repeats: int, reference: np.ndarray, dense):
    try:
        import roboticstoolbox as rtb
    except ImportError:
        return None
    L1, L2, m1, m2, I1, I2 = 0.4, 0.25, 29.58, 15.0, 0.416739, 0.205625
    links = [
        rtb.RevoluteDH(
            a=L1, m=m1, r=[-L1 / 2, 0, 0], I=np.diag([1e-3, I1, I1]), Jm=0, B=0, Tc=[0, 0]
        ),
        rtb.RevoluteDH(
            a=L2, m=m2, r=[-L2 / 2, 0, 0], I=np.diag([1e-3, I2, I2]), Jm=0, B=0, Tc=[0, 0]
        ),
    ]
    rob = rtb.DHRobot(links, gravity=[0, 0, 0])
    rob.payload(PAYLOAD, [0, 0, 0])

    def torque(r, t, q, qd):
        return np.clip(KP * (QF - q) - KV * qd, -U, U)

    rows = []
    for label, args in [("default (rtol 1e-3)", {}), ("rtol 1e-8", {"rtol": 1e-8, "atol": 1e-10})]:
        out = {}

        def run(args=args, out=out):
            out["tg"] = rob.fdyn(DURATION, Q0, torque, solver_args=args, dt=DT)

        t = median_time(run, max(3, repeats // 3))
        q = out["tg"].q
        err = float(np.abs(q - reference[: q.shape[0]]).max())
        rows.append((f"peer rtb fdyn, {label}", t, err))
        # fdyn interpolates its steps linearly onto the dt grid: the error above includes
        # that interpolation; at its own steps (dt=None) the integration alone is measured
        own = rob.fdyn(DURATION, Q0, torque, solver_args=args)
        err_own = float(np.abs(own.q - hermite(own.t, dense)).max())
        rows.append((f"  same, at its own {own.t.shape[0] - 1} steps", t, err_own))
    return rows


def mujoco_rows(arm, law, q0, qf, payload, duration, reference, target, repeats):
    """MuJoCo's rollout of the arm's MJCF twin (RK4), the largest timestep of 1, 1/2, 1/4 ...
    ms whose error against ``reference`` (on the 1 ms grid) is at most ``target``; None if
    mujoco is not installed."""
    try:
        from mujoco_twin import Twin
    except ImportError:
        return None
    try:
        import mujoco  # noqa: F401
    except ImportError:
        return None
    rows, check = [], None
    for k in range(7):
        h = DT / 2**k
        twin = Twin(arm, law, qf, payload, h)
        if check is None:
            check = twin.acceleration_error()
        _, q = twin.rollout(q0, duration)
        err = float(np.abs(q[2**k - 1 :: 2**k] - reference[1:]).max())
        t = median_time(lambda twin=twin: twin.rollout(q0, duration), repeats)
        rows.append((h, t, err))
        if err <= target:
            break
    return check, rows


def engines(arm, law, q0, qf, payload, duration, repeats):
    """(compiled time, Python time, their largest difference in q) of one run."""
    out = {}

    def compiled():
        out["c"] = simulate(arm, law, q0, qf, duration, payload, dt=DT, engine="compiled")

    def python():
        out["p"] = simulate(arm, law, q0, qf, duration, payload, dt=DT, engine="python")

    t_c = median_time(compiled, repeats)
    t_p = median_time(python, max(3, repeats // 3))
    return t_c, t_p, float(np.abs(out["c"].q - out["p"].q).max()), out["c"]


def floor(arm, nfev: int, took: float, grid: int = 0) -> str:
    """The compiled floor of a run: its evaluations times one ABA call in C++; along a moving
    reference (``grid``: the output samples where it moves) also the gravity terms the law
    needs at each evaluation and at each of those samples."""
    twin = native.native_arm(arm)
    q, v, tau = np.random.default_rng(0).normal(size=(3, arm.nv))
    aba = statistics.median(
        native._native.bench.aba_seconds(twin, q, v, tau, 20000) for _ in range(5)
    )
    line = (
        f"compiled floor: {nfev} evaluations x {aba * 1e6:.2f} us (ABA in C++) = "
        f"{nfev * aba * 1e3:.2f} ms; the run takes {took / (nfev * aba):.2f}x that"
    )
    if not grid:
        return line
    terms = statistics.median(
        native._native.bench.gravity_seconds(twin, q, 20000, True) for _ in range(5)
    )
    one = statistics.median(
        native._native.bench.gravity_seconds(twin, q, 20000, False) for _ in range(5)
    )
    calls = nfev * (aba + terms) + grid * one
    return (
        f"{line}\n  with the gravity terms at q_d(t): {nfev} x ({aba * 1e6:.2f} + "
        f"{terms * 1e6:.2f}) us + {grid} output samples x {one * 1e6:.2f} us = "
        f"{calls * 1e3:.2f} ms; the run takes {took / calls:.2f}x that"
    )


def tracking(repeats: int) -> None:
    """The tracking laws (DCAL, Slotine-Li; the mass estimated, default gains) on a UR5
    along the quintic, 2 kg, compiled against the Python loop, and against two floors: the
    run's evaluations times one ABA, and that plus the law's own inverse dynamics terms
    (DCAL: the direct passes of its terms' series, tabulated once per run, cpp/
    terms_table.hpp; Slotine-Li: its reference torques in one recursion per evaluation, timed
    alone; in the loop it shares ABA's first pass at the state, timed too). The floor is
    Pinocchio's ABA (pin::aba); the loop's own (its passes, the last one for the
    accelerations alone) is faster and timed beside it."""
    print("tracking laws: UR5, the quintic, 2 kg, default gains (the mass estimated)")
    print(f"repeats: {repeats} (median); floors timed in C++ at a random state")
    for law_name in ("dcal", "slotine_li"):
        s = setup.from_options(robot="ur5", q0=UR5[0], qf=UR5[1], duration=UR5[2], law=law_name)
        arm, task, law = s.arm, s.task, s.controller
        ref = quintic(task.q0, task.qf, task.duration)
        twin = native.native_arm(arm)
        q, v, tau = np.random.default_rng(0).normal(size=(3, arm.nv))
        aba = statistics.median(
            native._native.bench.aba_seconds(twin, q, v, tau, 20000) for _ in range(5)
        )
        kernel = native._native.bench.inverse_seconds
        if law_name == "slotine_li":
            kernel = native._native.bench.bilinear_seconds
        inverse = statistics.median(kernel(twin, q, v, tau, 20000) for _ in range(5))
        loop_aba = statistics.median(
            native._native.bench.loop_aba_seconds(twin, q, v, tau, 20000) for _ in range(5)
        )
        fused = statistics.median(
            native._native.bench.slotine_li_seconds(twin, q, v, tau, 20000) for _ in range(5)
        )
        for method in ("dopri5", "rk4"):
            out = {}
            options = {"method": method, "dt": 2e-3} if method == "rk4" else {}

            def run(engine, out=out, options=options, case=(arm, law, task, ref, s.motor)):
                arm_, law_, task_, ref_, motor = case
                out[engine] = simulate(arm_, law_, task_.q0, ref_, task_.horizon, 2.0,
                                       motor=motor, engine=engine, **options)  # fmt: skip

            t_c = median_time(lambda: run("compiled"), repeats)
            r = out["compiled"]
            native.TERMS_TABLE = False  # the terms by a direct pass at each distinct time
            t_d = median_time(lambda: run("compiled"), repeats)
            native.TERMS_TABLE = True
            t_p = median_time(lambda: run("python"), max(3, repeats // 7))
            gap = float(np.abs(r.q - out["python"].q).max())
            # DCAL's terms along the quintic from the series tabulated once per run (their
            # direct passes; reading the series is left out of the floor), Slotine-Li's once
            # per evaluation
            terms = r.nfev
            if law_name == "dcal":
                x = np.zeros((1, 2 * arm.nv + 1))
                terms = native.demands(arm, law, ref, [0.5 * task.duration], x)[1]
            floor_aba, floor_law = r.nfev * aba, r.nfev * aba + terms * inverse
            own = f"with the law's terms ({terms} x {inverse * 1e6:.2f} us)"
            if law_name == "slotine_li":  # its terms and ABA sharing a pass, and the samples'
                floor_law = r.nfev * fused + len(r.t) * inverse
                own = "its own floor (below)"
            print(
                f"  {law_name:10s} {method:6s}: compiled {t_c * 1e3:6.2f} ms "
                f"({r.nfev} evaluations, {t_c / r.nfev * 1e6:.2f} us each), Python loop "
                f"{t_p * 1e3:7.1f} ms ({t_p / t_c:.0f}x); ABA floor {floor_aba * 1e3:.2f} ms "
                f"({aba * 1e6:.2f} us): {t_c / floor_aba:.2f}x; {own} {floor_law * 1e3:.2f} ms: "
                f"{t_c / floor_law:.2f}x; the loops differ by {gap:.1e} rad"
            )
            if law_name == "slotine_li":
                print(f"  {'':10s} {method:6s}: its own floor: its terms and the ABA "
                      f"after them sharing ABA's first pass ({fused * 1e6:.2f} us) an "
                      f"evaluation, the terms alone ({inverse * 1e6:.2f} us) at each of the "
                      f"{len(r.t)} output samples; the loop's ABA alone {loop_aba * 1e6:.2f} us "
                      f"(Pinocchio's pin::aba, the floor: {aba * 1e6:.2f} us)")  # fmt: skip
            if law_name == "dcal":
                print(f"  {'':10s} {method:6s}: its terms by a direct pass at each distinct "
                      f"time (TERMS_TABLE off) {t_d * 1e3:.2f} ms, {t_d / floor_aba:.2f}x the "
                      f"ABA floor; the series {t_c / t_d:.2f}x that")  # fmt: skip
    print()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=21)
    parser.add_argument("--tracking", action="store_true", help="only the tracking laws' rows")
    args = parser.parse_args()
    if not native.available():
        raise SystemExit(f"the compiled loop is not built: {native.BUILD_ERROR}")
    if args.tracking:
        tracking(args.repeats)
        return

    arm = Arm.paper()
    law = AdaptivePD(KP, KV, gamma=1.0, eps0=1.0)
    fine = simulate(arm, law, Q0, QF, DURATION, PAYLOAD, method="rk4", substeps=10)
    exact = simulate(arm, law, Q0, QF, DURATION, PAYLOAD, rtol=1e-12, atol=1e-13)
    out = {}

    def ours_rk4():
        out["k"] = simulate(arm, law, Q0, QF, DURATION, PAYLOAD, dt=DT, method="rk4")

    t_ours, t_python, gap, r = engines(arm, law, Q0, QF, PAYLOAD, DURATION, args.repeats)
    t_rk4 = median_time(ours_rk4, max(3, args.repeats // 3))
    k = out["k"]
    steps = r.t.shape[0] - 1
    err_ours = float(np.abs(r.q - fine.q).max())
    rows = [
        ("ours, compiled dopri5 (default)", t_ours, err_ours),
        ("ours, Python loop (engine=python)", t_python, err_ours),
        ("ours, compiled rk4 at dt", t_rk4, float(np.abs(k.q - fine.q).max())),
    ]
    dense = simulate(arm, law, Q0, QF, DURATION, PAYLOAD, dt=DT / 10, method="rk4", substeps=10)
    peer_rows = peer(args.repeats, fine.q, dense)
    rows.append(
        (
            "  ours against the same reference",
            t_ours,
            float(np.abs(r.q - hermite(r.t, dense)).max()),
        )
    )
    print(f"paper's arm, {DURATION} s, payload {PAYLOAD} kg, dt {DT} s, saturated PD (g = 0)")
    print(f"repeats: {args.repeats} (median); reference RK4 at dt/10")
    print(f"{'run':34s} {'time [ms]':>10s} {'max |q err| [rad]':>18s} {'ratio':>8s}")
    for name, t, err in rows + (peer_rows or []):
        print(f"{name:34s} {t * 1e3:10.2f} {err:18.2e} {t / t_ours:8.2f}")
    print(
        f"ours: {r.nsteps} integrator steps, {r.nfev} evaluations, "
        f"{t_ours / steps * 1e6:.2f} us per output step, "
        f"{t_ours / r.nfev * 1e6:.2f} us per evaluation; compiled and Python loops differ by "
        f"{gap:.1e} rad"
    )
    print(f"speed-up of the compiled loop over the Python loop: {t_python / t_ours:.1f}x")
    print(floor(arm, r.nfev, t_ours))
    if peer_rows is None:
        print("peer: roboticstoolbox-python is not installed (pip install .[bench])")
    else:
        print(f"speed-up over Robotics Toolbox at its default: {peer_rows[0][1] / t_ours:.2f}x")

    # MuJoCo at equal accuracy: errors against the dopri5 run at rtol 1e-12 (cut at the kinks)
    target = float(np.abs(r.q - exact.q).max())
    found = mujoco_rows(arm, law, Q0, QF, PAYLOAD, DURATION, exact.q, target, args.repeats)
    print()
    if found is None:
        print("MuJoCo: not installed (pip install .[bench])")
    else:
        check, mrows = found
        print(f"MuJoCo rollout of the MJCF twin (RK4), |qdd - pin.aba| <= {check:.1e} rad/s^2;")
        print(f"errors against dopri5 at rtol 1e-12; ours (compiled, default) {target:.2e} rad")
        print(f"{'timestep [ms]':>14s} {'time [ms]':>10s} {'max |q err| [rad]':>18s} {'ratio':>8s}")
        for h, t, err in mrows:
            print(f"{h * 1e3:14.4g} {t * 1e3:10.2f} {err:18.2e} {t / t_ours:8.2f}")
        h, t, err = mrows[-1]
        verdict = "equal accuracy" if err <= target else "still less accurate than ours"
        print(f"at {h * 1e3:g} ms ({verdict}) MuJoCo takes {t / t_ours:.1f}x our compiled time")

    # a UR5 (gravity, adaptive law, the default gains), compiled against the Python loop,
    # at a set point and along a quintic (the gravity terms at q_d(t) at every evaluation)
    ur5 = setup.from_options(robot="ur5", q0=UR5[0], qf=UR5[1], duration=UR5[2])
    task = ur5.task
    print()
    for label, target in (("set point", task.qf),
                          ("quintic", quintic(task.q0, task.qf, task.duration))):  # fmt: skip
        t_c, t_p, gap, run = engines(ur5.arm, ur5.controller, task.q0, target, task.horizon,
                                     2.0, max(5, args.repeats // 2))  # fmt: skip
        moving = 0 if label == "set point" else int(((run.t > 0) & (run.t < task.duration)).sum())
        print(floor(ur5.arm, run.nfev, t_c, moving))
        print(f"UR5, {task.horizon:g} s with gravity, 2 kg, adaptive PD, {label}: "
              f"compiled {t_c * 1e3:.2f} ms, Python loop {t_p * 1e3:.2f} ms: {t_p / t_c:.1f}x "
              f"({run.nfev} evaluations, {t_c / run.nfev * 1e6:.2f} us each; the loops differ "
              f"by {gap:.1e} rad)")  # fmt: skip
    print()
    tracking(max(5, args.repeats // 2))

    # the evidence behind the default tolerances: accuracy against time, several payloads
    print()
    print("dopri5 tolerance sweep (atol = rtol / 10), worst over payloads 0, 3, 8 kg and the")
    print("Fig. 5, 6, 7 turns of joint 1; reference RK4 at dt/10")
    print(f"{'rtol':>8s} {'time [ms]':>10s} {'max |q err| [rad]':>18s}")
    cases = [
        (Q0 + np.array([d, 0.0]), m) for d in (np.pi / 2, -np.pi / 2, np.pi) for m in (0, 3, 8)
    ]
    refs = [simulate(arm, law, Q0, qf, DURATION, m, method="rk4", substeps=10).q for qf, m in cases]
    for rtol in (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9):
        worst, times = 0.0, []
        for (qf, m), ref in zip(cases, refs, strict=True):
            res = {}

            def one(qf=qf, m=m, res=res, rtol=rtol):
                res["r"] = simulate(arm, law, Q0, qf, DURATION, m, rtol=rtol, atol=rtol / 10)

            times.append(median_time(one, 3))
            worst = max(worst, float(np.abs(res["r"].q - ref).max()))
        print(f"{rtol:8.0e} {statistics.median(times) * 1e3:10.2f} {worst:18.2e}")


if __name__ == "__main__":
    main()

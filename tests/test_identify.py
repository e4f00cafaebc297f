"""Identifying the payload from a logged motion (payload.identification) and the load-data forms
(payload.loads.rigid): simulated logs written here with Pinocchio (the load appended to the
payload's joint as a body, independently of the toolkit's regressor), exact and noisy."""

from __future__ import annotations

import json

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from payload.cli import main
from payload.identification import excitation, identify, log_from_arrays, write_log
from payload.identification.consistent import (
    from_theta,
    is_consistent,
    parameters,
    pseudo_inertia,
    to_theta,
)
from payload.identification.log import LogError
from payload.loads.rigid import Load, rotation_zyx
from robot import Arm

MASS, COM = 1.8, np.array([0.02, -0.03, 0.09])
INERTIA = np.array([[0.021, 0.002, -0.001], [0.002, 0.032, 0.003], [-0.001, 0.003, 0.016]])
INERTIA6 = np.array([0.021, 0.032, 0.016, 0.002, -0.001, 0.003])
RATE = 500.0


@pytest.fixture(scope="module")
def arms():
    return {name: Arm.from_example_robot_data(name) for name in ("ur5", "panda")}


@pytest.fixture(scope="module")
def motions(arms):
    return {name: excitation(arm, 20.0, payload_guess=2.0) for name, arm in arms.items()}


def _loaded_model(arm: Arm) -> tuple[pin.Model, pin.Data]:
    """The arm's model with the load appended to the payload frame's joint as a body."""
    model = arm.model.copy()
    frame = model.frames[arm.payload_frame_id]
    model.appendBodyToJoint(frame.parentJoint, pin.Inertia(MASS, COM, INERTIA), frame.placement)
    return model, model.createData()


def _log(arm, motion, *, noise=False, derivatives=False, friction=None, seed=1, armature=0.0):
    t = motion.times(RATE)
    q, v, a = motion.sample(t)
    model, data = _loaded_model(arm)
    tau = np.array([pin.rnea(model, data, *x) for x in zip(q, v, a, strict=True)])
    tau += arm.drives.friction(v)  # the robot's own drives (panda's URDF damping 0.003)
    if friction is not None:
        tau += friction[0] * v + friction[1] * np.sign(v)
    tau += armature * a  # a rotor inertia the model does not have
    if noise:
        rng = np.random.default_rng(seed)
        q = q + rng.normal(scale=1e-5, size=q.shape)
        tau = tau + rng.normal(size=tau.shape) * 0.002 * arm.effort_limit
    if derivatives:
        return log_from_arrays(arm, t, q, tau, v, a)
    return log_from_arrays(arm, t, q, tau)


@pytest.mark.parametrize("name", ["ur5", "panda"])
@pytest.mark.parametrize("derivatives", [False, True])
def test_an_exact_log_gives_the_load(arms, motions, name, derivatives):
    """Noise-free: mass to 0.1 %, COG to 0.5 mm, inertia to 5e-4 kg m² (from positions
    alone, filtered and differentiated, or with the log's velocities and accelerations)."""
    found = identify(arms[name], _log(arms[name], motions[name], derivatives=derivatives))
    assert found.identified and not found.projected
    assert abs(found.mass - MASS) <= 1e-3 * MASS
    assert np.abs(found.com - COM).max() <= 5e-4
    assert np.abs(found.inertia - INERTIA6).max() <= 5e-4
    assert found.condition < 100.0
    assert max(found.residual_rms.values()) < 1e-6


def test_a_noisy_log_gives_the_load_within_its_deviations(arms, motions):
    """Torque noise 0.2 % of the effort limits, positions to 1e-5 rad (UR5): mass within
    2 %, COG within 3 mm, a real body, and the errors within three standard deviations."""
    arm = arms["ur5"]
    for seed in (1, 2):
        found = identify(arm, _log(arm, motions["ur5"], noise=True, seed=seed))
        assert found.identified
        assert abs(found.mass - MASS) <= 0.02 * MASS
        assert np.abs(found.com - COM).max() <= 3e-3
        assert is_consistent(found.parameters)
        assert abs(found.mass - MASS) <= 3.0 * found.std["mass"]
        assert np.all(np.abs(found.com - COM) <= 3.0 * found.std["com"])
        assert np.all(np.abs(found.inertia - INERTIA6) <= 3.0 * found.std["inertia"])
        noise = 0.002 * arm.effort_limit
        rms = np.array(list(found.residual_rms.values()))
        assert np.all(rms <= noise) and np.all(rms >= 0.05 * noise)  # filtered noise


def test_one_joint_moving_does_not_identify_the_inertia(arms, motions):
    arm, motion = arms["ur5"], motions["ur5"]
    t = motion.times(RATE)
    q, v, a = motion.sample(t)
    still = np.tile(motion.center, (t.size, 1))
    q, v, a = (np.column_stack([x[:, 0], still[:, 1:] * (x is q)]) for x in (q, v, a))
    model, data = _loaded_model(arm)
    tau = np.array([pin.rnea(model, data, *x) for x in zip(q, v, a, strict=True)])
    found = identify(arm, log_from_arrays(arm, t, q, tau, v, a))
    assert not found.identified and found.status == "partial"
    assert found.inertia is None and found.load() is None
    assert {"Ixx", "Izz"} <= set(found.not_identifiable)
    assert found.condition > 1e6 and found.notes


def test_friction_is_fitted_alongside(arms, motions):
    arm = arms["ur5"]
    viscous, coulomb = 0.8, 1.5
    log = _log(arm, motions["ur5"], derivatives=True, friction=(viscous, coulomb))
    found = identify(arm, log, friction=True)
    assert abs(found.mass - MASS) <= 1e-3 * MASS
    for fv, fc in found.friction.values():
        assert abs(fv - viscous) < 1e-6 and abs(fc - coulomb) < 1e-6
    assert abs(identify(arm, log).mass - MASS) > 1e-3 * MASS  # unmodelled, it biases
    assert all(abs(ja) < 1e-6 for ja in found.armature.values())


def test_the_rotor_inertia_is_fitted_with_the_friction(arms, motions):
    """A rotor inertia of 0.3 kg m² on every joint that the URDF lacks: the friction fit's q̈
    column gives it (to 1e-6 on an exact log), and the payload's mass is still exact; and
    an arm whose drives carry it (robot.Drives) has nothing left to fit."""
    from robot import Drives

    arm = arms["ur5"]
    log = _log(arm, motions["ur5"], derivatives=True, friction=(0.8, 1.5), armature=0.3)
    found = identify(arm, log, friction=True)
    assert abs(found.mass - MASS) <= 1e-3 * MASS
    assert all(abs(ja - 0.3) < 1e-6 for ja in found.armature.values()), found.armature
    modelled = arm.with_drives(Drives.zero(arm.nv).set("armature", dict.fromkeys(range(6), 0.3),
                                                       "option"))  # fmt: skip
    again = identify(modelled, log, friction=True)
    assert all(abs(ja) < 1e-6 for ja in again.armature.values())
    assert abs(again.mass - MASS) <= 1e-3 * MASS


def test_the_excitation_starts_and_ends_at_rest_within_the_limits(arms, motions):
    for name, arm in arms.items():
        motion = motions[name]
        t = motion.times(200.0)
        q, v, a = motion.sample(t)
        for k in (0, -1):
            np.testing.assert_allclose(q[k], motion.center, atol=1e-12)
            np.testing.assert_allclose(v[k], 0.0, atol=1e-12)
            np.testing.assert_allclose(a[k], 0.0, atol=1e-9)
        lower, upper = arm.position_limits
        assert np.all(q >= lower) and np.all(q <= upper)
        assert np.all(np.abs(v) <= arm.velocity_limits)
        assert np.all(np.abs(arm.torques(q, v, a, 2.0)) <= arm.effort_limit)
        # the derivatives are the positions' (central differences)
        dt = t[1] - t[0]
        np.testing.assert_allclose(np.gradient(q, dt, axis=0)[1:-1], v[1:-1], atol=2e-3)
        assert motion.condition < 20.0


def test_pseudo_inertia_and_log_cholesky(rng):
    body = pin.Inertia(MASS, COM, INERTIA)
    pi = body.toDynamicParameters()
    np.testing.assert_allclose(parameters(pseudo_inertia(pi)), pi, atol=1e-15)
    assert is_consistent(pi)
    np.testing.assert_allclose(from_theta(to_theta(pi)), pi, rtol=1e-9, atol=1e-12)
    for _ in range(20):
        assert is_consistent(from_theta(rng.normal(size=10)))
    bad = pi.copy()
    bad[4] = -0.5  # Ixx < 0: not a body
    assert not is_consistent(bad)
    assert is_consistent(from_theta(to_theta(bad)))


def test_kuka_and_ur_load_data_of_a_known_load():
    """A load whose principal axes are turned by A, B, C = 30, -20, 10 deg, principal
    moments 0.01, 0.02, 0.03 kg m²: KUKA's angles and moments back, UR's tensor line."""
    r = rotation_zyx(30.0, -20.0, 10.0)
    tensor = r @ np.diag([0.01, 0.02, 0.03]) @ r.T
    load = Load(2.5, [0.01, -0.02, 0.12], tensor)
    k = load.kuka()
    assert k["M"] == 2.5
    np.testing.assert_allclose([k["X"], k["Y"], k["Z"]], [10.0, -20.0, 120.0], atol=1e-9)
    np.testing.assert_allclose([k["A"], k["B"], k["C"]], [30.0, -20.0, 10.0], atol=1e-7)
    np.testing.assert_allclose([k["JX"], k["JY"], k["JZ"]], [0.01, 0.02, 0.03], atol=1e-12)
    ur = load.ur()
    assert ur.startswith("set_target_payload(2.5000, [0.010000, -0.020000, 0.120000], [")
    six = [float(x) for x in ur.split("[")[2].rstrip("])").split(",")]
    want = [tensor[0, 0], tensor[1, 1], tensor[2, 2], tensor[0, 1], tensor[0, 2], tensor[1, 2]]
    np.testing.assert_allclose(six, want, atol=1e-6)
    diagonal = Load(1.0, [0, 0, 0], [0.3, 0.2, 0.1, 0, 0, 0]).kuka()
    assert (diagonal["A"], diagonal["B"], diagonal["C"]) == (0.0, 0.0, 0.0)
    assert (diagonal["JX"], diagonal["JY"], diagonal["JZ"]) == (0.3, 0.2, 0.1)


def test_the_cli_identifies_a_log_and_writes_an_excitation(arms, motions, tmp_path, capsys):
    arm = arms["ur5"]
    log = _log(arm, motions["ur5"])
    path = write_log(tmp_path / "log.csv", arm, log.t, log.q, log.tau)
    assert main(["identify", "--robot", "ur5", "--log", str(path), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["status"] == "identified" and abs(data["mass"] - MASS) < 1e-3 * MASS
    assert set(data) >= {"mass", "com", "inertia", "std", "residual_rms", "condition"}
    assert data["load_data"]["ur"].startswith("set_target_payload(1.8000, [0.020000")
    assert main(["identify", "--robot", "ur5", "--log", str(path)]) == 0
    out = capsys.readouterr().out
    assert "mass [kg]" in out and "set_target_payload" in out and "$LOAD" in out
    target = tmp_path / "excite.csv"
    assert main(["excite", "--robot", "ur5", "--duration", "5", "--rate", "100",
                 "--out", str(target), "--json"]) == 0  # fmt: skip
    summary = json.loads(capsys.readouterr().out)
    header = target.read_text().splitlines()[0].split(",")
    assert header[:2] == ["t", "shoulder_pan_joint"] and "a_wrist_3_joint" in header
    assert summary["samples"] == 501 and summary["peak_effort_usage"] <= 0.8 + 1e-9


def _write(path, lines):
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize(
    "edit, words",
    [
        (lambda h, rows: (h[:-1], [r[:-1] for r in rows]), "no column 'tau_wrist_3_joint'"),
        (lambda h, rows: ([*h, "gripper"], [[*r, "0"] for r in rows]), "names no moving joint"),
        (lambda h, rows: (h, [*rows[:5], rows[3], *rows[6:]]), "t must increase"),
        (lambda h, rows: (h, [*rows[:3], ["nan"] * len(h), *rows[4:]]), "is not finite"),
        (lambda h, rows: (h, rows[:1]), "1 sample(s)"),
        (lambda h, rows: (h, [*rows[:2], ["x"] * len(h), *rows[3:]]), "'x' is not a number"),
    ],
)
def test_a_bad_log_is_one_line(arms, tmp_path, capsys, edit, words):
    arm = arms["ur5"]
    n = arm.nv
    header = ["t", *arm.joint_names, *(f"tau_{j}" for j in arm.joint_names)]
    rows = [[f"{k * 0.01:g}"] + ["0.1"] * (2 * n) for k in range(60)]
    h, r = edit(header, rows)
    path = _write(tmp_path / "bad.csv", [",".join(h)] + [",".join(x) for x in r])
    assert main(["identify", "--robot", "ur5", "--log", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err


def test_a_log_of_arrays_is_checked(arms):
    arm = arms["ur5"]
    with pytest.raises(LogError, match=r"q must have shape \(30, 6\)"):
        log_from_arrays(arm, np.arange(30.0), np.zeros((30, 5)), np.zeros((30, 6)))
    with pytest.raises(LogError, match="cutoff 400 Hz"):
        identify(arm, log_from_arrays(arm, np.arange(30) / 100.0, np.zeros((30, 6)),
                                      np.zeros((30, 6))), cutoff=400.0)  # fmt: skip
    panda_log = log_from_arrays(arms["panda"], np.arange(30) / 100.0, np.zeros((30, 7)),
                                np.zeros((30, 7)))  # fmt: skip
    with pytest.raises(LogError, match=r"^the log has 7 joints; ur5 has 6 \(shoulder_pan_j"):
        identify(arm, panda_log)
    with pytest.raises(LogError, match=r"^the tare has 7 joints; ur5 has 6"):
        identify(arm, log_from_arrays(arm, np.arange(30) / 100.0, np.zeros((30, 6)),
                                      np.zeros((30, 6))), tare=panda_log)  # fmt: skip
    for log, tare, words in ((None, None, "log must be a MotionLog (payload.read_log, or "
                              "payload.identification.log_from_arrays), got NoneType"),
                             (panda_log, "tare.csv", "tare must be a MotionLog"),
                             ({"t": [0.0]}, None, "log must be a MotionLog")):  # fmt: skip
        with pytest.raises(LogError) as caught:
            identify(arms["panda"], log, tare=tare)
        assert words in str(caught.value)
    with pytest.raises(LogError, match=r"^arm must be a robot\.Arm, got str"):
        identify("panda", panda_log)


def _perturbed(arm: Arm, seed: int) -> pin.Model:
    """The arm's model with every link's mass and inertia off by up to ±5 % (the robot
    that its URDF is not)."""
    rng = np.random.default_rng(seed)
    model = arm.model.copy()
    for j in range(1, model.njoints):
        body = model.inertias[j]
        scale = 1.0 + rng.uniform(-0.05, 0.05)
        model.inertias[j] = pin.Inertia(body.mass * scale, body.lever.copy(),
                                        np.asarray(body.inertia) * scale)  # fmt: skip
    return model


@pytest.mark.slow
@pytest.mark.parametrize("name, seed", [("ur5", 0), ("ur5", 1), ("ur5", 2), ("panda", 0)])
def test_a_tare_log_cancels_the_models_error(arms, motions, name, seed):
    """Link masses and inertias ±5 % off, Gaz-like friction the model lacks, torque noise:
    against the nominal URDF the loaded log alone misses the mass; with a tare log of the same
    excitation (shifted by 7.3 ms) the mass is within 1 % and the COG within 3 mm. (The
    issue's ten seeds at 1 % noise on three arms: docs/tare_study.py.)"""
    arm = arms[name]
    motion = motions[name]
    t = motion.times(RATE)
    q, v, a = motion.sample(t)
    true = _perturbed(arm, seed)
    loaded = true.copy()
    frame = loaded.frames[arm.payload_frame_id]
    loaded.appendBodyToJoint(frame.parentJoint, pin.Inertia(MASS, COM, INERTIA), frame.placement)
    rng = np.random.default_rng(seed + 10)
    friction = 0.5 * v + 0.6 * np.tanh(v / 0.05)

    def torques(model):
        data = model.createData()
        tau = np.array([pin.rnea(model, data, *x) for x in zip(q, v, a, strict=True)])
        return tau + friction + rng.normal(size=tau.shape) * 0.002 * arm.effort_limit

    shift = 0.0073
    log = log_from_arrays(arm, t, q, torques(loaded), v, a)
    tare = log_from_arrays(arm, t + shift, q, torques(true), v, a)
    alone = identify(arm, log)
    assert abs(alone.mass - MASS) > 0.01 * MASS  # the model's error lands in the payload
    found = identify(arm, log, tare=tare)
    assert found.mode == "tare" and alone.mode == "model"
    assert abs(found.mass - MASS) <= 0.01 * MASS, found.mass
    assert np.abs(found.com - COM).max() <= 3e-3, found.com


def _scaled(arm: Arm, seed: int, share: float) -> pin.Model:
    """The arm's model with every link's ten parameters scaled by 1 + U(-share, share)."""
    rng = np.random.default_rng(seed)
    model = arm.model.copy()
    for j in range(1, model.njoints):
        body, scale = model.inertias[j], 1.0 + rng.uniform(-share, share)
        model.inertias[j] = pin.Inertia(body.mass * scale, body.lever.copy(),
                                        np.asarray(body.inertia) * scale)  # fmt: skip
    return model


@pytest.mark.slow
def test_the_sigma_counts_the_models_own_error(arms, motions):
    """Links 2 % off (the URDF a good one), 0.2 % torque noise, no tare: the residual sits at
    the noise floor, so the fit says identified, and the mass is off by up to 80 σ of the
    noise's alone; with the model's error counted (each link 2 % off, one σ: the default)
    every seed's mass is within 2 σ, and the answer says what σ counts. With a tare log the
    error cancels and σ is the noise's."""
    arm, motion = arms["ur5"], motions["ur5"]
    t = motion.times(RATE)
    q, v, a = motion.sample(t)
    worst_bare, worst = 0.0, 0.0
    for seed in range(3):
        true = _scaled(arm, seed, 0.02)
        loaded = true.copy()
        frame = loaded.frames[arm.payload_frame_id]
        loaded.appendBodyToJoint(frame.parentJoint, pin.Inertia(MASS, COM, INERTIA),
                                 frame.placement)  # fmt: skip
        data = loaded.createData()
        rng = np.random.default_rng(seed)
        tau = np.array([pin.rnea(loaded, data, *x) for x in zip(q, v, a, strict=True)])
        log = log_from_arrays(arm, t, q, tau + rng.normal(size=tau.shape) * 0.002
                              * arm.effort_limit, v, a)  # fmt: skip
        bare, found = identify(arm, log, model_error=0.0), identify(arm, log)
        assert bare.identified and found.identified
        assert bare.mass == found.mass and found.std["mass"] > 10 * bare.std["mass"]
        worst_bare = max(worst_bare, abs(bare.mass - MASS) / bare.std["mass"])
        worst = max(worst, abs(found.mass - MASS) / found.std["mass"])
        assert any("σ counts the arm's own error" in n for n in found.notes)
    assert worst_bare > 10.0 and worst <= 2.0, (worst_bare, worst)
    tared = identify(
        arm,
        log,
        tare=log_from_arrays(
            arm,
            t,
            q,
            np.array([pin.rnea(true, true.createData(), *x) for x in zip(q, v, a, strict=True)]),
            v,
            a,
        ),
    )
    assert not any("σ counts" in n for n in tared.notes)
    with pytest.raises(LogError, match="model_error"):
        identify(arm, log, model_error=-0.1)


@pytest.mark.slow
def test_the_sigma_counts_the_model_error_the_residual_shows(arms, motions):
    """Links ±10 % off (a poor URDF: 5.8 % RMS), 1 % torque noise, which hides the error's
    own part of the residual well enough that the fit says identified: the residual's excess
    over the noise floor shows the share (between a third and twice the links' RMS share),
    σ counts it, and every seed's mass is within 2 σ, where the 2 % prior's σ leaves one
    beyond 3 σ (a seed whose error the fit absorbs shows none: its mass is close anyway).
    On the arm's own model the residual shows nothing above the floor: the prior stands."""
    arm, motion = arms["ur5"], motions["ur5"]
    t = motion.times(RATE)
    q, v, a = motion.sample(t)
    worst, worst_prior, shown = 0.0, 0.0, 0
    for seed in range(3):
        for share in (0.1, 0.0):
            true = _scaled(arm, seed, share)
            frame = true.frames[arm.payload_frame_id]
            true.appendBodyToJoint(frame.parentJoint, pin.Inertia(MASS, COM, INERTIA),
                                   frame.placement)  # fmt: skip
            data = true.createData()
            tau = np.array([pin.rnea(true, data, *x) for x in zip(q, v, a, strict=True)])
            noise = np.random.default_rng(seed).normal(size=tau.shape) * 0.01 * arm.effort_limit
            log = log_from_arrays(arm, t, q, tau + noise, v, a)
            found, bare = identify(arm, log), identify(arm, log, model_error=0.0)
            counted, seen = found.model_share
            assert found.identified and bare.model_share is None
            if share == 0.0:  # the arm's own model: the prior stands
                assert seen == 0.0 and counted == 0.02
                assert any("a stated prior" in n for n in found.notes)
                continue
            if seen > 0.02:
                shown += 1
                assert 0.1 / np.sqrt(3) / 3 < seen < 2 * 0.1 / np.sqrt(3) and counted == seen
                assert any(f"shows {100 * seen:.2g} %, more than" in n for n in found.notes)
            err = abs(found.mass - MASS)
            worst = max(worst, err / found.std["mass"])
            # σ at the prior: the noise's part and the model's scaled by (prior / counted)²
            noise_var = bare.std["mass"] ** 2
            model_var = (0.02 / counted) ** 2 * (found.std["mass"] ** 2 - noise_var)
            prior = np.sqrt(noise_var + model_var)
            worst_prior = max(worst_prior, err / prior)
    assert shown >= 2 and worst <= 2.0 and worst_prior > 3.0, (shown, worst, worst_prior)


def _two_motion_logs(arm, true, seconds, seed, friction=None, noise=0.002):
    """A loaded log along one excitation and an empty one along another, made with the
    model ``true`` (the robot its URDF is not), friction and torque noise added."""
    loaded = true.copy()
    frame = loaded.frames[arm.payload_frame_id]
    loaded.appendBodyToJoint(frame.parentJoint, pin.Inertia(MASS, COM, INERTIA), frame.placement)
    rng = np.random.default_rng(seed + 10)
    logs = []
    for model, motion_seed in ((loaded, 0), (true, 5)):
        motion = excitation(arm, seconds, payload_guess=2.0, seed=motion_seed)
        t = motion.times(RATE)
        q, v, a = motion.sample(t)
        data = model.createData()
        tau = np.array([pin.rnea(model, data, *x) for x in zip(q, v, a, strict=True)])
        if friction is not None:
            tau += friction[0] * v + friction[1] * np.sign(v)
        tau += rng.normal(size=tau.shape) * noise * arm.effort_limit
        logs.append(log_from_arrays(arm, t, q, tau, v, a))
    return logs


def test_a_tare_log_of_another_motion_is_fitted_with_the_arms_parameters(arms):
    """Exact logs of two excitations: the arm's base parameters (QR with pivoting over both
    logs' regressors) and the payload fitted together give the load, mode two_motions."""
    arm = arms["ur5"]
    log, tare = _two_motion_logs(arm, arm.model, 4.0, 0, noise=0.0)
    found = identify(arm, log, tare=tare)
    assert found.mode == "two_motions" and found.identified, found.notes
    assert abs(found.mass - MASS) <= 1e-6 * MASS
    assert np.abs(found.com - COM).max() <= 1e-6
    assert "36 base parameters" in found.notes[0]  # UR5's 60 link parameters reduce to 36


@pytest.mark.slow
@pytest.mark.parametrize("name, seed, friction", [("ur5", 0, False), ("ur5", 1, True)])
def test_a_tare_log_of_another_motion_corrects_the_models_error(arms, name, seed, friction):
    """Links ±5 % off, torque noise, the empty run along another excitation (8 s each): the
    arm's corrections fitted from both logs give the mass within 1 % and the COG within
    3 mm (measured: 0.02-0.12 %, 0.2-0.5 mm on UR5, 0.03 %, 0.1 mm on Panda); friction the
    model lacks is fitted with --friction; left unfitted it is a model_mismatch that says to
    fit it."""
    arm = arms[name]
    true = _perturbed(arm, seed)
    push = (0.5, 0.6) if friction else None
    log, tare = _two_motion_logs(arm, true, 8.0, seed, push)
    found = identify(arm, log, tare=tare, friction=friction)
    assert found.mode == "two_motions" and found.identified, found.mismatch
    assert abs(found.mass - MASS) <= 0.01 * MASS, found.mass
    assert np.abs(found.com - COM).max() <= 3e-3, found.com
    if friction:
        unfitted = identify(arm, log, tare=tare)
        assert unfitted.status == "model_mismatch"
        assert "fit it (--friction)" in unfitted.mismatch[0]


def test_the_cli_takes_a_tare_log(arms, motions, tmp_path, capsys):
    arm = arms["ur5"]
    motion = motions["ur5"]
    t = motion.times(RATE)
    q, v, a = motion.sample(t)
    model, data = _loaded_model(arm)
    empty = arm.model.createData()
    loaded = np.array([pin.rnea(model, data, *x) for x in zip(q, v, a, strict=True)])
    bare = np.array([pin.rnea(arm.model, empty, *x) for x in zip(q, v, a, strict=True)])
    # a torque sensor's offset, in both logs: it cancels
    write_log(tmp_path / "loaded.csv", arm, t, q, loaded + 3.0, v, a)
    write_log(tmp_path / "empty.csv", arm, t, q, bare + 3.0, v, a)
    args = ["identify", "--robot", "ur5", "--log", str(tmp_path / "loaded.csv"), "--json"]
    assert main([*args, "--tare", str(tmp_path / "empty.csv")]) == 0
    found = json.loads(capsys.readouterr().out)
    assert found["mode"] == "tare" and abs(found["mass"] - MASS) <= 1e-6 * MASS


def _bad_logs(arms, motions):
    """The issue's logs that contradict the fit, each with the words its finding has."""
    ur5 = arms["ur5"]
    good = _log(ur5, motions["ur5"], noise=True)
    t, q, tau = good.t, good.q, good.tau
    few = _log(ur5, motions["ur5"], derivatives=True)
    pick = np.linspace(0, few.t.size - 1, 25).astype(int)
    motion = motions["ur5"]
    tt = motion.times(RATE)
    qq, vv, aa = motion.sample(tt)
    true = _perturbed(ur5, 4)
    loaded = true.copy()
    frame = loaded.frames[ur5.payload_frame_id]
    loaded.appendBodyToJoint(frame.parentJoint, pin.Inertia(MASS, COM, INERTIA), frame.placement)
    data = loaded.createData()
    rng = np.random.default_rng(4)
    off = np.array([pin.rnea(loaded, data, *x) for x in zip(qq, vv, aa, strict=True)])
    off += rng.normal(size=off.shape) * 0.002 * ur5.effort_limit
    ur10 = Arm.from_example_robot_data("ur10")
    flat = Arm.from_example_robot_data("ur5", gravity=0.0)
    short = log_from_arrays(ur5, few.t[pick], few.q[pick], few.tau[pick], few.v[pick],
                            few.a[pick])  # fmt: skip
    return {
        "degrees": (ur5, log_from_arrays(ur5, t, np.degrees(q), tau), "in degrees"),
        "zero torques": (ur5, log_from_arrays(ur5, t, q, 0 * tau), "constant"),
        "signs flipped": (ur5, log_from_arrays(ur5, t, q, -tau), "unexplained"),
        "another arm": (ur10, log_from_arrays(ur10, t, q, tau), "unexplained"),
        "gravity 0": (flat, log_from_arrays(flat, t, q, tau), "unexplained"),
        "milliseconds": (ur5, log_from_arrays(ur5, 1000 * t, q, tau), "milliseconds"),
        "25 samples": (ur5, short, "too few"),
        "5 % model error": (ur5, log_from_arrays(ur5, tt, qq, off), "unexplained"),
    }


@pytest.mark.parametrize("case", ["degrees", "zero torques", "signs flipped", "another arm",
                                  "gravity 0", "milliseconds", "25 samples",
                                  "5 % model error"])  # fmt: skip
def test_a_log_that_contradicts_the_fit_is_never_identified(arms, motions, case):
    """Each of the issue's logs: not ``identified``, the finding named (``model_mismatch``,
    or ``partial`` for too few samples), no load data given."""
    arm, log, words = _bad_logs(arms, motions)[case]
    found = identify(arm, log)
    assert found.status == ("partial" if case == "25 samples" else "model_mismatch"), (
        case, found.status, found.mismatch, found.limits)  # fmt: skip
    assert found.load() is None and "load_data" not in found.to_dict()
    assert any(words in line for line in (*found.mismatch, *found.limits)), (
        found.mismatch, found.limits)  # fmt: skip


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_a_log_the_model_explains_is_identified(arms, motions, name):
    """Noise alone (0.2 % of the limits, two seeds) or none: the residual sits at the log's
    own noise floor, nothing is flagged."""
    for seed in (1, 2):
        found = identify(arms[name], _log(arms[name], motions[name], noise=True, seed=seed))
        assert found.status == "identified", (found.mismatch, found.limits)
    exact = identify(arms[name], _log(arms[name], motions[name]))
    assert exact.status == "identified"


def test_the_cli_says_model_mismatch_and_exits_3(arms, motions, tmp_path, capsys):
    from payload.cli import main

    arm, log, _ = _bad_logs(arms, motions)["signs flipped"]
    path = tmp_path / "flipped.csv"
    names = arm.joint_names
    header = ["t", *names, *[f"tau_{n}" for n in names]]
    rows = [",".join(f"{x:.17g}" for x in (t, *q, *tau))
            for t, q, tau in zip(log.t, log.q, log.tau, strict=True)]  # fmt: skip
    _write(path, [",".join(header), *rows])
    assert main(["identify", "--robot", "ur5", "--log", str(path)]) == 3
    out = capsys.readouterr().out
    lines = [line for line in out.splitlines() if line.startswith("model mismatch: ")]
    assert len(lines) == 1 and "tare" in lines[0]
    assert "KUKA:" not in out and "UR:" not in out
    assert main(["identify", "--robot", "ur5", "--log", str(path), "--json"]) == 3
    data = json.loads(capsys.readouterr().out)
    assert data["status"] == "model_mismatch" and data["mismatch"]


def _write_bag(path, arm, log, *, extra_joint=False, stamp0=1_700_000_000):
    """``log`` as a ROS 2 bag of sensor_msgs/JointState on /joint_states, written by rosbags
    (header stamps in integer nanoseconds from ``stamp0`` s; ``extra_joint``: a gripper's
    state in every message too, and a message of it alone between)."""
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    JointState = store.types["sensor_msgs/msg/JointState"]
    Header = store.types["std_msgs/msg/Header"]
    Time = store.types["builtin_interfaces/msg/Time"]
    names = list(arm.joint_names) + (["gripper"] if extra_joint else [])
    with Writer(path, version=9) as writer:
        conn = writer.add_connection("/joint_states", JointState.__msgtype__, typestore=store)
        for k, t in enumerate(log.t):
            ns = stamp0 * 1_000_000_000 + round(t * 1e9)
            extra = [0.01] if extra_joint else []
            msg = JointState(Header(Time(ns // 1_000_000_000, ns % 1_000_000_000), "base"),
                             names, np.array([*log.q[k], *extra]), np.array([], dtype=float),
                             np.array([*log.tau[k], *extra]))  # fmt: skip
            writer.write(conn, ns, store.serialize_cdr(msg, JointState.__msgtype__))
            if extra_joint and k == 3:
                alone = JointState(Header(Time(ns // 1_000_000_000, 1), "base"), ["gripper"],
                                   np.array([0.0]), np.array([0.0]), np.array([0.0]))  # fmt: skip
                writer.write(conn, ns + 1, store.serialize_cdr(alone, JointState.__msgtype__))
    return path


@pytest.mark.parametrize("extra_joint", [False, True])
def test_a_ros2_bag_and_the_same_log_as_csv_give_the_same_answer(arms, motions, tmp_path,
                                                                 extra_joint):  # fmt: skip
    """A bag written by rosbags from a simulated log (a gripper's state in the messages too,
    and one message of it alone) against the same log written as the toolkit's CSV: the
    same samples read back, and the same fit to 1e-12. (An exact log: a noisy one's fit is
    projected onto a real body by an iterative solver, whose own tolerance is 1e-9.)"""
    from payload.identification import read_log
    from payload.identification.formats import kind_of, read_any

    arm = arms["ur5"]
    log = _log(arm, motions["ur5"])
    bag = _write_bag(tmp_path / "bag", arm, log, extra_joint=extra_joint)
    assert kind_of(bag) == "bag"
    from_bag = read_any(bag, arm)
    np.testing.assert_allclose(from_bag.t, log.t - log.t[0], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(from_bag.q, log.q)
    np.testing.assert_array_equal(from_bag.tau, log.tau)
    csv_path = write_log(tmp_path / "log.csv", arm, from_bag.t, log.q, log.tau)
    a, b = identify(arm, from_bag), identify(arm, read_log(csv_path, arm))
    assert a.status == b.status == "identified"
    assert abs(a.mass - b.mass) <= 1e-12
    np.testing.assert_allclose(a.com, b.com, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.inertia, b.inertia, rtol=0, atol=1e-12)


def test_an_rtde_recording_is_read_as_ur_writes_it(arms, motions, tmp_path, capsys):
    """UR's record.py's space-separated columns (timestamp, actual_q_i, actual_qd_i,
    target_moment_i; or actual_current_i with a torque constant): the fit of the same log."""
    from payload.identification.formats import read_any

    arm = arms["ur5"]
    motion = motions["ur5"]
    t = motion.times(RATE)
    _, v, _ = motion.sample(t)
    log = _log(arm, motion)
    header = (["timestamp"] + [f"actual_q_{i}" for i in range(6)]
              + [f"actual_qd_{i}" for i in range(6)] + [f"target_moment_{i}" for i in range(6)]
              + [f"actual_current_{i}" for i in range(6)])  # fmt: skip
    gains = np.array([0.125, 0.125, 0.125, 0.0922, 0.0922, 0.0922])
    rows = [" ".join(f"{x:.17g}" for x in (tk, *log.q[k], *v[k], *log.tau[k],
                                           *(log.tau[k] / gains)))
            for k, tk in enumerate(log.t)]  # fmt: skip
    path = _write(tmp_path / "robot_data.csv", [" ".join(header), *rows])
    reference = identify(arm, log_from_arrays(arm, log.t - log.t[0], log.q, log.tau, v))
    for options in ({}, {"torque_constant": gains}):
        found = identify(arm, read_any(path, arm, **options))
        assert found.status == "identified"
        assert abs(found.mass - reference.mass) <= 1e-9
    assert main(["identify", "--robot", "ur5", "--log", str(path), "--describe-log"]) == 0
    out = capsys.readouterr().out
    assert "RTDE log: 10001 samples" in out and "rate 500 Hz" in out and "no gaps" in out


@pytest.mark.parametrize("make, words", [
    (lambda p: p.write_bytes(b"\x89MCAP0\r\n" + bytes(200)), "not a readable ROS 2 bag"),
    (lambda p: p.mkdir(), "not a readable ROS 2 bag"),
])  # fmt: skip
def test_a_damaged_bag_is_one_line(arms, tmp_path, capsys, make, words):
    path = tmp_path / "broken.mcap"
    make(path)
    assert main(["identify", "--robot", "ur5", "--log", str(path)]) == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1, err


def test_a_bag_without_the_arms_joints_or_topic_names_them(arms, motions, tmp_path, capsys):
    arm = arms["ur5"]
    log = _log(arm, motions["ur5"])
    bag = _write_bag(tmp_path / "bag", arm, log)
    assert main(["identify", "--robot", "panda", "--log", str(bag)]) == 2
    assert "no message on /joint_states has position and effort" in capsys.readouterr().err
    assert main(["identify", "--robot", "ur5", "--log", str(bag), "--topic", "/js"]) == 2
    assert "no topic '/js' (topics: /joint_states" in capsys.readouterr().err


_RTDE_HEADER = " ".join(["timestamp", *[f"actual_q_{i}" for i in range(6)],
                         *[f"target_moment_{i}" for i in range(6)]])  # fmt: skip


@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])  # fmt: skip
@given(st.text(alphabet="0123456789.-e \n,nafx", max_size=800))
def test_any_text_after_an_rtde_header_gives_a_log_or_one_error(arms, tmp_path, body):
    from payload.identification.formats import read_any

    path = tmp_path / "rtde.csv"
    path.write_text(_RTDE_HEADER + "\n" + body)
    try:
        read_any(path, arms["ur5"])
    except LogError as exc:
        assert "\n" not in str(exc)


def test_poorly_identified_quantities_are_named(arms, motions):
    """An exact log names none; with torque noise of 5 % of the limits the inertia about the
    COG is named, each entry with its σ above 30 % of the largest principal moment; the
    unscaled condition number is given beside the scaled one."""
    arm = arms["ur5"]
    exact = identify(arm, _log(arm, motions["ur5"]))
    assert exact.weak == () and exact.condition_unscaled > exact.condition
    base = _log(arm, motions["ur5"])
    rng = np.random.default_rng(3)
    shaken = base.tau + rng.normal(size=base.tau.shape) * 0.05 * arm.effort_limit
    noisy = log_from_arrays(arm, base.t, base.q, shaken)
    found = identify(arm, noisy)
    names = [w.split(" (")[0] for w in found.weak]
    assert {"ixx", "iyy"} <= set(names), found.weak
    scale = np.abs(found.inertia[:3]).max()
    for name, s in zip(("ixx", "iyy", "izz", "ixy", "ixz", "iyz"), found.std["inertia"],
                       strict=True):  # fmt: skip
        assert (name in names) == (s > 0.3 * scale)
    assert any("identifies these poorly" in n for n in found.notes)


def test_excite_writes_the_same_motion_as_a_ur_program(tmp_path):
    """--urscript: a movej to the excitation's start, then a servoj per controller cycle
    (500 Hz by default, 125 Hz for a CB3) whose targets are the motion at those instants
    (to the 1e-9 rad written), then stopj; a six-joint arm only, a UR rate only."""
    import re

    from payload.cli import main as cli_main
    from payload.identification import excitation

    csv, script = tmp_path / "e.csv", tmp_path / "e.script"
    for rate in (500.0, 125.0):
        code = cli_main(["excite", "--robot", "ur5", "--duration", "2", "--out", str(csv),
                         "--urscript", str(script), "--ur-rate", f"{rate:g}"])  # fmt: skip
        assert code == 0
        text = script.read_text()
        lines = text.splitlines()
        assert lines[0] == "def excite():" and lines[-2:] == ["end", "excite()"]
        number = r"(-?\d+\.\d+)"
        vector = r"\[" + ", ".join([number] * 6) + r"\]"
        servos = [re.fullmatch(rf"  servoj\({vector}, t={1 / rate:g}, .*\)", line)
                  for line in lines if line.startswith("  servoj")]  # fmt: skip
        assert len(servos) == round(2 * rate) and all(servos)
        start = re.fullmatch(rf"  movej\({vector}, a=.*\)", lines[3])
        motion = excitation(Arm.from_example_robot_data("ur5"), 2.0)
        t = np.linspace(0.0, 2.0, round(2 * rate) + 1)
        q = motion.sample(t)[0]
        got = np.array([[float(x) for x in m.groups()] for m in servos])
        assert np.abs(got - q[1:]).max() <= 1e-9
        assert np.abs(np.array([float(x) for x in start.groups()]) - q[0]).max() <= 1e-9
        assert lines[-3] == "  stopj(2.0)"
    assert cli_main(["excite", "--duration", "2", "--out", str(csv), "--urscript",
                     str(script)]) == 2  # the paper's arm has two joints  # fmt: skip

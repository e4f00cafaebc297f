"""URDFs as they are found (issue 27): what cannot move is not checked, what is harmless loads
with a warning, what is wrong is refused with the way on; the URDFs of installed third-party
robot-description packages load."""

from __future__ import annotations

import glob
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from robot import Arm, ModelError, ModelWarning
from robot.parser_output import build_model_from_xml
from robot.urdf_edit import gripper_joints
from robot.validate import INERTIA_SLACK

DIAG = (0.02, 0.02, 0.01)  # kg m^2: a valid tensor


def inertial(mass, moments=DIAG, xyz="0 0 0.1"):
    ixx, iyy, izz = moments
    return (
        f'<inertial><origin xyz="{xyz}" rpy="0 0 0"/><mass value="{mass}"/>'
        f'<inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial>'
    )


def arm_urdf(base="", link1=None, link2=None, tip="", limits=(-3, 3)):
    """base_link (fixed to the world) -> joint1 -> link1 -> joint2 -> link2 -> fixed -> tip."""
    link1 = inertial(2.0) if link1 is None else link1
    link2 = inertial(1.0) if link2 is None else link2
    lower, upper = limits
    joint = (
        '<joint name="{n}" type="revolute"><parent link="{p}"/><child link="{c}"/>'
        '<origin xyz="{o}" rpy="0 0 0"/><axis xyz="0 1 0"/>'
        '<limit lower="{lo}" upper="{hi}" effort="50" velocity="3"/></joint>'
    )
    return (
        '<robot name="probe">'
        f'<link name="base_link">{base}</link>'
        + joint.format(n="joint1", p="base_link", c="link1", o="0 0 0.1", lo=lower, hi=upper)
        + f'<link name="link1">{link1}</link>'
        + joint.format(n="joint2", p="link1", c="link2", o="0 0 0.3", lo=-3, hi=3)
        + f'<link name="link2">{link2}</link>'
        '<joint name="tip_joint" type="fixed"><parent link="link2"/><child link="tip"/>'
        '<origin xyz="0 0 0.3" rpy="0 0 0"/></joint>'
        f'<link name="tip">{tip}</link>'
        "</robot>"
    )


def load(tmp_path, text, **options):
    path = tmp_path / "probe.urdf"
    path.write_text(text)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        arm = Arm.from_urdf(path, "tip", **options)
    said = [str(w.message) for w in caught if issubclass(w.category, ModelWarning)]
    assert said == list(arm.warnings)
    return arm


def test_a_massless_root_with_an_inertia_loads_silently(tmp_path):
    arm = load(tmp_path, arm_urdf(base=inertial(0.0)))
    assert arm.warnings == ()
    with pytest.raises(ModelError, match=r"'base_link' .* zero mass"):
        load(tmp_path, arm_urdf(base=inertial(0.0)), strict=True)


def test_the_root_and_what_is_fixed_to_it_are_not_checked(tmp_path):
    """A broken tensor on the root never enters the dynamics; a negative mass still is wrong."""
    arm = load(tmp_path, arm_urdf(base=inertial(1.0, (0.001, 0.001, 0.5))))
    assert arm.warnings == ()
    with pytest.raises(ModelError, match=r"'base_link' .* has mass -1.0 kg"):
        load(tmp_path, arm_urdf(base=inertial(-1.0)))


def test_a_massless_moving_link_loads_with_its_tensor_dropped(tmp_path):
    text = arm_urdf(tip=inertial(0.0, (0.3, 0.3, 0.3)))
    arm = load(tmp_path, text)
    assert len(arm.warnings) == 1
    assert "link 'tip'" in arm.warnings[0] and "the tensor is dropped" in arm.warnings[0]
    # the dynamics are those of the arm without the tip's tensor (dropped, not merged)
    bare = load(tmp_path, arm_urdf())
    q = np.array([0.4, -0.7])
    np.testing.assert_allclose(arm.mass_matrix(q), bare.mass_matrix(q), rtol=0, atol=1e-14)
    with pytest.raises(ModelError, match=r"'tip' .* zero mass"):
        load(tmp_path, text, strict=True)


@pytest.mark.parametrize("short", [0.007, 0.3])
def test_triangle_inequality_by_rounding_warns_beyond_it_refuses(tmp_path, short):
    """I1 + I2 = (1 - short) I3: 0.7 % (CAD rounding, like xArm6's link2) loads with a warning;
    30 % is refused naming --repair-inertia, and with it loads balanced."""
    i3 = 0.02
    moments = (0.3 * i3, (0.7 - short) * i3, i3)
    text = arm_urdf(link2=inertial(1.0, moments))
    if short < INERTIA_SLACK:
        arm = load(tmp_path, text)
        assert len(arm.warnings) == 1
        assert "link 'link2'" in arm.warnings[0] and "loaded as it is" in arm.warnings[0]
        assert f"{100 * short:.2g} % short" in arm.warnings[0]
        got = np.sort(np.linalg.eigvalsh(arm.model.inertias[2].inertia))
        np.testing.assert_allclose(got, np.sort(moments), rtol=1e-12)  # as it is
    else:
        with pytest.raises(ModelError, match=r"'link2' .* 30 % short .*--repair-inertia"):
            load(tmp_path, text)
    with pytest.raises(ModelError, match=r"'link2' .* triangle inequality"):
        load(tmp_path, text, strict=True)
    repaired = load(tmp_path, text, repair_inertia=True)
    assert "balanced" in repaired.warnings[0]
    eig = np.sort(np.linalg.eigvalsh(repaired.model.inertias[2].inertia))
    assert eig[0] + eig[1] >= eig[2] - 1e-15
    np.testing.assert_allclose(eig, np.full(3, np.mean(moments)), rtol=1e-12)  # MuJoCo's mean


def test_lower_above_upper_is_read_as_no_limit(tmp_path):
    """Bullet's URDFs write lower > upper for a joint without limits."""
    text = arm_urdf(limits=(1, -1))
    arm = load(tmp_path, text)
    assert "joint 'joint1'" in arm.warnings[0] and "no position limit" in arm.warnings[0]
    lower, upper = arm.position_limits
    assert lower[0] == -np.inf and upper[0] == np.inf and lower[1] == -3
    with pytest.raises(ModelError, match=r"'joint1' .* lower = 1.0 > upper"):
        load(tmp_path, text, strict=True)


def run_cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "payload", *args], capture_output=True, text=True, timeout=600
    )


@pytest.mark.slow
def test_cli_warnings_are_one_line_each_and_in_the_json(tmp_path):
    import json

    path = tmp_path / "probe.urdf"
    path.write_text(arm_urdf(tip=inertial(0.0, (0.3, 0.3, 0.3))))
    args = ["--urdf", str(path), "--q0", "0,0", "--qf", "0.2,0.2", "--duration", "1"]
    args += ["--method", "trajectory"]
    plain = run_cli(*args)
    assert plain.returncode == 0, plain.stderr
    lines = [line for line in plain.stderr.splitlines() if line.strip()]
    said = f"link 'tip' of {path} has zero mass and an inertia tensor: the tensor is dropped"
    assert lines == [f"max-payload: warning: {said}"]
    out = run_cli(*args, "--json")
    assert out.returncode == 0
    assert json.loads(out.stdout)["warnings"] == [said]
    strict = run_cli(*args, "--strict")
    assert strict.returncode == 2 and "zero mass" in strict.stderr
    assert len(strict.stderr.strip().splitlines()) == 1


# ---------------------------------------------------------------- third-party descriptions
def _descriptions():
    """Every URDF of the installed robot-description packages: example-robot-data's, and
    pybullet's data package when it is installed."""
    from example_robot_data import getModelPath

    found = []
    erd = Path(getModelPath("ur_description/urdf/ur5_robot.urdf"))
    found += [
        ("example-robot-data", p) for p in sorted(glob.glob(f"{erd}/**/*.urdf", recursive=True))
    ]
    try:
        import pybullet_data
    except ImportError:
        pass
    else:
        data = pybullet_data.getDataPath()
        found += [
            ("pybullet_data", p) for p in sorted(glob.glob(f"{data}/**/*.urdf", recursive=True))
        ]
    return found


def _pinocchio_loads(path: str) -> pin.Model | None:
    """Pinocchio's own model of the file, or None where Pinocchio refuses it."""
    try:
        text = Path(path).read_text(encoding="utf-8", errors="replace").lstrip()
        return build_model_from_xml(text, path)
    except Exception:
        return None


def _servable(model: pin.Model) -> bool:
    """Two or more joints, none a floating or planar joint (which Arm's nq == nv model of
    a fixed-base arm cannot serve)."""
    kinds = [model.joints[j].shortname() for j in range(1, model.njoints)]
    return len(kinds) >= 2 and not any(
        k in ("JointModelFreeFlyer", "JointModelPlanar") for k in kinds
    )


@pytest.mark.slow
def test_every_third_party_urdf_pinocchio_serves_loads():
    """Counted per package, as the README reports: with the defaults (fingers locked where a
    mimic joint asks for it, as the refusal says), then with repair_inertia=True, every URDF
    whose Pinocchio model a fixed-base arm can use loads."""
    counts, refused = {}, []
    for package, path in _descriptions():
        model = _pinocchio_loads(path)
        if model is None or not _servable(model):
            continue
        entry = counts.setdefault(package, [0, 0, 0])
        entry[0] += 1
        loaded = {}
        for repair in (False, True):
            try:
                _load_as_a_user_would(path, repair)
                loaded[repair] = True
            except ModelError as exc:
                loaded[repair] = False
                if repair:
                    refused.append(f"{os.path.basename(path)}: {exc}")
        entry[1] += loaded[False]
        entry[2] += loaded[True]
    print(
        {k: dict(zip(("servable", "default", "repair"), v, strict=True)) for k, v in counts.items()}
    )
    assert "example-robot-data" in counts
    assert refused == []
    for package, (servable, default, repair) in counts.items():
        assert repair == servable, package
        assert default >= 0.8 * servable, (package, default, servable)


def _load_as_a_user_would(path: str, repair: bool) -> Arm:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ModelWarning)
        try:
            return Arm.from_urdf(path, repair_inertia=repair)
        except ModelError as exc:
            if "mimic" not in str(exc) and "lock it" not in str(exc):
                raise  # the fingers of a gripper: lock them, as the refusal says
        text = Path(path).read_text(encoding="utf-8", errors="replace").lstrip()
        return Arm.from_urdf(path, repair_inertia=repair, lock=gripper_joints(text))

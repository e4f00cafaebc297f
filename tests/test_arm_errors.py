"""Bad input raises the package's own exceptions, with messages that name the value."""

import numpy as np
import pytest
from conftest import one_link_urdf

from robot import (
    Arm,
    DimensionError,
    FrameNotFound,
    InvalidPayload,
    ModelError,
    RobotError,
    RobotNotFound,
    URDFNotFound,
    URDFParseError,
    bundled_urdf_path,
)


def test_missing_file(tmp_path):
    path = tmp_path / "nope.urdf"
    with pytest.raises(URDFNotFound, match=r"^URDF file not found: .*nope\.urdf"):
        Arm.from_urdf(path)
    with pytest.raises(URDFNotFound, match=r"^MJCF file not found: .*nope\.xml"):
        Arm.from_mjcf(tmp_path / "nope.xml")
    with pytest.raises(URDFNotFound, match=r"^xacro file not found: .*nope\.urdf\.xacro"):
        Arm.from_urdf(tmp_path / "nope.urdf.xacro")


def test_not_xml(tmp_path):
    path = tmp_path / "bad.urdf"
    path.write_text("<robot name='x'><link name='a'></robot")
    with pytest.raises(URDFParseError, match=r"bad\.urdf.*not well-formed XML"):
        Arm.from_urdf(path)


def test_not_a_robot(tmp_path):
    path = tmp_path / "html.urdf"
    path.write_text("<html><body/></html>")
    with pytest.raises(URDFParseError, match=r"html\.urdf.*<html>"):
        Arm.from_urdf(path)


def test_urdf_pinocchio_rejects(tmp_path):
    path = tmp_path / "broken.urdf"
    path.write_text(
        "<robot name='r'><link name='a'/><joint name='j' type='revolute'>"
        "<parent link='a'/><child link='missing'/></joint></robot>"
    )
    with pytest.raises(URDFParseError, match=r"broken\.urdf"):
        Arm.from_urdf(path)


def test_missing_frame_lists_frames():
    with pytest.raises(FrameNotFound) as info:
        Arm.from_urdf(bundled_urdf_path(), payload_frame="tool0")
    msg = str(info.value)
    assert "'tool0'" in msg
    for name in ("payload", "link1", "link2", "joint2"):
        assert name in msg
    assert "payload" in info.value.available


def test_attach_to_missing_link_lists_links():
    with pytest.raises(FrameNotFound, match=r"no link 'link9'.*link1, link2"):
        Arm.from_urdf(bundled_urdf_path(), "load", attach_to="link9")


def test_unknown_example_robot():
    with pytest.raises(RobotNotFound, match=r"'ur55'.*ur5"):
        Arm.from_example_robot_data("ur55", "tool0")


@pytest.mark.parametrize(
    "call",
    [
        lambda a: a.mass_matrix([0.1, 0.2, 0.3]),
        lambda a: a.coriolis([0.1, 0.2], [1.0]),
        lambda a: a.inverse_dynamics([0.1, 0.2], [0, 0], [0, 0, 0]),
        lambda a: a.payload_position(np.zeros((2, 2))),
    ],
)
def test_wrong_length(paper_arm, call):
    with pytest.raises(DimensionError, match=r"expected \(2,\) \(n[qv] of two_link_payload: "
                       r"joint1, joint2\)"):  # fmt: skip
        call(paper_arm)


def test_an_integer_or_listed_state_is_taken_and_a_float_array_as_it_is(paper_arm):
    """The checks' shortest path (a float64 array of the right length, every simulation
    step) and the others give the same torque; a non-finite array is refused on both."""
    q = np.array([0.3, 0.4])
    expected = paper_arm.inverse_dynamics(q, np.zeros(2), np.zeros(2))
    assert np.array_equal(paper_arm.inverse_dynamics([0.3, 0.4], [0, 0], [0, 0]), expected)
    with pytest.raises(DimensionError, match="finite"):
        paper_arm.inverse_dynamics(np.array([0.3, np.inf]), np.zeros(2), np.zeros(2))


def test_non_finite_state(paper_arm):
    with pytest.raises(DimensionError, match="finite"):
        paper_arm.gravity_torque([np.nan, 0.0])


@pytest.mark.parametrize("bad", [-1.0, float("nan"), float("inf"), "heavy"])
def test_bad_payload(paper_arm, bad):
    with pytest.raises(InvalidPayload, match="payload must be a finite mass >= 0 kg") as info:
        paper_arm.inverse_dynamics([0, 0], [0, 0], [0, 0], payload=bad)
    assert repr(bad) in str(info.value)


def test_bad_effort_limit(tmp_path):
    with pytest.raises(ModelError, match=r"effort_limit must be in \(0, 1e\+06\] N m"):
        Arm.from_urdf(one_link_urdf(tmp_path), effort_limit=-3)
    with pytest.raises(DimensionError, match="effort_limit"):
        Arm.paper().with_effort_limit([1, 2, 3])


def test_no_motor_capacity_named():
    arm = Arm.from_example_robot_data("double_pendulum", "link2")
    with pytest.raises(ModelError, match=r"joint1, joint2.*effort_limit="):
        arm.require_effort_limit()


def test_payload_frame_on_the_world():
    with pytest.raises(ModelError, match="fixed to the world"):
        Arm.from_urdf(bundled_urdf_path(), payload_frame="base_link")


def test_bad_gravity():
    with pytest.raises(ModelError, match="gravity"):
        Arm.paper(gravity=float("nan"))


def test_errors_share_a_base():
    for cls in (URDFNotFound, URDFParseError, FrameNotFound, DimensionError, InvalidPayload):
        assert issubclass(cls, RobotError)


def _raise(error: Exception) -> None:
    raise error


def test_errors_cross_a_process_boundary_whole():
    """Every error class of the three packages with arguments of its own survives pickling
    as itself, its message and attributes unchanged (a map's worker process, or a Dask
    worker, sends its error to the client; re-calling such a class with its message alone
    raised a TypeError there, or doubled the message)."""
    import pickle
    from concurrent.futures import ProcessPoolExecutor

    from adaptive.exceptions import GainError
    from payload.exceptions import InfeasibleAtZero, ScenarioNotFound
    from robot.mjcf import MJCFError

    errors = [
        URDFNotFound("/a/arm.xml", "MJCF"), URDFParseError("/a/arm.urdf", "no <robot>"),
        FrameNotFound("tool", ["base", "flange"], "link"), RobotNotFound("ur6", ["ur5"]),
        InvalidPayload(-1.0), MJCFError("/a/arm.xml", "no body"),
        ScenarioNotFound("fig9", ["fig4", "fig5"]), GainError("kp", [-1.0], "must be > 0"),
        InfeasibleAtZero("infeasible at 0 kg", None, None), ModelError("plain"),
    ]  # fmt: skip
    for error in errors:
        back = pickle.loads(pickle.dumps(error))
        assert type(back) is type(error)
        assert (str(back), back.args, back.__dict__) == (str(error), error.args, error.__dict__)
    with ProcessPoolExecutor(1) as pool:
        future = pool.submit(_raise, FrameNotFound("tool", ["base", "flange"]))
        with pytest.raises(FrameNotFound, match=r"^no frame 'tool' in the model; frames: base, f"):
            future.result(timeout=60)

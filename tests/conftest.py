import fcntl
import pickle
import signal
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

from robot import Arm


def interruptible() -> None:
    """``preexec_fn`` of a child the test sends SIGINT: restore SIGINT's default before exec,
    since a suite run in a background job inherits it ignored (and Python keeps it so)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


RTOL = 1e-10
"""Agreement required between Pinocchio and a closed form: relative, norm-wise."""


def assert_rel(actual, expected, rtol=RTOL, scale=None):
    """‖actual - expected‖ <= rtol (‖expected‖ or ``scale``), with the numbers in the message."""
    actual, expected = np.asarray(actual, float), np.asarray(expected, float)
    ref = np.linalg.norm(expected) if scale is None else scale
    err = np.linalg.norm(actual - expected)
    assert err <= rtol * max(ref, 1e-300), (
        f"error {err:.3e} > {rtol:g} x {ref:.3e}\n{actual}\n{expected}"
    )


def one_link_urdf(tmp_path, length=0.5, mass=2.0, inertia=0.05, effort=10.0) -> Path:
    """A single link about -y (q from the horizontal, positive up), payload at the tip."""
    text = f"""<?xml version="1.0"?>
<robot name="one_link">
  <link name="base"/>
  <joint name="j" type="revolute">
    <parent link="base"/><child link="link"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-10" upper="10" effort="{effort}" velocity="10"/>
  </joint>
  <link name="link">
    <inertial><origin xyz="{length / 2} 0 0"/><mass value="{mass}"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="{inertia}" iyz="0" izz="{inertia}"/></inertial>
  </link>
  <joint name="tip_joint" type="fixed"><parent link="link"/><child link="payload"/>
    <origin xyz="{length} 0 0"/></joint>
  <link name="payload"/>
</robot>
"""
    path = tmp_path / "one_link.urdf"
    path.write_text(text)
    return path


@pytest.fixture(scope="session")
def paper_arm() -> Arm:
    return Arm.paper()


@pytest.fixture(scope="session")
def paper_arm_gravity() -> Arm:
    return Arm.paper(gravity=9.81)


@pytest.fixture
def rng():
    return np.random.default_rng(20261212)


def pytest_collection_modifyitems(config, items):
    """The longest tests first (the notebooks, then the ``slow`` tier), each group in its
    collected order: on pytest-xdist's two workers a minute-long test started last would
    run alone at the end while the other core idles. Which tests run is unchanged."""

    def rank(item) -> int:
        if item.nodeid.startswith("tests/test_notebooks.py::test_notebook_runs"):
            return 0
        return 1 if item.get_closest_marker("slow") else 2

    items[:] = sorted(items, key=rank)  # stable: the collected order within a group


@pytest.fixture(scope="session")
def scenario_optimum(tmp_path_factory, worker_id):
    """``optimum(name)``: the scenario's :func:`~payload.optimal_capacity` at its defaults,
    solved once per test run (each takes 3-20 s) and shared by pytest-xdist's workers
    through a pickle in the run's own temporary root, under a lock."""
    from payload import get_scenario, optimal_capacity

    solved: dict = {}

    def solve(name: str):
        sc = get_scenario(name)
        return optimal_capacity(sc.arm(), sc.task(), progress=False)

    def optimum(name: str):
        if name in solved:
            return solved[name]
        if worker_id == "master":  # one process: nothing to share
            solved[name] = solve(name)
            return solved[name]
        root = tmp_path_factory.getbasetemp().parent  # this run's, shared by its workers
        path = root / f"optimum-{name}.pickle"
        with open(root / f"optimum-{name}.lock", "w") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            if path.exists():
                solved[name] = pickle.loads(path.read_bytes())
            else:
                solved[name] = solve(name)
                part = path.with_suffix(".part")
                part.write_bytes(pickle.dumps(solved[name]))
                part.replace(path)
        return solved[name]

    return optimum

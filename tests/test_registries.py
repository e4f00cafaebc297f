"""The registries are real: a law registered here, in the test file only, runs through the
CLI and the API like the package's own, and its capacity agrees with the same law written
as a built-in one and run on the other engine."""

import dataclasses
import json

import numpy as np
import pytest

from adaptive import PDGravity, native
from adaptive.laws import BoundLaw, ControlLaw
from adaptive.registry import LAWS, LawKind, kind_of, law_kind, register
from payload.cli import main
from payload.config.setup import from_options
from payload.exceptions import PayloadError
from payload.maps import MAP_KINDS, MapKind
from payload.maps import register as register_map_kind
from payload.maps.kinds.common import base, definition
from payload.methods.registry import run


class _BoundToy(BoundLaw):
    """τ = Kp (q_d - q) + Kv (q̇_d - q̇) + G0(q_d): the empty arm's gravity along q_d."""

    z0 = np.zeros(0)

    def __init__(self, law, arm, reference):
        self.kp, self.kv, self.arm, self.reference = law.kp, law.kv, arm, reference

    def torque(self, t, q, v, z):
        qd, vd, _ = self.reference.at(t)
        return self.kp * (qd - q) + self.kv * (vd - v) + self.arm.gravity_terms(qd)[1]


class ToyPD(ControlLaw):
    """A law of one's own: no compiled form, so the Python loop runs it."""

    def __init__(self, kp, kv):
        self.kp, self.kv = np.asarray(kp, dtype=float), np.asarray(kv, dtype=float)

    def bind(self, arm, reference):
        return _BoundToy(self, arm, reference)


def _toy_rule(bandwidth, given, bounds, estimate):
    """Critically damped PD at three times the bandwidth rule's ω on the gains' inertia D
    (stiff enough to end a quintic within the tolerance without its feedforward)."""
    d, w = bandwidth.inertia, 3.0 * bandwidth.omega
    return ToyPD(given.get("kp", d * w**2), given.get("kv", 2.0 * d * w))


@pytest.fixture
def toy():
    kind = register(LawKind("toy_pd", "a test's PD along the quintic", ToyPD,
                            gains=("kp", "kv"), rule=_toy_rule, estimates=("mass",)))  # fmt: skip
    yield kind
    del LAWS["toy_pd"]


ARGS = ["--scenario", "fig5", "--method", "bisection", "--resolution", "0.05"]


def test_a_registered_law_is_a_cli_choice_and_runs_in_the_python_loop(toy, capsys):
    assert main(["--help"]) == 0
    help_text = " ".join(capsys.readouterr().out.split())
    assert "toy-pd: a test's PD along the quintic" in help_text
    assert main([*ARGS, "--law", "toy-pd", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["controller"]["law"] == "toy_pd"
    assert data["controller"]["reference"] == "quintic"  # what the entry follows
    assert data["engine"] == "python"  # no compiled form
    assert data["result"]["status"] == "found"
    # the CLI's number is the API's
    api = run(from_options("fig5", law="toy-pd", resolution=0.05), "bisection")
    assert data["result"]["capacity"] == api.capacity
    # the gains it does not take are refused by name, as for the package's laws
    assert main([*ARGS, "--law", "toy-pd", "--gamma", "2"]) == 2
    assert "the law toy-pd takes no gamma (--gamma); its gains are --kp, --kv" in (
        capsys.readouterr().err
    )
    assert main([*ARGS, "--law", "toy-pd", "--estimate", "moments"]) == 2
    assert "the laws that take it: adaptive-pd, dcal, slotine-li" in capsys.readouterr().err


def test_a_registered_law_agrees_with_the_same_law_built_in_on_the_other_engine(toy):
    setup = from_options("fig5", law="toy-pd", resolution=0.05)
    law = setup.controller
    assert isinstance(law, ToyPD) and kind_of(law) is toy
    assert setup.engine == "python"  # no compiled form
    mine = run(setup, "bisection")
    # the same law is PD with the empty arm's gravity at q_d: PDGravity with guess 0, compiled
    twin = dataclasses.replace(setup, controller=PDGravity(np.diag(law.kp), np.diag(law.kv), 0.0))
    assert twin.engine == ("compiled" if native.available() else "python")
    theirs = run(twin, "bisection")
    assert mine.status == theirs.status == "found"
    assert abs(mine.capacity - theirs.capacity) <= 0.05  # the search's resolution


def test_the_registry_names_the_laws_there_are():
    assert list(LAWS)[:3] == ["adaptive_pd", "dcal", "slotine_li"]
    assert law_kind("slotine-li") is LAWS["slotine_li"]
    with pytest.raises(Exception, match="must be one of adaptive-pd, dcal, slotine-li"):
        law_kind("computed-torque")
    with pytest.raises(PayloadError, match="law must be one of adaptive-pd, dcal, slotine-li"):
        from_options("fig5", law="computed-torque")
    # the compiled loop runs the package's laws, and says which
    if native.available():
        assert set(native._native.LAWS) == {"gravity", "dcal", "slotine_li"}


# ---------------------------------------------------------------------- a map kind
def _define_there_and_back(methods=("trajectory",), legs="both", **arguments):
    """A map of the base move and its return (``legs``: both, or back alone)."""
    args, setup, text = base(arguments)
    grid = {"q0": setup.task.q0.tolist(), "qf": setup.task.qf.tolist(), "legs": legs}
    return definition("there_and_back", args, methods, grid, setup, text)


def _legs(grid):
    there = {"q0": grid["q0"], "qf": grid["qf"]}
    back = {"q0": grid["qf"], "qf": grid["q0"]}
    return [there, back] if grid["legs"] == "both" else [back]


@pytest.fixture
def there_and_back():
    kind = register_map_kind(MapKind(
        "there_and_back", "the base move and its return", _define_there_and_back, _legs,
        lambda grid: 2 if grid["legs"] == "both" else 1, default_methods=("trajectory",),
        options=(("--legs", {"choices": ["both", "back"], "default": "both",
                             "help": "both legs, or the return alone"}),),
    ))  # fmt: skip
    yield kind
    del MAP_KINDS["there_and_back"]


UR5 = ["--robot", "ur5", "--q0=0,-1.57,1.57,0,0,0", "--qf=0.5,-1.2,1.2,0,0,0", "--duration", "2"]


def _capacity(capsys, *args):
    assert main([*args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)["result"]["capacity"]


def test_a_registered_map_kind_runs_through_the_cli(there_and_back, capsys):
    assert main(["map", "--help"]) == 0
    assert "there_and_back: the base move and its return" in " ".join(
        capsys.readouterr().out.split()
    )
    assert main(["map", "there_and_back", *UR5, "--workers", "0", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["status"] == "complete" and data["kind"] == "there_and_back"
    records = sorted(data["records"], key=lambda r: r["cell"])
    assert [r["status"] for r in records] == ["found", "found"]
    # each cell is the single run of its move, to the bit
    there = _capacity(capsys, *UR5, "--method", "trajectory")
    back = _capacity(capsys, "--robot", "ur5", "--q0=0.5,-1.2,1.2,0,0,0",
                     "--qf=0,-1.57,1.57,0,0,0", "--duration", "2",
                     "--method", "trajectory")  # fmt: skip
    assert [r["capacity"] for r in records] == [there, back]
    # the two legs are the move and its return (without friction the quintic's torques are
    # those of its time reversal: the same capacity, as the closed form says)
    assert records[0]["q0"] == records[1]["qf"] == [0.0, -1.57, 1.57, 0.0, 0.0, 0.0]
    assert records[1]["q0"] == records[0]["qf"] == [0.5, -1.2, 1.2, 0.0, 0.0, 0.0]
    # its own option, and refused on another kind by name
    assert main(["map", "there_and_back", *UR5, "--workers", "0", "--legs", "back", "--json"]) == 0
    (only,) = json.loads(capsys.readouterr().out)["records"]
    assert only["capacity"] == back
    assert main(["map", "duration", *UR5, "--workers", "0", "--legs", "back"]) == 2
    assert "--legs is an option of there_and_back maps, not of duration" in (
        capsys.readouterr().err
    )

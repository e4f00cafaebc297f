"""The redesign's contracts: the specs, the options table that fills them, each method's
options class, the engine interface, and the README's example."""

from __future__ import annotations

import re
import tomllib
from dataclasses import fields
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from adaptive import AdaptivePD, EngineChoice, PythonEngine, resolve, simulate
from adaptive import native as native_module
from payload import get_scenario
from payload.cli.common import setup_arguments
from payload.config.options import ClosedLoopOptions, MethodOptions, OptimalOptions
from payload.config.setup import build, from_options
from payload.config.specs import (
    FIELDS,
    SPECS,
    ArmSpec,
    GainSpec,
    SearchSpec,
    TaskSpec,
    split_options,
)
from payload.exceptions import PayloadError
from payload.methods.registry import METHODS, capacity, run
from robot import Arm

README = Path(__file__).resolve().parents[1] / "README.md"


def test_every_option_of_the_table_names_an_existing_spec_field():
    text = resources.files("payload.cli").joinpath("cli_options.toml").read_text("utf-8")
    entries = tomllib.loads(text)["option"]
    named = [e["spec"] for e in entries if "spec" in e]
    assert len(named) >= 30
    for key in named:
        group, _, name = key.partition(".")
        assert group in SPECS, key
        assert name in {f.name for f in fields(SPECS[group])}, key
    # every spec field is reachable from the command line
    assert {k.partition(".")[2] for k in named} == set(FIELDS)


def test_the_cli_fills_the_specs_generically():
    from payload.cli.args import build_parser

    argv = [
        "--robot",
        "ur5",
        "--q0=-1,0,0,0,0,0",
        "--qf",
        "0.5",
        "--duration",
        "2",
        "--ignore-limits",
        "--gains",
        "stiff",
        "--motor-drive",
        "line",
        "--kp",
        "300",
    ]
    args = build_parser().parse_args(argv)
    flat = setup_arguments(args)
    assert flat["robot"] == "ur5" and flat["q0"] == [-1, 0, 0, 0, 0, 0] and flat["qf"] == [0.5]
    assert flat["limits"] is False and flat["gain_rule"] == "stiff"
    assert flat["motor_drive"] == "line" and flat["kp"] == [300.0]
    specs = split_options(flat)
    assert specs["task"] == TaskSpec(q0=[-1, 0, 0, 0, 0, 0], qf=[0.5], duration=2.0, limits=False)
    assert specs["gains"].gain_rule == "stiff" and specs["gains"].kp == [300.0]
    assert specs["motor"].motor_drive == "line"


def test_build_and_from_options_give_the_same_setup():
    task = {"q0": [0.0] * 6, "qf": [0.3, -0.3, 0.3, 0, 0, 0], "duration": 2.0}
    a = build(arm=ArmSpec(robot="ur5"), task=TaskSpec(**task), search=SearchSpec(upper=5.0))
    b = from_options(robot="ur5", upper=5.0, **task)
    assert a.to_dict() == b.to_dict()
    assert run(a, "trajectory").capacity == run(b, "trajectory").capacity


def test_a_scenario_with_specs_reproduces_the_paper_figure():
    setup = build(get_scenario("fig5"), gains=GainSpec(), search=SearchSpec())
    assert run(setup, "bisection").capacity == pytest.approx(12.11, abs=0.005)


@pytest.mark.parametrize(
    "call, words",
    [
        (lambda: SearchSpec(solver="cplex"), "solver must be one of ipopt, slsqp"),
        (lambda: GainSpec(gain_rule="soft"), "gain_rule must be one of velocity_limited, stiff"),
        (lambda: split_options({"kpp": 1}), "no option 'kpp'"),
        (lambda: build(task={"q0": [0]}), "task must be a payload.config.specs.TaskSpec"),
        (lambda: ArmSpec(unlock=["x"]), "unlock frees the automatic locks"),
    ],
)
def test_bad_specs_are_the_packages_error(call, words):
    with pytest.raises(PayloadError, match=re.escape(words)):
        call()


def test_each_method_checks_its_own_options():
    sc = get_scenario("fig5")
    arm, task = sc.arm(), sc.task()
    for name, entry in METHODS.items():
        assert issubclass(entry.options, MethodOptions), name
    with pytest.raises(PayloadError, match="no option 'knotz'"):
        capacity(arm, task, "optimal", knotz=10)
    # the closed loop's own option is left out for a method that does not take it
    answer = capacity(arm, task, "trajectory", controller=sc.controller(), upper=60)
    assert answer.capacity == pytest.approx(24.80, abs=0.005)
    with pytest.raises(PayloadError, match="knots must be"):
        OptimalOptions(knots=2)
    with pytest.raises(PayloadError, match="engine must be one of auto, compiled, python"):
        ClosedLoopOptions(engine="gpu")


def test_every_method_solves_one_problem():
    """A method is ``(problem, options)``: the problem says what is asked (the arm, the task,
    the motors, the closed loop's law), the options how it is answered. ``solve`` of a
    setup's problem is ``run`` of the setup; ``capacity(arm, task, ...)`` takes the
    problem's fields from its keywords; a bad field is named; no options class holds one."""
    from payload import CapacityProblem, solve
    from payload.problem.capacity_problem import FIELDS as PROBLEM_FIELDS
    from robot import MotorLimits

    sc = get_scenario("fig5")
    setup = from_options(sc, upper=60.0)
    for method in ("trajectory", "static", "bisection"):
        by_run = run(setup, method)
        by_solve = solve(setup.problem, method, upper=60.0)
        assert by_solve.capacity == by_run.capacity and by_solve.status == by_run.status
    arm, task = sc.arm(), sc.task()
    weak = MotorLimits.constant(0.9 * arm.effort_limit)
    direct = capacity(arm, task, "trajectory", motor=weak)
    assert direct.capacity == solve(CapacityProblem(arm, task, weak), "trajectory").capacity
    assert direct.capacity < capacity(arm, task, "trajectory").capacity  # the motor was used
    for name, entry in METHODS.items():
        assert not {f.name for f in fields(entry.options)} & set(PROBLEM_FIELDS), name
    bad = [
        (dict(motor="strong"), "motor must be a robot.MotorLimits for 2 joints"),
        (dict(motor=MotorLimits.constant([1.0, 2.0, 3.0])), "for 2 joints"),
        (dict(controller=3), "controller must be an adaptive.ControlLaw, got int"),
        (dict(reference="spline"), "reference"),
        (dict(sampling=500), "sampling must be an adaptive.Sampling, got int"),
    ]
    for change, words in bad:
        with pytest.raises(PayloadError, match=re.escape(words)):
            CapacityProblem(arm, task, **change)
    with pytest.raises(PayloadError, match="task has 1 joint positions"):
        CapacityProblem(arm, type(task)([0.0], [1.0], 1.0))
    with pytest.raises(PayloadError, match=r"problem must be a payload\.CapacityProblem"):
        solve(setup, "trajectory")


def test_the_search_spec_is_the_methods_options_field_for_field():
    """One source of fields: the spec a user fills (``SearchSpec``) has exactly the methods'
    options (every options class's fields but ``progress``), each of the options' type, and
    a setup hands each method its own (a bad value refused once, by the options)."""
    import typing

    from payload.config import options as options_module

    theirs = {}
    for entry in METHODS.values():
        theirs |= typing.get_type_hints(entry.options, vars(options_module))
    theirs.pop("progress")
    mine = typing.get_type_hints(SearchSpec, vars(options_module))
    assert set(mine) == set(theirs)
    for name, kind in theirs.items():
        assert mine[name] in (kind, kind | None), name
    setup = from_options(get_scenario("fig5"), knots=30, optimal_gap=0.01, upper=40.0)
    got = setup.options_for(OptimalOptions)
    assert (got.knots, got.optimal_gap, got.upper) == (30, 0.01, 40.0)
    with pytest.raises(PayloadError, match="knots must be"):
        from_options(get_scenario("fig5"), knots=2)
    with pytest.raises(PayloadError, match="saturate must be True or False"):
        from_options(get_scenario("fig5"), saturate="yes")


def test_progress_is_a_callback():
    steps = []
    sc = get_scenario("fig5")
    answer = capacity(
        sc.arm(),
        sc.task(),
        "bisection",
        controller=sc.controller(),
        upper=60,
        progress=steps.append,
    )
    assert answer.capacity == pytest.approx(12.11, abs=0.005)
    moving = [s for s in steps if not s.finished]
    assert len(moving) == answer.evaluations and moving[-1].done == answer.evaluations
    assert steps[-1].finished and all(s.label == "max payload (bisection)" for s in steps)


def test_the_engines_behind_one_interface_give_one_motion():
    arm = Arm.paper(gravity=9.81)
    law = AdaptivePD([250.0, 90.0], [80.0, 16.0], 20.0, 2.0)
    q0 = np.array([0.2674, 1.4328])

    def run(engine: str):
        return simulate(arm, law, q0, q0 + np.array([1.0, 0.0]), 1.5, payload=2.0,
                        engine=engine, method="rk4", substeps=2)  # fmt: skip

    engine, why = resolve(arm, "python")
    assert isinstance(engine, PythonEngine) and why == ""
    python = run("python")
    assert python.engine == "python"
    if not native_module.available():
        pytest.skip(native_module.BUILD_ERROR)
    assert resolve(arm, EngineChoice.AUTO)[0].name == "compiled"
    compiled = run("compiled")
    assert compiled.engine == "compiled"
    np.testing.assert_allclose(compiled.q, python.q, rtol=0, atol=1e-10)
    np.testing.assert_allclose(compiled.theta_hat, python.theta_hat, rtol=0, atol=1e-10)


def test_an_unknown_integrator_keyword_is_named():
    from adaptive import SimulationError

    arm = Arm.paper()
    law = AdaptivePD([250.0, 90.0], [80.0, 16.0], 20.0, 2.0)
    with pytest.raises(SimulationError, match="unexpected keyword argument 'rtoll'"):
        simulate(arm, law, [0.3, 1.4], [0.5, 1.4], 0.1, rtoll=1e-6)


def test_the_readme_example_runs(capsys):
    text = README.read_text(encoding="utf-8")
    block = re.search(r"## A short example\n\n```python\n(.*?)```", text, re.S).group(1)
    exec(compile(block, str(README), "exec"), {})
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("max payload 12.1")  # the paper's Fig. 5 task
    assert float(out[1]) == pytest.approx(24.80, abs=0.005)
    assert abs(float(out[-1]) - 3.0) < 0.05  # the online estimate of the 3 kg payload


def test_the_readme_is_the_users_document():
    lines = README.read_text(encoding="utf-8").splitlines()
    assert len(lines) <= 300
    assert lines[3].startswith("pip install . && max-payload")
    assert lines[4].startswith('pip install ".[test]" && python -m pytest')
    for link in re.findall(r"\(docs/([a-z-]+\.md)\)", "\n".join(lines)):
        assert (README.parent / "docs" / link).is_file(), link


# ---------------------------------------------------------------------- the code's shape
PACKAGES = ("robot", "adaptive", "payload")
ROOT = README.parent
MAX_LINES = 80
MAX_PARAMETERS = 12


def _functions():
    import ast

    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            tree = ast.parse(path.read_text(encoding="utf-8"))
            for node in ast.walk(tree):
                if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                    yield path.relative_to(ROOT), node


def test_no_function_is_longer_than_80_lines_or_takes_more_than_12_parameters():
    """Named parameters (``self``, ``*args`` and ``**kwargs`` aside): a wider function is a
    settings object or a problem waiting to be named."""
    long, wide = [], []
    for path, node in _functions():
        lines = node.end_lineno - node.lineno + 1
        a = node.args
        named = [*a.posonlyargs, *a.args, *a.kwonlyargs]
        if named and named[0].arg in ("self", "cls"):
            named = named[1:]
        if lines > MAX_LINES:
            long.append(f"{path}:{node.name} ({lines} lines)")
        if len(named) > MAX_PARAMETERS:
            wide.append(f"{path}:{node.name} ({len(named)} parameters)")
    assert not long, long
    assert not wide, wide


def _imports():
    """Each module of the packages and the package modules it imports (at its top or in a
    function: a lazy import still ties the two)."""
    import ast

    modules = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            is_package = parts[-1] == "__init__"
            if is_package:
                parts = parts[:-1]
            modules[".".join(parts)] = (path, is_package)
    graph = {}
    for name, (path, is_package) in modules.items():
        here = name.split(".") if is_package else name.split(".")[:-1]
        found = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = here[: len(here) - node.level + 1]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                names = [f"{target}.{a.name}" for a in node.names]
                hits = [n for n in names if n in modules] or ([target] if target in modules else [])
                found.update(hits)
            elif isinstance(node, ast.Import):
                found.update(a.name for a in node.names if a.name in modules)
        found.discard(name)
        # a module's import of its own package's __init__ (the package itself) is not a tie
        graph[name] = {m for m in found if not name.startswith(m + ".")}
    return graph


def test_no_module_imports_one_that_imports_it_back():
    """No circle among the packages' modules (farm-studio's check, here as a test): the layers
    robot -> adaptive -> payload import downwards only, and within a layer no two modules
    lean on each other."""
    graph = _imports()
    layer = {"robot": 0, "adaptive": 1, "payload": 2}
    upward = [(a, b) for a, bs in graph.items() for b in bs
              if layer[b.split(".")[0]] > layer[a.split(".")[0]]]  # fmt: skip
    assert not upward, upward
    # Tarjan's strongly connected components: any of two or more modules is a circle
    index, low, stack, on, circles = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                circles.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    assert not circles, circles


def test_the_payload_root_holds_only_what_every_part_shares():
    """The root of ``payload`` was 20 loose modules whose names competed; it is sorted into
    folders (config, problem, loads, cycles, report beside methods, maps, identification and
    cli), and holds only what every part shares."""
    root = sorted(p.name for p in (ROOT / "payload").glob("*.py"))
    assert root == ["__init__.py", "__main__.py", "_moved.py", "blas.py", "exceptions.py",
                    "progress.py", "version.py"]  # fmt: skip
    names = [p.stem for p in (ROOT / "payload").rglob("*.py") if p.stem != "__init__"]
    folders = {p.name for p in (ROOT / "payload").iterdir() if (p / "__init__.py").is_file()}
    assert not folders & set(names), "a module named as a folder"


def test_the_old_module_names_still_import_with_a_warning():
    """Each module that moved is importable by its old name, as the same module, with a
    DeprecationWarning naming the new one; the new name imports without one."""
    import importlib
    import sys
    import warnings

    from payload._moved import MOVED

    for old, new in MOVED.items():
        sys.modules.pop(old, None)
        with pytest.warns(DeprecationWarning, match=f"{old} is now {new}"):
            module = importlib.import_module(old)
        assert module is importlib.import_module(new)
        assert (ROOT / (new.replace(".", "/") + ".py")).is_file()
        assert not (ROOT / (old.replace(".", "/") + ".py")).exists()
    sys.modules.pop("payload.setup", None)
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)
        from payload.config.setup import build  # noqa: F401


def test_each_scenario_is_made_afresh(tmp_path):
    """The bundled file is parsed once per process, the scenarios made from it each time: one
    caller's change to a scenario's arrays is not the next caller's; a file of one's own is
    read each time it is asked for."""
    from payload import load_scenarios

    first = get_scenario("fig5")
    kept = first.q0.copy()
    first.q0[0] += 1.0
    np.testing.assert_array_equal(get_scenario("fig5").q0, kept)
    own = tmp_path / "mine.toml"
    from payload.config import scenarios

    text = Path(scenarios.__file__).with_name("scenarios.toml").read_text(encoding="utf-8")
    own.write_text(text)
    assert sorted(load_scenarios(own)) == sorted(load_scenarios())
    own.write_text(text.replace("[scenario.fig5]", "[scenario.fig5b]"))
    assert "fig5b" in load_scenarios(own) and "fig5" not in load_scenarios(own)

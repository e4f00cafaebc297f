"""Benchmark: the install's compile (CPU, memory, wall) and the compiled loop's speed, of two
commits in one run.

Each commit's tree (``git archive``) is built into a wheel by ``pip wheel --no-deps
--no-build-isolation`` (the compile alone: the build requirements come from this
environment, as in a development install), the builds of the two commits alternating.
Measured per build: the CPU time of pip and every process it waited for (user + system),
the largest single process's peak memory (``ru_maxrss``, the compiler's), the peak of the
memory of all the build's processes at once (their RSS summed, sampled every 20 ms from
``/proc``), and the wall time. Then each wheel's ``adaptive._native`` runs the same closed
loops, in processes that alternate between the two modules, and the medians are compared.

    python benchmarks/install.py [--base COMMIT] [--new COMMIT] [--repeats 2] [--rounds 3]

Defaults: ``--base`` the last commit before the loop's own joint collection, ``--new``
HEAD. Needs the build requirements installed (``pip install scikit-build-core nanobind
cmake ninja``; ``pin`` and ``cmeel-eigen`` come with the package).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BASE = "abd6ce9"  # the default joint collection, nanobind's files apart

SPEED = r"""
import importlib.util, json, statistics, sys, time
spec = importlib.util.spec_from_file_location("adaptive._native", sys.argv[1])
module = importlib.util.module_from_spec(spec)
spec.loader.exec_module(module)
sys.modules["adaptive._native"] = module
import numpy as np
from adaptive import native, quintic, simulate
from payload import setup
assert native._native is module
UR5 = dict(robot="ur5", q0=[0.0, -1.2, 1.5, -1.9, -1.57, 0.0],
           qf=[2.0, -0.6, 0.6, -1.2, -0.8, 1.0], duration=1.5)
cases = {}
s = setup.from_options("fig5")
cases["paper's arm, Fig. 5, 3 kg"] = lambda: simulate(
    s.arm, s.controller, s.task.q0, s.task.qf, s.task.horizon, 3.0, motor=s.motor)
for law in ("adaptive_pd", "dcal", "slotine_li"):
    u = setup.from_options(law=law, **UR5)
    ref = u.task.qf if law == "adaptive_pd" else quintic(u.task.q0, u.task.qf, u.task.duration)
    cases[f"UR5 {law}, 2 kg"] = lambda u=u, ref=ref: simulate(
        u.arm, u.controller, u.task.q0, ref, u.task.horizon, 2.0, motor=u.motor)
twin = native.native_arm(setup.from_options(**UR5).arm)
q, v, tau = np.random.default_rng(0).normal(size=(3, 6))
cases["UR5 one ABA (C++ timer, per 1000)"] = lambda: module.bench.aba_seconds(
    twin, q, v, tau, 1000)
out = {}
for name, run in cases.items():
    run()
    times = []
    for _ in range(int(sys.argv[2])):
        t0 = time.perf_counter()
        run()
        times.append(time.perf_counter() - t0)
    out[name] = statistics.median(times)
print(json.dumps(out))
"""


def tree_rss(root: int) -> int:
    """The resident memory (bytes) of ``root`` and all its descendants now."""
    children: dict[int, list[int]] = {}
    rss: dict[int, int] = {}
    page = os.sysconf("SC_PAGE_SIZE")
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        pid, ppid = int(entry), int(fields[1])
        children.setdefault(ppid, []).append(pid)
        rss[pid] = int(fields[21]) * page
    total, stack = 0, [root]
    while stack:
        pid = stack.pop()
        total += rss.get(pid, 0)
        stack.extend(children.get(pid, []))
    return total


def build(source: Path, out: Path) -> dict[str, float]:
    """Build the wheel of ``source`` into ``out``; its CPU, memory and wall time."""
    command = [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
               "-w", str(out), str(source)]  # fmt: skip
    t0 = time.perf_counter()
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    peak, done = [0], threading.Event()

    def sample() -> None:
        while not done.is_set():
            peak[0] = max(peak[0], tree_rss(process.pid))
            time.sleep(0.02)

    sampler = threading.Thread(target=sample, daemon=True)
    sampler.start()
    _, status, usage = os.wait4(process.pid, 0)
    wall = time.perf_counter() - t0
    done.set()
    sampler.join()
    errors = process.stderr.read().decode(errors="replace") if process.stderr else ""
    if status != 0:
        raise SystemExit(f"the build of {source} failed:\n{errors[-2000:]}")
    return {
        "cpu": usage.ru_utime + usage.ru_stime,
        "largest": usage.ru_maxrss / 1024**2,  # KiB -> GiB
        "all": peak[0] / 1024**3,
        "wall": wall,
    }


def checkout(commit: str, where: Path) -> Path:
    where.mkdir(parents=True)
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", commit], check=True,
                             capture_output=True).stdout  # fmt: skip
    subprocess.run(["tar", "-x", "-C", str(where)], input=archive, check=True)
    return where


def native_module(wheel_dir: Path, into: Path) -> Path:
    (wheel,) = wheel_dir.glob("*.whl")
    with zipfile.ZipFile(wheel) as archive:
        (name,) = [n for n in archive.namelist() if Path(n).name.startswith("_native")]
        into.mkdir(parents=True, exist_ok=True)
        target = into / Path(name).name
        target.write_bytes(archive.read(name))
    return target


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--base", default=BASE)
    parser.add_argument("--new", default="HEAD")
    parser.add_argument("--repeats", type=int, default=2, help="builds of each commit")
    parser.add_argument("--rounds", type=int, default=3, help="speed runs of each module")
    parser.add_argument("--runs", type=int, default=15, help="simulations per speed run")
    args = parser.parse_args()
    commits = {"base": args.base, "new": args.new}
    with tempfile.TemporaryDirectory() as tmp:
        tmp_path = Path(tmp)
        sources = {k: checkout(c, tmp_path / k / "src") for k, c in commits.items()}
        builds: dict[str, list[dict[str, float]]] = {k: [] for k in commits}
        for r in range(args.repeats):
            for k in commits:
                out = tmp_path / k / f"wheel{r}"
                builds[k].append(build(sources[k], out))
                print(f"  build {r + 1} of {k} ({commits[k]}): " + ", ".join(
                    f"{m} {v:.2f}" for m, v in builds[k][-1].items()), flush=True)  # fmt: skip
        modules = {k: native_module(tmp_path / k / "wheel0", tmp_path / k / "so") for k in commits}
        speed: dict[str, dict[str, list[float]]] = {k: {} for k in commits}
        for _ in range(args.rounds):
            for k in commits:
                run = subprocess.run([sys.executable, "-c", SPEED, str(modules[k]),
                                      str(args.runs)], capture_output=True, text=True,
                                     cwd=ROOT)  # fmt: skip
                if run.returncode != 0:
                    raise SystemExit(f"the speed run of {k} failed:\n{run.stderr[-2000:]}")
                for name, t in json.loads(run.stdout.splitlines()[-1]).items():
                    speed[k].setdefault(name, []).append(t)

    print(
        f"\nthe compile, pip wheel --no-build-isolation, {os.cpu_count()} cores, "
        f"medians of {args.repeats} builds each (base {commits['base']}, new {commits['new']})"
    )
    for measure, unit, what in (
        ("cpu", "s", "CPU time (user + system)"),
        ("largest", "GiB", "peak memory of the largest process"),
        ("all", "GiB", "peak memory of all the build's processes at once"),
        ("wall", "s", "wall time"),
    ):
        b = statistics.median(x[measure] for x in builds["base"])
        n = statistics.median(x[measure] for x in builds["new"])
        spread = ", ".join(f"{x[measure]:.2f}" for x in builds["new"])
        print(f"  {what}: base {b:.2f} {unit}, new {n:.2f} {unit} ({spread}): {n / b:.2f}x")
    print(f"\nthe compiled loop, medians of {args.rounds} runs x {args.runs} (new / base)")
    for name in speed["base"]:
        b, n = (statistics.median(speed[k][name]) for k in ("base", "new"))
        print(f"  {name}: base {b * 1e3:.3f} ms, new {n * 1e3:.3f} ms: {n / b:.3f}x")


if __name__ == "__main__":
    main()

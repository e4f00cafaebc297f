"""IPOPT (through CasADi) for the optimal-control program: the constraint Jacobian passed as
the sparse matrix it is.

A torque constraint at a collocation time depends on the three B-spline control points
whose basis functions are nonzero there (times the joints) and on the payload: a band of
3 nv + 1 columns in n_free nv + 1. The constraints and their Jacobian come from Pinocchio
(:mod:`payload.methods.optimal`'s ``_Problem``) through ``casadi.Callback``; IPOPT's Hessian of the
Lagrangian is its limited-memory quasi-Newton approximation (no second derivatives needed),
or with the heat's rows the Lagrangian's own (:mod:`payload.methods.optimal_hessian`).
"""

from __future__ import annotations

import ctypes
import functools
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

INFINITY = 1e20
"""IPOPT's infinity (no bound)."""


@dataclass(frozen=True)
class Solved:
    """What the solver returns, in scipy.optimize's words."""

    x: np.ndarray
    success: bool
    message: str
    nit: int
    lam_x: np.ndarray | None = None
    """The bounds' multipliers at x (IPOPT's, CasADi's sign)."""
    lam_g: np.ndarray | None = None
    """The constraints' multipliers at x."""


def _casadi():
    try:
        import casadi
    except ImportError as exc:  # pragma: no cover - casadi is a dependency
        from ..exceptions import SearchError

        raise SearchError(
            "the ipopt solver needs CasADi (a dependency: pip install casadi); "
            "or use solver='slsqp'"
        ) from exc
    _one_blas_thread(Path(casadi.__file__).parent)
    return casadi


WARM_MU = 1e-6
"""IPOPT's first barrier parameter on a warm start (its default 0.1 on a cold one)."""

BLAS_THREADS = ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")
"""The environment variables by which one sets OpenBLAS's threads oneself."""


@functools.cache
def _one_blas_thread(folder: Path) -> None:
    """CasADi's own OpenBLAS (the BLAS of IPOPT's MUMPS) on one thread, unless the
    environment sets its threads (:data:`BLAS_THREADS`). Its threads make these small
    factorisations slower, and they take the other cores from a map's workers: on 2 cores,
    a UR5 program of 80 knots took 1.71 s of wall time and 3.4 s of CPU with them, 0.86 s
    of both without (``benchmarks/optimal_knots.py``). numpy's OpenBLAS is another library,
    left as it is."""
    if any(name in os.environ for name in BLAS_THREADS):
        return
    for library in sorted(folder.glob("libcasadi-tp-openblas.so*")):
        try:
            ctypes.CDLL(str(library)).openblas_set_num_threads(1)
        except (OSError, AttributeError):
            continue
        return


def solve(
    g: Callable[[np.ndarray], np.ndarray],
    jac: Callable[[np.ndarray], np.ndarray],
    structure: tuple[int, np.ndarray, np.ndarray],
    x0: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    *,
    max_iterations: int,
    tol: float,
    progress: Callable[[float, float], None] | None = None,
    hessian: tuple[Callable[[np.ndarray, np.ndarray], np.ndarray], np.ndarray, np.ndarray]
    | None = None,
    multipliers: tuple[np.ndarray, np.ndarray] | None = None,
) -> Solved:
    """max x[-1] subject to g(x) >= 0 and lower <= x <= upper, from x0.

    ``structure = (ng, rows, cols)``: the number of constraints and the structural nonzeros
    of their Jacobian (distinct entries); ``jac(x)`` gives its values there, in that order,
    handed to CasADi in its own (column-major) order without a dense matrix. ``progress``
    is called with the payload and the constraint violation at each iteration. Without
    ``hessian`` IPOPT's Hessian of the Lagrangian is its limited-memory approximation;
    ``hessian = (h, rows, cols)``: the Lagrangian's Hessian instead, ``h(x, lam_g)`` its
    values at the upper triangle's entries (rows <= cols) for the multipliers ``lam_g`` of
    the constraints (the objective is linear). ``multipliers = (lam_x, lam_g)``: a warm
    start from a nearby solve's multipliers (IPOPT then starts its barrier at
    :data:`WARM_MU`, not at 0.1: UR5's heat program's refinements took 34-59 iterations each
    so, 71-111 cold).
    """
    ca = _casadi()
    nx = x0.shape[0]
    ng, rows, cols = structure
    order = np.lexsort((rows, cols))  # column-major, rows ascending: CasADi's order
    sparsity = ca.Sparsity.triplet(ng, nx, rows[order].tolist(), cols[order].tolist())
    nz_rows, nz_cols = (np.asarray(v) for v in sparsity.get_triplet())
    if not (np.array_equal(nz_rows, rows[order]) and np.array_equal(nz_cols, cols[order])):
        raise AssertionError("the Jacobian's structure has repeated entries")  # a bug here

    constraints = _constraints(ca, g, jac, nx, ng, sparsity, order)
    x = ca.MX.sym("x", nx)
    options = {
        "ipopt.hessian_approximation": "limited-memory",
        "ipopt.max_iter": int(max_iterations),
        "ipopt.tol": float(tol),
        "ipopt.constr_viol_tol": 1e-9,
        # MUMPS's approximate minimum fill ordering: the payload's column of the Jacobian
        # is dense, which the default (chosen by MUMPS) factorises with more fill at 80
        # knots and up (UR5, one thread: 80 knots 0.76 -> 0.48 s, 160 knots 1.77 -> 1.19 s)
        "ipopt.mumps_pivot_order": 2,
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "print_time": False,
    }
    if hessian is not None:
        options.pop("ipopt.hessian_approximation")
        options["hess_lag"] = _hessian(ca, nx, ng, *hessian)
    warm = {}
    if multipliers is not None:
        options.update({"ipopt.warm_start_init_point": "yes", "ipopt.mu_init": WARM_MU,
                        "ipopt.warm_start_bound_push": 1e-9,
                        "ipopt.warm_start_slack_bound_push": 1e-9,
                        "ipopt.warm_start_mult_bound_push": 1e-9})  # fmt: skip
        warm = {"lam_x0": multipliers[0], "lam_g0": multipliers[1]}
    if progress is not None:  # the options hold the only reference CasADi needs kept
        options["iteration_callback"] = _iteration_callback(ca, nx, ng, progress)
    solver = ca.nlpsol("optimal", "ipopt", {"x": x, "f": -x[nx - 1], "g": constraints(x)}, options)
    with np.errstate(all="ignore"):
        out = solver(
            x0=x0, lbx=np.where(np.isfinite(lower), lower, -INFINITY),
            ubx=np.where(np.isfinite(upper), upper, INFINITY), lbg=0.0, ubg=INFINITY, **warm,
        )  # fmt: skip
    stats = solver.stats()
    return Solved(
        np.asarray(out["x"], dtype=float).ravel(),
        bool(stats["success"]),
        str(stats["return_status"]),
        int(stats["iter_count"]),
        np.asarray(out["lam_x"], dtype=float).ravel(),
        np.asarray(out["lam_g"], dtype=float).ravel(),
    )


def _constraints(ca, g, jac, nx: int, ng: int, sparsity, order: np.ndarray):
    """g(x) as a CasADi function whose Jacobian is ``jac``'s values on ``sparsity``."""

    class Jacobian(ca.Callback):
        def __init__(self, name: str, opts: dict) -> None:
            ca.Callback.__init__(self)
            self.construct(name, opts)

        def get_n_in(self) -> int:
            return 2

        def get_n_out(self) -> int:
            return 1

        def get_sparsity_in(self, i: int):
            return ca.Sparsity.dense(nx, 1) if i == 0 else ca.Sparsity(ng, 1)

        def get_sparsity_out(self, i: int):
            return sparsity

        def eval(self, arg):
            values = jac(np.asarray(arg[0], dtype=float).ravel())
            return [ca.DM(sparsity, values[order].tolist())]  # a list: 2x faster than numpy's

    class Constraints(ca.Callback):
        def __init__(self) -> None:
            ca.Callback.__init__(self)
            self.construct("constraints", {"enable_fd": False})

        def get_n_in(self) -> int:
            return 1

        def get_n_out(self) -> int:
            return 1

        def get_sparsity_in(self, i: int):
            return ca.Sparsity.dense(nx, 1)

        def get_sparsity_out(self, i: int):
            return ca.Sparsity.dense(ng, 1)

        def eval(self, arg):
            return [ca.DM(g(np.asarray(arg[0], dtype=float).ravel()))]

        def has_jac_sparsity(self, oind: int, iind: int) -> bool:
            return True

        def get_jac_sparsity(self, oind: int, iind: int, symmetric: bool):
            return sparsity  # without it CasADi takes the Jacobian to be dense

        def has_jacobian(self) -> bool:
            return True

        def get_jacobian(self, name, inames, onames, opts):
            self._jacobian = Jacobian(name, opts)  # CasADi keeps no reference of its own
            return self._jacobian

    return Constraints()


def _hessian(ca, nx: int, ng: int, h, rows: np.ndarray, cols: np.ndarray):
    """The Lagrangian's Hessian as the CasADi function IPOPT's interface asks for: (x, p,
    lam_f, lam_g) -> its upper triangle."""
    order = np.lexsort((rows, cols))
    sparsity = ca.Sparsity.triplet(nx, nx, rows[order].tolist(), cols[order].tolist())

    class Hessian(ca.Callback):
        def __init__(self) -> None:
            ca.Callback.__init__(self)
            self.construct("lagrangian_hessian", {})

        def get_n_in(self) -> int:
            return 4

        def get_n_out(self) -> int:
            return 1

        def get_sparsity_in(self, i: int):
            return (ca.Sparsity.dense(nx, 1), ca.Sparsity(0, 1), ca.Sparsity.dense(1, 1),
                    ca.Sparsity.dense(ng, 1))[i]  # fmt: skip

        def get_sparsity_out(self, i: int):
            return sparsity

        def eval(self, arg):
            x = np.asarray(arg[0], dtype=float).ravel()
            lam = np.asarray(arg[3], dtype=float).ravel()
            return [ca.DM(sparsity, h(x, lam)[order].tolist())]

    return Hessian()


def _iteration_callback(ca, nx: int, ng: int, report: Callable[[float, float], None]):
    """IPOPT's iteration callback: ``report(payload, constraint violation)`` each iteration."""

    class Watch(ca.Callback):
        def __init__(self) -> None:
            ca.Callback.__init__(self)
            self.construct("watch", {})

        def get_n_in(self) -> int:
            return ca.nlpsol_n_out()

        def get_n_out(self) -> int:
            return 1

        def get_name_in(self, i: int) -> str:
            return ca.nlpsol_out(i)

        def get_name_out(self, i: int) -> str:
            return "ret"

        def get_sparsity_in(self, i: int):
            name = ca.nlpsol_out(i)
            if name == "f":
                return ca.Sparsity.scalar()
            if name in ("x", "lam_x"):
                return ca.Sparsity.dense(nx, 1)
            if name in ("g", "lam_g"):
                return ca.Sparsity.dense(ng, 1)
            return ca.Sparsity(0, 0)

        def eval(self, arg):
            x = np.asarray(arg[0], dtype=float).ravel()
            gv = np.asarray(arg[3], dtype=float).ravel() if ng else np.zeros(1)
            report(float(x[-1]), float(max(0.0, -gv.min(initial=0.0))))
            return [0]

    return Watch()

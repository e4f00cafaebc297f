"""What a capacity method's answer is: a number, a bound, or no answer and why."""

from __future__ import annotations

from enum import StrEnum


class Status(StrEnum):
    """The status of a capacity. Only ``FOUND`` carries a number without qualification.

    - ``FOUND``: the capacity, to the method's resolution.
    - ``AT_LEAST``: feasible at the largest payload tried (the search's upper bound, grown to
      its cap): the capacity is at least that number.
    - ``UNBOUNDED``: no payload makes the task infeasible (the payload puts no torque on
      the motors along the motion).
    - ``INFEASIBLE_AT_ZERO``: the task cannot be done even without payload.
    - ``NOT_CONVERGED``: the method failed (a solver that did not converge, a bound that
      does not hold on the output grid, an open-loop check that misses the goal, an
      integrator that failed): there is no answer.
    - ``OUT_OF_BUDGET``: a simulation ran out of its step budget: there is no answer.
    - ``UNVERIFIED``: the optimal program converged within the bounds but its open-loop
      check was not run (``check=False``).
    """

    FOUND = "found"
    AT_LEAST = "at_least"
    UNBOUNDED = "unbounded"
    INFEASIBLE_AT_ZERO = "infeasible_at_zero"
    NOT_CONVERGED = "not_converged"
    OUT_OF_BUDGET = "out_of_budget"
    UNVERIFIED = "unverified"

    @property
    def is_answer(self) -> bool:
        """True when the result carries a capacity (exact, a lower bound, or unbounded)."""
        return self in (Status.FOUND, Status.AT_LEAST, Status.UNBOUNDED, Status.UNVERIFIED)

    @property
    def label(self) -> str:
        """How a table shows a result without a number ('not converged', ...)."""
        return self.value.replace("_", " ")

"""The closed loop's laws by name: what the CLI's ``--law``, the specs (``GainSpec.law``) and
the docs' table of laws read.

A law registers itself in its own module (:func:`register`); the kinds of this package are
``adaptive_pd`` (:mod:`adaptive.laws`), ``dcal`` and ``slotine_li`` (:mod:`adaptive.tracking`).
An entry states what a run needs to build and describe the law: its class, the desired motion
it follows by default, the gains a user may give it, and its gain rule, from the bandwidth
rule of :mod:`adaptive.bandwidth` (the paper's law has its own rule, the scenario's gains or
:mod:`adaptive.gains`, and no ``rule`` here). A law of one's own is registered the same way;
without a compiled form (:meth:`~adaptive.laws.BoundLaw.form`) it runs in the Python loop.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from .exceptions import GainError

PAPER_LAW = "adaptive_pd"
"""The paper's law (:class:`~adaptive.laws.AdaptivePD`, with its step to qf)."""


@dataclass(frozen=True)
class LawKind:
    """One law of the registry.

    ``name`` (``slotine_li``; the CLI writes it ``slotine-li``), a one-line ``summary`` (the
    CLI's help and the docs), its class ``law_type``, the desired motion it ``follows`` by
    default (``"step"``: to qf, the paper's; ``"quintic"``: q0 to qf in T), the ``gains`` a
    user may give it (of ``kp``, ``kv``, ``gamma``, ``eps0``), and its gain ``rule``:
    ``rule(bandwidth, given, bounds, estimate) -> ControlLaw`` with ``bandwidth`` an
    :class:`adaptive.bandwidth.TrackingGains` for the task's quintic, ``given`` the gains the
    user gave (name to value), ``bounds`` the estimate's projection (None: unprojected) and
    ``estimate`` what it estimates (one of its ``estimates``). The paper's law has ``rule``
    None."""

    name: str
    summary: str
    law_type: type
    follows: str = "quintic"
    gains: tuple[str, ...] = ()
    rule: Callable[..., object] | None = None
    estimates: tuple[str, ...] = ("mass", "moments", "rigid")

    @property
    def flag(self) -> str:
        """The name as the CLI writes it."""
        return self.name.replace("_", "-")

    def __post_init__(self) -> None:
        if self.follows not in ("step", "quintic"):
            raise GainError("follows", self.follows, "must be 'step' or 'quintic'")
        if not self.name.isidentifier() or self.name != self.name.lower():
            raise GainError("name", self.name, "must be a lower-case identifier")


LAWS: dict[str, LawKind] = {}
"""The registered laws by name, in the order registered."""


def register(kind: LawKind) -> LawKind:
    """Add ``kind`` to :data:`LAWS` (replacing one of the same name)."""
    LAWS[kind.name] = kind
    return kind


def law_kind(name: object) -> LawKind:
    """The registered law called ``name`` (``slotine-li`` or ``slotine_li``); a
    :class:`~adaptive.exceptions.GainError` naming the laws there are otherwise."""
    key = str(getattr(name, "value", name)).strip().lower().replace("-", "_")
    try:
        return LAWS[key]
    except KeyError:
        known = ", ".join(k.flag for k in LAWS.values())
        raise GainError("law", name, f"must be one of {known}") from None


def kind_of(law: object) -> LawKind | None:
    """The registered kind of a law object (its own class first, then a base class), or
    None for a law no entry names."""
    if law is None:
        return None
    for cls in type(law).__mro__:
        for kind in LAWS.values():
            if kind.law_type is cls:
                return kind
    return None


__all__ = ["LAWS", "PAPER_LAW", "LawKind", "kind_of", "law_kind", "register"]

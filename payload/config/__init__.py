"""What a user gives, and how it becomes a problem to solve.

:mod:`.specs` (which arm, motors, task, gains and search, as frozen specs), :mod:`.scenarios`
(the bundled scenarios, ``scenarios.toml``), :mod:`.options` (each method's own options) and
:mod:`.setup` (:func:`~payload.config.setup.build`: the specs, with a scenario's values and
the defaults filled in, as a runnable :class:`~payload.config.setup.Setup`).
"""

"""Cycles of waypoints and segments: :mod:`.cycle` (the ``--cycle`` file, read and checked) and
:mod:`.motion` (a cycle's motion at a payload, end to end). The methods on a cycle are in
:mod:`payload.methods` (``cycle_capacity``, ``cycle_loop``, ``cycle_loop_times``)."""

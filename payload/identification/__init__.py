"""Identifying the payload from logged motion (:func:`identify`), and the motion to log
(:func:`excitation`): the toolkit's regressor put to its second use.

    log = read_log("motion.csv", arm)       # t, <joint>..., tau_<joint>...
    found = identify(arm, log)              # mass, com, inertia, their std, ...
    found.load().ur()                       # set_target_payload(m, [cx, cy, cz], [...])
"""

from __future__ import annotations

from .excite import Excitation, excitation
from .fit import Identification, identify
from .log import LogError, MotionLog, log_from_arrays, prepare, read_log, write_log

__all__ = [
    "Excitation",
    "Identification",
    "LogError",
    "MotionLog",
    "excitation",
    "identify",
    "log_from_arrays",
    "prepare",
    "read_log",
    "write_log",
]

"""An excitation as a Universal Robots program (URScript): ``movej`` to its start at rest,
then one ``servoj`` per controller cycle along it, then ``stopj``, so that the same motion
can be run twice (without and with the payload, for a tare log) and logged by RTDE.

``servoj(q, t=1/rate, lookahead_time, gain)`` holds each target for one cycle of the
controller: 500 Hz on the e-Series (UR3e ... UR30), 125 Hz on the CB3 series. The joints are
written in the arm's order, which for a UR description is the controller's (base, shoulder,
elbow, wrist 1, wrist 2, wrist 3).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from robot import Arm

from ..exceptions import PayloadError

UR_RATES = (125.0, 500.0)
"""Hz: the UR controllers' cycles (CB3, e-Series)."""
LOOKAHEAD = 0.1
"""s: servoj's look-ahead time (0.03 to 0.2; larger smooths the tracking)."""
GAIN = 300
"""servoj's proportional gain (100 to 2000)."""
APPROACH = (0.5, 0.25)
"""The movej to the start: its joint acceleration (rad/s²) and speed (rad/s)."""


def ur_script(arm: Arm, sample: Callable[[np.ndarray], tuple], duration: float, rate: float,
              name: str = "excite") -> str:  # fmt: skip
    """The URScript program of the motion ``sample(t) -> (q, ...)`` over ``duration`` s at
    the controller's ``rate`` (Hz, one of :data:`UR_RATES`), for a six-joint UR arm."""
    if arm.nv != 6:
        raise PayloadError(
            f"a UR script drives the six joints of a UR arm; {arm.name} has {arm.nv} "
            f"({', '.join(arm.joint_names)})"
        )
    if rate not in UR_RATES:
        raise PayloadError(
            f"--ur-rate must be a UR controller's cycle, 125 (CB3) or 500 (e-Series) Hz, "
            f"got {rate:g}"
        )
    t = np.linspace(0.0, duration, round(duration * rate) + 1)
    q = np.asarray(sample(t)[0], dtype=float)
    step = 1.0 / rate

    def joints(row: np.ndarray) -> str:
        return "[" + ", ".join(f"{x:.9f}" for x in np.round(row, 9) + 0.0) + "]"

    servo = f"t={step:g}, lookahead_time={LOOKAHEAD:g}, gain={GAIN}"

    lines = [
        f"def {name}():",
        f"  # max-payload excite: {arm.name}, {duration:g} s, {t.size} targets at {rate:g} Hz",
        f"  # joints: {', '.join(arm.joint_names)}",
        f"  movej({joints(q[0])}, a={APPROACH[0]:g}, v={APPROACH[1]:g})",
        "  sleep(1.0)",
        *(f"  servoj({joints(row)}, {servo})" for row in q[1:]),
        "  stopj(2.0)",
        "end",
        f"{name}()",
    ]
    return "\n".join(lines) + "\n"

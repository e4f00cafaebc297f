"""Arm models from URDF with a point-mass payload, backed by Pinocchio.

Note: ``robot`` is also the import name of Robot Framework; do not install both in one
environment.
"""

from .arm import Arm
from .drives import Drives
from .exceptions import (
    DimensionError,
    FrameNotFound,
    InvalidPayload,
    InvalidShape,
    ModelError,
    ModelWarning,
    RobotError,
    RobotNotFound,
    URDFNotFound,
    URDFParseError,
)
from .loaders import URDFOptions, bundled_urdf_path
from .motors import MotorLimits
from .payloads import Payload
from .urdf_edit import attach_payload_link


def __getattr__(name: str):
    # the recorder needs the optional meshcat: import it only when asked for
    if name in ("record_html", "record_simulation", "Recording", "ViewerUnavailable"):
        from . import viewer

        return getattr(viewer, name)
    raise AttributeError(f"module 'robot' has no attribute {name!r}")


__all__ = [
    "Arm",
    "DimensionError",
    "Drives",
    "FrameNotFound",
    "InvalidPayload",
    "InvalidShape",
    "ModelError",
    "ModelWarning",
    "MotorLimits",
    "Payload",
    "Recording",
    "RobotError",
    "RobotNotFound",
    "URDFNotFound",
    "URDFOptions",
    "URDFParseError",
    "ViewerUnavailable",
    "attach_payload_link",
    "bundled_urdf_path",
    "record_html",
    "record_simulation",
]

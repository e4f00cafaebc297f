"""Arm models from URDF with a point-mass payload, backed by Pinocchio.

Note: ``robot`` is also the import name of Robot Framework; do not install both in one
environment.
"""

from ._io import write_bytes_atomic, write_text_atomic
from .arm import Arm, bundled_urdf_path
from .exceptions import (
    DimensionError,
    FrameNotFound,
    InvalidPayload,
    ModelError,
    RobotError,
    RobotNotFound,
    URDFNotFound,
    URDFParseError,
)
from .motors import MotorLimits
from .urdf_edit import attach_payload_link

__all__ = [
    "Arm",
    "DimensionError",
    "FrameNotFound",
    "InvalidPayload",
    "ModelError",
    "MotorLimits",
    "RobotError",
    "RobotNotFound",
    "URDFNotFound",
    "URDFParseError",
    "attach_payload_link",
    "bundled_urdf_path",
    "write_bytes_atomic",
    "write_text_atomic",
]

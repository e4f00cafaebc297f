"""Pinocchio's URDF parser without its stderr: urdfdom writes its errors to file descriptor 2
(several lines, "Error: ... at line 566 in .../joint.cpp"), even when the build goes on. They
are captured; a failed build is one :class:`~robot.exceptions.URDFParseError` line with
urdfdom's first error, and the lines of a build that succeeded are dropped (the comparison
with the validated URDF, :mod:`robot.consistency`, says what they would have meant)."""

from __future__ import annotations

import os
import sys
import threading

import pinocchio as pin

from .exceptions import URDFParseError

_LOCK = threading.Lock()


def build_model_from_xml(text: str, source: str) -> pin.Model:
    """``pinocchio.buildModelFromXML(text)``, urdfdom's messages captured."""
    with _LOCK, _sink() as sink:
        sys.stderr.flush()
        saved = os.dup(2)
        os.dup2(sink.fileno(), 2)
        try:
            model = pin.buildModelFromXML(text)
            error = None
        except (RuntimeError, ValueError) as exc:
            model, error = None, str(exc).strip()
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        sink.seek(0)
        said = sink.read().decode("utf-8", errors="replace")
    if model is not None:
        return model
    first = next(
        (line.split("Error:", 1)[1].strip() for line in said.splitlines() if "Error:" in line),
        "",
    )
    raise URDFParseError(source, f"{first} ({error})" if first else str(error).splitlines()[0])


def _sink():
    """A file for urdfdom's messages: an anonymous file in memory (Linux's ``memfd``), else
    a temporary file (``tempfile`` and what it imports load only then: start-up)."""
    try:
        return open(os.memfd_create("urdfdom-messages", os.MFD_CLOEXEC), "w+b")
    except (AttributeError, OSError):
        import tempfile

        return tempfile.TemporaryFile(mode="w+b")

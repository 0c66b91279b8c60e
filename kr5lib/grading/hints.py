"""Hints that name the mistake: the slips students make, recognised in a wrong answer.

A checker that finds an answer wrong asks :func:`name_slip` whether the answer is the right
one with a known slip applied: a unit (degrees for radians, rad/s for deg/s, m for mm), or
a frame one off (frame i where frame i + 1 belongs). Each slip is a pair (the value the slip
gives, the sentence that names it); the first whose value matches the answer is named. The
sentences say what went wrong and how to put it right, never the expected value, so that the
same hint serves the self-check and the graded run.

>>> expected_deg = np.array([90.0, -45.0, 30.0])
>>> name_slip(np.radians(expected_deg), angle_slips(expected_deg), atol=1e-6)
'these angles are in radians; the task asks for degrees (np.degrees converts them)'
>>> name_slip(expected_deg + 1.0, angle_slips(expected_deg), atol=1e-6) is None
True
"""
from __future__ import annotations

import numpy as np

from kr5lib.grading.core import Mismatch, expect_close

__all__ = ["name_slip", "angle_slips", "speed_slips", "length_slips", "cos_of_degrees",
           "frame_slips", "expect_close_or_slip"]


def _matches(got, value, atol, rtol) -> bool:
    try:
        g, v = np.asarray(got, dtype=float), np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return False
    return g.shape == v.shape and bool(np.all(np.isfinite(g))) and bool(np.allclose(g, v, rtol=rtol, atol=atol))


def name_slip(got, slips, atol, rtol: float = 1e-9) -> str | None:
    """The sentence of the first slip (value, sentence) whose value the answer ``got`` matches
    within ``atol`` + ``rtol`` times the value, or None."""
    for value, sentence in slips:
        if _matches(got, value, atol, rtol):
            return sentence
    return None


def angle_slips(expected, unit: str = "deg", what: str = "these angles", are: str = "are"):
    """Degrees for radians and radians for degrees, for an answer whose right unit is ``unit``."""
    exp = np.asarray(expected, dtype=float)
    if unit == "deg":
        return [(np.radians(exp), f"{what} {are} in radians; the task asks for degrees (np.degrees converts them)")]
    return [(np.degrees(exp), f"{what} {are} in degrees; the task asks for radians (np.radians converts them)")]


def speed_slips(expected, unit: str = "deg/s", what: str = "these speeds", are: str = "are"):
    """rad/s for deg/s and deg/s for rad/s."""
    exp = np.asarray(expected, dtype=float)
    if unit == "deg/s":
        return [(np.radians(exp), f"{what} {are} in rad/s; the task asks for deg/s (multiply by 180 / pi)")]
    return [(np.degrees(exp), f"{what} {are} in deg/s; the task asks for rad/s (multiply by pi / 180)")]


def length_slips(expected, unit: str = "mm", what: str = "these lengths", are: str = "are"):
    """m for mm and mm for m."""
    exp = np.asarray(expected, dtype=float)
    if unit == "mm":
        return [(exp / 1000.0, f"{what} {are} in m; the task asks for mm (1 m = 1000 mm)")]
    return [(exp * 1000.0, f"{what} {are} in mm; the task asks for m (1 m = 1000 mm)")]


def cos_of_degrees(reference, angles_deg, *rest, what: str = "the angles"):
    """The slip of np.cos(angle_deg): ``reference`` (which takes degrees) evaluated as if the
    degrees had been radians, i.e. on the angles multiplied by 180 / pi."""
    value = reference(*[np.degrees(np.asarray(a, dtype=float)) for a in angles_deg], *rest)
    return [(value, f"{what} went into cos and sin in degrees; np.cos and np.sin take radians "
                    "(np.radians converts them first)")]


def frame_slips(columns_by_frame: dict, right: int, what: str = "this column"):
    """A quantity built from the wrong frame: ``columns_by_frame`` maps a frame number to the value
    built from that frame; ``right`` is the frame it must be built from (e.g. column i of a Jacobian
    uses the z axis and origin of frame i, the frame *before* joint i + 1 turns)."""
    out = []
    for frame, value in columns_by_frame.items():
        if frame != right:
            out.append((value, f"{what} is built from frame {frame}; it takes the z axis and the origin of "
                               f"frame {right} (joint {right + 1} turns about the z axis of frame {right}, "
                               f"the frame before it)"))
    return out


def expect_close_or_slip(call: str, got, expected, atol, slips, period: float | None = None,
                         slip_atol=None, slip_rtol: float = 1e-9) -> None:
    """:func:`~kr5lib.grading.core.expect_close`, and when the answer is wrong, the slip it shows named
    (a slip matched within ``slip_atol``, by default ``atol``, and ``slip_rtol``)."""
    try:
        expect_close(call, got, expected, atol=atol, period=period)
    except Mismatch as e:
        why = name_slip(got, slips, atol if slip_atol is None else slip_atol, slip_rtol)
        if why:
            raise Mismatch(f"{e}: {why}") from None
        raise

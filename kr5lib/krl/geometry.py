"""Cartesian paths of LIN and CIRC as the controller interpolates them, turned into axes.

LIN: the TCP moves on the straight line from start to end, the orientation turns on the
shortest rotation between them (slerp). CIRC: the TCP moves on the circle through start,
auxiliary point and end, the orientation turns from start to end as in LIN. Both keep the
status S of the start (the IK branch does not change during a CP motion) and keep A4 and A6
continuous (no jump of 360 deg). Positions mm, angles deg; frames are 4x4 with mm.

>>> import numpy as np
>>> T0 = np.eye(4); T1 = np.eye(4); T1[0, 3] = 100.0
>>> lin_frames(T0, T1, np.array([0.0, 0.5, 1.0]))[:, 0, 3]
array([  0.,  50., 100.])
"""
from __future__ import annotations

import numpy as np

__all__ = ["lin_frames", "circ_frames", "path_length_mm", "frames_to_axes", "check_cartesian_path"]


def _rot_log(R):
    """Axis-angle vector (rad) of a rotation matrix (3, 3)."""
    c = np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)
    angle = np.arccos(c)
    if angle < 1e-12:
        return np.zeros(3)
    if np.pi - angle < 1e-6:
        # near 180 deg: axis from the symmetric part
        M = (R + np.eye(3)) / 2.0
        k = int(np.argmax(np.diag(M)))
        axis = M[:, k] / np.sqrt(max(M[k, k], 1e-300))
        return axis / np.linalg.norm(axis) * angle
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / (2.0 * np.sin(angle))
    return w * angle


def orientation_angle_deg(T0, T1):
    """The angle (deg) of the rotation from frame T0 to frame T1."""
    return float(np.degrees(np.linalg.norm(_rot_log(T0[:3, :3].T @ T1[:3, :3]))))


def lin_frames(T0, T1, s):
    """Frames (len(s), 4, 4) along the LIN from T0 to T1 at path fractions s in [0, 1]
    (:func:`kr5lib.trajectory.lin`: straight line, slerp orientation)."""
    from kr5lib import trajectory
    return trajectory.lin(T0, T1, np.clip(np.asarray(s, float), 0.0, 1.0))


def circ_frames(T0, Taux, T1, s):
    """Frames along the CIRC from T0 through Taux's position to T1 at path fractions s
    (:func:`kr5lib.trajectory.circ`)."""
    from kr5lib import trajectory
    return trajectory.circ(T0, Taux, T1, np.clip(np.asarray(s, float), 0.0, 1.0))


def path_length_mm(kind, T0, T1, Taux=None):
    """Length (mm) of the TCP path of a LIN or CIRC; ValueError for a CIRC without a circle."""
    from kr5lib import trajectory
    if kind == "LIN":
        return float(np.linalg.norm(T1[:3, 3] - T0[:3, 3]))
    c = trajectory.circle_through(T0[:3, 3], Taux[:3, 3], T1[:3, 3])
    return c.radius * c.angle


def frames_to_axes(flanges, start_deg):
    """Axes (N, 6) deg for flange frames (N, 4, 4) in $ROBROOT, on the start's IK branch.

    The branch is the start's status S; A4 and A6 are unwrapped to be continuous from the start.
    Rows where the branch does not exist are NaN.
    """
    from kr5lib import kuka
    start = np.asarray(start_deg, float)
    S, _ = kuka.status_turn(start)
    poses = kuka.matrix_to_pose(flanges)
    sols = kuka.inverse_batch(poses.reshape(-1, 6), near=start)[:, int(S), :]
    out = sols.copy()
    prev = start.copy()
    for k in range(len(out)):
        row = out[k]
        if np.isnan(row).any():
            continue
        for j in (3, 5):
            row[j] += 360.0 * np.round((prev[j] - row[j]) / 360.0)
        prev = row
    return out


def check_cartesian_path(cmd, start_deg, end_deg, tool, base, samples=33):
    """Raise ValueError saying where a LIN or CIRC leaves the reach or the axis limits."""
    from kr5lib import kuka
    kind = type(cmd).__name__.upper()
    Tstart = np.linalg.inv(base) @ kuka.forward_matrix(np.asarray(start_deg, float)) @ tool
    Tend = kuka.pose_to_matrix(np.array(cmd.pose_mm))
    s = np.linspace(0.0, 1.0, samples)
    if kind == "LIN":
        frames = lin_frames(Tstart, Tend, s)
    else:
        frames = circ_frames(Tstart, kuka.pose_to_matrix(np.array(cmd.aux_mm)), Tend, s)
    flanges = base @ frames @ np.linalg.inv(tool)
    axes = frames_to_axes(flanges, start_deg)
    for k, row in enumerate(axes):
        if np.isnan(row).any():
            raise ValueError(f"{kind} leaves the robot's reach {100 * s[k]:.0f} % along the path "
                             f"(at X {frames[k, 0, 3]:.1f} Y {frames[k, 1, 3]:.1f} Z {frames[k, 2, 3]:.1f} mm)")
        bad = kuka.limit_violations(row)
        if bad:
            i, v, lo, hi = bad[0]
            raise ValueError(f"{kind} takes A{i + 1} to {v:.1f} deg, beyond its limit {lo:g} .. {hi:g} deg, "
                             f"{100 * s[k]:.0f} % along the path")
    if np.abs(axes[-1] - np.asarray(end_deg, float)).max() > 1e-3:
        S, T = kuka.status_turn(np.asarray(start_deg, float))
        raise ValueError(f"{kind} keeps the status of its start (S {int(S)}) and ends on axes "
                         f"{np.round(axes[-1], 3).tolist()}, not on the axes its S and T give "
                         f"{np.round(np.asarray(end_deg, float), 3).tolist()}: give the end S {int(S)} and the T "
                         f"of those axes, or move there with TRAP POS")
    jump = np.abs(np.diff(np.vstack([np.asarray(start_deg, float), axes]), axis=0)).max()
    if jump > 45.0:
        raise ValueError(f"{kind} passes through a singularity (an axis would jump {jump:.0f} deg between "
                         "two path points)")


def solve_pose(flange_pose, status=None, turn=None, near=None):
    """Axes (6,) deg for a flange pose with status S and turn T, as :func:`kr5lib.kuka.inverse`.

    An axis that comes back a rounding error below zero (-1e-12 deg for a pose made from
    A6 = 0, -1e-7 deg for a pose written with 6 decimals) would flip its turn bit; values
    within 1e-4 deg of 0 count as 0 here when S and T are matched. Raises
    kuka.KinematicsError when no solution matches.
    """
    from kr5lib import kuka
    near = kuka.HOME if near is None else np.asarray(near, float)
    try:
        sols = kuka.inverse(flange_pose, status=status, turn=turn, near=near)
        if len(sols):
            return sols[0] if len(sols) == 1 else kuka.closest(sols, near)
        raise kuka.KinematicsError(f"the pose {np.round(flange_pose, 3).tolist()} has no solution within "
                                   "the axis limits")
    except kuka.Unreachable:
        raise
    except kuka.KinematicsError as first:
        sols = kuka.inverse(flange_pose)
        if not len(sols):
            raise first from None
        snapped = np.where(np.abs(sols) < 1e-4, 0.0, sols)
        S, T = kuka.status_turn(snapped)
        keep = np.ones(len(sols), bool)
        if status is not None:
            keep &= np.atleast_1d(S) == int(status)
        if turn is not None:
            keep &= np.atleast_1d(T) == int(turn)
        if not keep.any():
            raise first from None
        return kuka.closest(snapped[keep], near)

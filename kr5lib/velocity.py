"""Velocity kinematics of the KR 5 arc: the Jacobian, its singularities, the TCP speeds it allows.

The geometric Jacobian maps the axis speeds to the twist of the flange (or of the TCP when a
tool is given) in $ROBROOT:

    (v, w) = J(q) qdot,      column i = (z_i x (p - q_i), z_i)      for a revolute axis i

where z_i is the unit vector of axis i, q_i any point on it and p the point whose velocity
v is wanted (Modern Robotics 5.1, the space Jacobian written at the point p). Rows are vx,
vy, vz in mm per rad and wx, wy, wz in rad per rad; column i belongs to axis A(i+1) in the
controller's signs (Table 4.2), so the column of an axis whose DH angle runs against it is
negated. The axes and points come from the DH chain of eq. 2.1 (:data:`kr5lib.dh.KR5_ARC`)
multiplied out as in :func:`kr5lib.kuka.forward_matrix`:

* A1 turns about z0 = (0, 0, 1) through the origin;
* A2 and A3 turn about z1 = (s1, -c1, 0), horizontal, through the points of the arm plane
  at (a1, b1) and (a1 + a2 c2, b1 + a2 s2) (radius from the A1 axis, height);
* A4, A5 and A6 turn about z3, z4, z5 through the wrist centre (eq. 4.8).

The 6x6 matrix loses rank in exactly three ways (the three singularities of the arm):

* **wrist**: A5 = 0, z3 and z5 line up and A4 and A6 do the same thing;
* **shoulder**: the wrist centre on the A1 axis (radius 0), A1 then turns it in place;
* **elbow**: A3 = phi = atan(120/620), the stretched elbow of :data:`kr5lib.kuka.PHI_DEG`,
  where the wrist centre cannot move along the line A2 - wrist centre.

>>> from kr5lib import kuka
>>> J = jacobian([0, -90, 80, 0, 30, 0])
>>> J.shape
(6, 6)
>>> J[:, 0].round(3) + 0.0        # A1 moves the flange sideways, about -z
array([   0.   , -877.808,    0.   ,    0.   ,    0.   ,   -1.   ])
>>> float(abs(np.linalg.det(jacobian(kuka.HOME)))) < 1e-6    # HOME has A5 = 0
True
"""
from __future__ import annotations

import numpy as np

from . import kuka
from .dh import KR5_ARC
from .fastmath import sincos

__all__ = ["jacobian", "manipulability", "condition_number", "singular_values", "singular_directions",
           "singularity_measures", "shoulder_singular_a3", "SINGULAR_POSES", "joint_speeds",
           "tcp_speed_limits", "LENGTH_MM", "adjoint", "space_jacobian", "body_jacobian", "abc_rate_matrix",
           "analytic_jacobian", "jacobian_determinant", "velocity_ellipsoid", "force_ellipsoid",
           "static_torques", "zero_torque_wrench", "wrench_axis", "resolved_rate", "ResolvedRate", "RHO_MM"]

_DEG = np.pi / 180.0
# the lengths of the chain in mm
_A1, _B1, _A2, _A3, _B4, _B6 = (1000.0 * v for v in (KR5_ARC.a[0], KR5_ARC.b[0], KR5_ARC.a[1],
                                                       KR5_ARC.a[2], KR5_ARC.b[3], KR5_ARC.b[5]))
_SIGN = kuka.axes_to_dh(np.full(6, 1.0)) - kuka.axes_to_dh(np.zeros(6))
_SIGN = np.sign(_SIGN)                      # +1 where A_i and the DH angle turn the same way
_OFFSET_DEG = -kuka.dh_to_axes(np.zeros(6))     # theta_i = sign_i (A_i + offset_i), rad after _DEG
#: the length (mm) that the linear rows are divided by before the condition number and the
#: singular directions are computed: it makes the Jacobian dimensionless (a metre of TCP
#: travel weighs as much as a radian of turn)
LENGTH_MM = 1000.0


def _tool_vector(tool_mm):
    """The TCP's offset in the flange frame, mm, from X, Y, Z[, A, B, C] (A, B, C do not move it)."""
    if tool_mm is None:
        return None
    t = np.asarray(tool_mm, dtype=float)
    if t.shape not in ((3,), (6,)) or not np.all(np.isfinite(t)):
        raise ValueError(f"tool_mm must be X, Y, Z (mm) or X, Y, Z, A, B, C (mm, deg) of the TCP "
                         f"in the flange frame, got {tool_mm!r}")
    return t[:3] if np.any(t[:3]) else None


def _block(rows, tool, out):
    """Fill ``out`` (6, 6, n) with the Jacobians of axes given as 6 rows of n values (deg)."""
    th = [(rows[i] + _OFFSET_DEG[i]) * (_SIGN[i] * _DEG) for i in range(6)]
    ang = np.stack([th[0], th[1] - th[2], th[3], th[4], th[1]] + ([th[5]] if tool is not None else []))
    sn, cs = sincos(ang)
    c1, cp, c4, c5, c2 = cs[:5]
    s1, sp, s4, s5, s2 = sn[:5]
    # axes z3, z4, z5 in the base frame: x3 = (c1 cp, s1 cp, sp), y3 = (s1, -c1, 0),
    # z3 = (c1 sp, s1 sp, -cp) (R_0^3 of kuka._flange), z4 = R_0^3 (s4, -c4, 0),
    # z5 = R_0^3 (-c4 s5, -s4 s5, c5), the third column of eq. 4.11
    z3 = (c1 * sp, s1 * sp, -cp)
    c1cp, s1cp = c1 * cp, s1 * cp
    z4 = (c1cp * s4 - s1 * c4, s1cp * s4 + c1 * c4, sp * s4)
    c4s5, s4s5 = c4 * s5, s4 * s5
    z5 = (-c1cp * c4s5 - s1 * s4s5 + z3[0] * c5,
          -s1cp * c4s5 + c1 * s4s5 + z3[1] * c5,
          -sp * c4s5 - cp * c5)
    # the wrist centre: radius r from the A1 axis and height zw in the arm plane (eq. 4.8)
    r3 = _A1 + _A2 * c2                    # radius of the A3 axis
    z3h = _B1 + _A2 * s2                   # height of the A3 axis
    r = r3 + _A3 * cp + _B4 * sp
    zw = z3h + _A3 * sp - _B4 * cp
    # e = p - wrist centre: b6 along z5, then the tool in the flange frame (x = z6 = z5,
    # y = -y6, z = x6, kuka.FLANGE_IN_6)
    ex, ey, ez = _B6 * z5[0], _B6 * z5[1], _B6 * z5[2]
    if tool is not None:
        s6, c6 = sn[5], cs[5]
        c5c6, c5s6 = c5 * c6, c5 * s6
        wx = (c4 * c5c6 - s4 * s6, s4 * c5c6 + c4 * s6, s5 * c6)       # x6 in frame 3
        wy = (-c4 * c5s6 - s4 * c6, -s4 * c5s6 + c4 * c6, -s5 * s6)   # y6 in frame 3

        def col(v):
            return (c1cp * v[0] + s1 * v[1] + z3[0] * v[2], s1cp * v[0] - c1 * v[1] + z3[1] * v[2],
                    sp * v[0] - cp * v[2])

        x6, y6 = col(wx), col(wy)
        tx, ty, tz = tool
        ex = ex + tx * z5[0] - ty * y6[0] + tz * x6[0]
        ey = ey + tx * z5[1] - ty * y6[1] + tz * x6[1]
        ez = ez + tx * z5[2] - ty * y6[2] + tz * x6[2]
    px, py, pz = r * c1 + ex, r * s1 + ey, zw + ez
    # A1: -(z0 x p), angular -z0 (A1 = -theta1)
    out[0, 0], out[1, 0], out[2, 0] = py, -px, 0.0
    out[3, 0], out[4, 0], out[5, 0] = 0.0, 0.0, -1.0
    # A2 (= -theta2) about z1 through (a1, b1); A3 (= theta3 + 90) about z2 = -z1: both columns
    # are (-z1) x (p - point) with angular part -z1 = (-s1, c1, 0)
    for k, (rk, hk) in ((1, (_A1, _B1)), (2, (r3, z3h))):
        dz = pz - hk
        dr = r - rk                        # the radial part of p - point (ex, ey, dz add to it)
        dx, dy = dr * c1 + ex, dr * s1 + ey
        out[0, k], out[1, k], out[2, k] = c1 * dz, s1 * dz, -(s1 * dy + c1 * dx)
        out[3, k], out[4, k], out[5, k] = -s1, c1, 0.0
    # the wrist axes through the wrist centre: A4 = -theta4, A5 = theta5, A6 = -theta6
    for k, z, sg in ((3, z3, -1.0), (4, z4, 1.0), (5, z5, -1.0)):
        zx, zy, zz = z
        out[0, k] = sg * (zy * ez - zz * ey)
        out[1, k] = sg * (zz * ex - zx * ez)
        out[2, k] = sg * (zx * ey - zy * ex)
        out[3, k], out[4, k], out[5, k] = sg * zx, sg * zy, sg * zz


def jacobian(axes_deg, tool_mm=None):
    """The geometric Jacobian of the flange (or the TCP) in $ROBROOT: ``(..., 6)`` deg -> ``(..., 6, 6)``.

    Rows vx, vy, vz (mm per rad) and wx, wy, wz (rad per rad); columns A1..A6 in the controller's
    signs, so ``J @ np.radians(axis_speeds_deg_s)`` is the twist in mm/s and rad/s. ``tool_mm``
    is the TCP in the flange frame, X, Y, Z in mm (A, B, C in deg may follow; they turn the
    tool frame but do not move its origin, so they do not change J).

    >>> J = jacobian([0, 0, 0, 0, 0, 0])           # stretched out forward, A3 = 0 < phi
    >>> float(J[2, 1].round(3))                   # A2 lowers the flange: -(1515 - 180) mm/rad
    -1335.0
    >>> float(jacobian([0, 0, 0, 0, 0, 0], tool_mm=[0, 0, 100])[1, 5].round(3))   # A6 swings a 100 mm offset
    100.0
    """
    axes = np.asarray(axes_deg, dtype=float)
    if axes.ndim == 0 or axes.shape[-1] != 6:
        raise ValueError(f"jacobian: expected the 6 axes A1..A6 (deg) in the last dimension, got shape {axes.shape}")
    tool = _tool_vector(tool_mm)
    flat = axes.reshape(-1, 6)
    if not np.isfinite(flat).all():
        row, col = np.argwhere(~np.isfinite(flat))[0]
        raise ValueError(f"jacobian: A{col + 1} of row {row} is {flat[row, col]}, not a finite angle")
    n = flat.shape[0]
    rows = np.ascontiguousarray(flat.T)
    out = np.empty((6, 6, n))
    for sl in kuka._blocks(n):
        _block(rows[:, sl], tool, out[:, :, sl])
    return out.transpose(2, 0, 1).reshape(axes.shape[:-1] + (6, 6))


def _scaled(axes_deg, tool_mm, length_mm):
    J = np.array(jacobian(axes_deg, tool_mm))
    J[..., :3, :] /= length_mm
    return J


def manipulability(axes_deg, tool_mm=None):
    """Yoshikawa's manipulability sqrt(det(J J^T)) = |det J| of the 6x6 Jacobian, in mm^3 per rad^3.

    The three linear rows are in mm per rad and the three angular rows in rad per rad, so the
    determinant is in mm^3 per rad^3 (a radian being a ratio, mm^3). Zero at the singularities
    (values below 1e-6 mm^3, rounding noise against the 1e8 of a typical pose, are reported as
    0); it is proportional to the volume of the twists that axis speeds of unit norm reach, and
    equals :func:`jacobian_determinant`.

    >>> manipulability([0, -90, 90, 0, 0, 0])            # HOME: A5 = 0
    0.0
    >>> round(float(manipulability([0, -90, 80, 0, 30, 0])) / 1e6, 3)
    136.185
    """
    d = np.abs(np.linalg.det(jacobian(axes_deg, tool_mm)))
    return np.where(d < 1e-6, 0.0, d) if np.ndim(d) else (0.0 if d < 1e-6 else float(d))


def singular_values(axes_deg, tool_mm=None, length_mm=LENGTH_MM):
    """The six singular values of J with its linear rows in units of ``length_mm``, largest first."""
    return np.linalg.svd(_scaled(axes_deg, tool_mm, length_mm), compute_uv=False)


def condition_number(axes_deg, tool_mm=None, length_mm=LENGTH_MM):
    """sigma_max / sigma_min of the dimensionless Jacobian (linear rows / ``length_mm``): inf at a singularity.

    >>> float(condition_number([0, -90, 80, 0, 30, 0])).__round__(2)
    9.89
    """
    s = singular_values(axes_deg, tool_mm, length_mm)
    small = s[..., -1] <= 1e-12 * s[..., 0]
    with np.errstate(divide="ignore"):
        return np.where(small, np.inf, s[..., 0] / np.where(small, 1.0, s[..., -1]))


def singular_directions(axes_deg, tool_mm=None, length_mm=LENGTH_MM):
    """What is lost near a singularity: ``(sigma_min, axis_direction, twist_direction)``.

    ``axis_direction`` (..., 6) is the unit vector of axis speeds that moves the flange least
    (the null space of J at the singularity): at A5 = 0 it turns A4 and A6 against each other.
    ``twist_direction`` (..., 6) is the twist (vx, vy, vz / ``length_mm``, wx, wy, wz, unit
    norm) that no axis speeds can produce there. Signs are chosen so that the first entry
    of ``axis_direction`` that is not zero (beyond 1e-9) is positive.

    >>> s, qd, tw = singular_directions([0, -90, 90, 0, 0, 0])
    >>> float(s) < 1e-12, (qd.round(3) + 0.0).tolist()
    (True, [0.0, 0.0, 0.0, 0.707, 0.0, -0.707])
    """
    U, S, Vt = np.linalg.svd(_scaled(axes_deg, tool_mm, length_mm))
    qd = Vt[..., -1, :]
    tw = U[..., :, -1]
    k = np.argmax(np.abs(qd) > 1e-9, axis=-1)[..., None]
    sg = np.where(np.take_along_axis(qd, k, -1) < 0, -1.0, 1.0)
    return S[..., -1], qd * sg, tw * sg


def singularity_measures(axes_deg):
    """How far axes are from each singularity: ``(..., 3)`` of A5 (deg), the wrist centre's
    distance from the A1 axis (mm) and A3 - phi (deg). Each is zero exactly at its singularity.

    >>> singularity_measures([0, -90, 90, 0, 0, 0]).round(3) + 0.0      # HOME: the wrist
    array([  0.   , 800.   ,  79.046])
    """
    axes = np.asarray(axes_deg, dtype=float)
    if axes.ndim == 0 or axes.shape[-1] != 6:
        raise ValueError(f"singularity_measures: expected 6 axes in the last dimension, got shape {axes.shape}")
    t2 = (axes[..., 1] + _OFFSET_DEG[1]) * (_SIGN[1] * _DEG)
    p = t2 - (axes[..., 2] + _OFFSET_DEG[2]) * (_SIGN[2] * _DEG)
    r = _A1 + _A2 * np.cos(t2) + _A3 * np.cos(p) + _B4 * np.sin(p)
    return np.stack([axes[..., 4], np.abs(r), axes[..., 2] - kuka.PHI_DEG], axis=-1)


def shoulder_singular_a3(a2_deg):
    """The A3 (deg) that puts the wrist centre on the A1 axis for a given A2, within Table 4.1.

    The wrist centre's radius a1 + a2 cos t2 + a3 cos p + b4 sin p is zero when
    sqrt(a3^2 + b4^2) sin(p + atan(a3/b4)) = -(a1 + a2 cos t2), p = t2 - t3 (eq. 4.8).
    Returns NaN where no A3 in range does it.

    >>> round(float(shoulder_singular_a3(-120.0)), 3)
    51.908
    """
    t2 = (np.asarray(a2_deg, dtype=float) + _OFFSET_DEG[1]) * (_SIGN[1] * _DEG)
    rho = np.hypot(_A3, _B4)
    s = -(_A1 + _A2 * np.cos(t2)) / rho
    gamma = np.arctan2(_A3, _B4)
    with np.errstate(invalid="ignore"):
        base = np.arcsin(s)
    best = np.full(np.shape(t2), np.nan)
    lo, hi = kuka.LIMITS[2]
    for p in (base - gamma, np.pi - base - gamma):
        a3 = np.degrees(t2 - p) * _SIGN[2] - _OFFSET_DEG[2]
        a3 = (a3 + 180.0) % 360.0 - 180.0
        ok = (a3 >= lo) & (a3 <= hi) & np.isnan(best)
        best = np.where(ok, a3, best)
    return best if best.ndim else float(best)


#: one pose on each singularity, A1..A6 in deg
SINGULAR_POSES = {
    "wrist": np.array([0.0, -90.0, 90.0, 0.0, 0.0, 0.0]),
    "shoulder": np.array([0.0, -120.0, shoulder_singular_a3(-120.0), 0.0, 45.0, 0.0]),
    "elbow": np.array([0.0, -60.0, kuka.PHI_DEG, 0.0, 45.0, 0.0]),
}


def joint_speeds(axes_deg, twist, tool_mm=None):
    """The axis speeds (deg/s) that give a twist (vx, vy, vz in mm/s, wx, wy, wz in deg/s): J^-1.

    Raises ``numpy.linalg.LinAlgError`` exactly at a singularity.

    >>> joint_speeds([0, -90, 80, 0, 30, 0], [0, 0, 100, 0, 0, 0]).round(2)[:3]
    array([  0.  ,   3.66, -13.37])
    """
    twist = np.asarray(twist, dtype=float)
    rhs = np.concatenate([twist[..., :3], np.radians(twist[..., 3:])], axis=-1)
    J = jacobian(axes_deg, tool_mm)
    return np.degrees(np.linalg.solve(J, np.broadcast_to(rhs, J.shape[:-1])[..., None])[..., 0]) + 0.0


def tcp_speed_limits(axes_deg, direction, vmax_deg_s=kuka.VMAX, tool_mm=None):
    """The TCP speed (mm/s) along ``direction`` (orientation held) that each axis's speed limit allows.

    Moving at 1 mm/s along the unit vector ``direction`` needs the axis speeds
    qd = J^-1 (d, 0); axis i reaches its limit at ``vmax_deg_s[i] / |qd_i|``. The smallest
    of the six is the fastest the TCP can go there; it falls to zero towards a singularity
    that takes away this direction. An axis that does not move gives inf.

    >>> lim = tcp_speed_limits([0, -90, 80, 0, 30, 0], [0, 0, 1])
    >>> int(lim.argmin()), round(float(lim.min()))      # A3 sets the limit going up
    (2, 2318)
    """
    d = np.asarray(direction, dtype=float)
    n = np.linalg.norm(d, axis=-1, keepdims=True)
    if np.any(n == 0) or d.shape[-1] != 3:
        raise ValueError(f"tcp_speed_limits: direction must be a non-zero x, y, z vector, got {direction!r}")
    twist = np.concatenate([d / n, np.zeros(d.shape[:-1] + (3,))], axis=-1)
    qd = np.abs(joint_speeds(axes_deg, twist, tool_mm))      # deg/s per mm/s
    with np.errstate(divide="ignore"):
        return np.where(qd < 1e-12, np.inf, np.asarray(vmax_deg_s, dtype=float) / np.where(qd < 1e-12, 1.0, qd))


# ---------------------------------------------------------------------------------------------
# Modern Robotics' space and body Jacobians (MR 3.3.2, 5.1.1, 5.1.2)

def _skew(p):
    p = np.asarray(p, dtype=float)
    out = np.zeros(p.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2], out[..., 1, 2] = -p[..., 2], p[..., 1], -p[..., 0]
    out[..., 1, 0], out[..., 2, 0], out[..., 2, 1] = p[..., 2], -p[..., 1], p[..., 0]
    return out


def adjoint(T):
    """The adjoint [Ad_T] of a 4x4 transform (mm), MR (3.83): ``(..., 4, 4)`` -> ``(..., 6, 6)``.

    It maps a twist (w, v) written in frame b to the same twist written in frame a, for
    T = T_ab: [[R, 0], [[p] R, R]] with [p] the skew matrix of the origin p (mm).

    >>> T = np.eye(4); T[:3, 3] = [100.0, 0, 0]
    >>> (adjoint(T) @ [0, 0, 1, 0, 0, 0]).round(3).tolist()   # a turn about z of b, 100 mm along x
    [0.0, 0.0, 1.0, 0.0, -100.0, 0.0]
    """
    T = np.asarray(T, dtype=float)
    R, p = T[..., :3, :3], T[..., :3, 3]
    out = np.zeros(T.shape[:-2] + (6, 6))
    out[..., :3, :3] = R
    out[..., 3:, 3:] = R
    out[..., 3:, :3] = _skew(p) @ R
    return out


def space_jacobian(axes_deg):
    """Modern Robotics' space Jacobian J_s (MR 5.1.1) of the flange: ``(..., 6)`` deg -> ``(..., 6, 6)``.

    Rows (wx, wy, wz, vx, vy, vz): the angular velocity first, then v_s, the velocity (mm/s per
    rad/s) of the point of the flange's body that is at the BASE origin at this instant, not the
    flange's origin. From the geometric Jacobian J = (v_p; w) at the flange origin p:
    v_s = v_p - w x p = v_p + p x w, so J_s = [[0, I], [I, [p]]] J. Column i is the screw of axis
    i, (z_i, -z_i x q_i) for a point q_i on it (MR (5.11)).

    >>> Js = space_jacobian([0, -90, 90, 0, 0, 0])
    >>> Js[:, 0].round(3).tolist()                  # A1 about -z through the origin: no v_s
    [0.0, 0.0, -1.0, 0.0, 0.0, 0.0]
    """
    J = np.asarray(jacobian(axes_deg))
    p = kuka.forward_matrix(axes_deg)[..., :3, 3]
    Js = np.empty_like(J)
    Js[..., :3, :] = J[..., 3:, :]
    Js[..., 3:, :] = J[..., :3, :] + _skew(p) @ J[..., 3:, :]
    return Js


def body_jacobian(axes_deg):
    """Modern Robotics' body Jacobian J_b (MR 5.1.2) of the flange: J_b = [Ad_{T_sb^-1}] J_s.

    Rows (wx, wy, wz, vx, vy, vz) in the FLANGE frame: the flange's angular velocity and the
    velocity of its origin (mm/s per rad/s), both written in the flange's own axes; so J_b is
    the geometric Jacobian with its two halves swapped and turned by R^T.

    >>> Jb = body_jacobian([0, -90, 90, 0, 0, 0])
    >>> (Jb[:, 4].round(3) + 0.0).tolist()                 # A5 at HOME: a turn about the flange's y, b6 = 115 mm
    [0.0, 1.0, 0.0, 0.0, 0.0, -115.0]
    """
    T = kuka.forward_matrix(axes_deg)
    return adjoint(np.linalg.inv(T)) @ space_jacobian(axes_deg)


# ---------------------------------------------------------------------------------------------
# The analytic Jacobian of the controller's X, Y, Z, A, B, C

def abc_rate_matrix(abc_deg):
    """E(A, B, C) with w = E (A', B', C'): the angular velocity (rad/s) of R = Rz(A) Ry(B) Rx(C).

    Its columns are the axes the three turns are about: z, Rz(A) y and Rz(A) Ry(B) x; its
    determinant is cos B, so the rates are lost at B = +-90 deg, the representation
    singularity (the arm itself may be nowhere near a singularity there).

    >>> (abc_rate_matrix([0, 0, 0]).round(3) + 0.0).tolist()
    [[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]
    """
    a, b, _ = np.moveaxis(np.radians(np.asarray(abc_deg, dtype=float)), -1, 0)
    ca, sa, cb, sb = np.cos(a), np.sin(a), np.cos(b), np.sin(b)
    E = np.zeros(np.shape(a) + (3, 3))
    E[..., 2, 0] = 1.0
    E[..., 0, 1], E[..., 1, 1] = -sa, ca
    E[..., 0, 2], E[..., 1, 2], E[..., 2, 2] = ca * cb, sa * cb, -sb
    return E


def analytic_jacobian(axes_deg, tool_mm=None):
    """The analytic Jacobian: the rates of X, Y, Z (mm/rad) and A, B, C (rad/rad) of the flange (TCP).

    J_a = blockdiag(I, E^-1) J with E of :func:`abc_rate_matrix` at the pose's A, B, C; the rows
    are the derivatives of ``kuka.forward(axes)`` by the axes in radians. Raises
    ``numpy.linalg.LinAlgError`` at B = +-90 deg, where E is singular.

    >>> Ja = analytic_jacobian([0, -90, 80, 0, 30, 0])
    >>> float(Ja[4, 4].round(3))      # B = 20 deg at this pose, and A5 turns it one for one
    1.0
    """
    J = np.asarray(jacobian(axes_deg, tool_mm))
    tool = None if tool_mm is None else np.r_[np.asarray(tool_mm, float)[:3], np.zeros(3)]
    abc = kuka.forward(axes_deg, tool=tool)[..., 3:]
    Ja = J.copy()
    Ja[..., 3:, :] = np.linalg.solve(abc_rate_matrix(abc), J[..., 3:, :])
    return Ja


# ---------------------------------------------------------------------------------------------
# |det J| in closed form, the ellipsoids, statics

#: sqrt(a3^2 + b4^2) = 631.5 mm, the distance from the A3 axis to the wrist centre
RHO_MM = float(np.hypot(_A3, _B4))


def jacobian_determinant(axes_deg):
    """|det J| in closed form (mm^3 per rad^3): a2 rho r_w |sin(A3 - phi)| |sin A5|.

    a2 = 600 mm is the upper arm, rho = :data:`RHO_MM` the distance from the A3 axis to the
    wrist centre, r_w the wrist centre's distance from the A1 axis. Each factor is one
    singularity: the shoulder (r_w = 0), the elbow (A3 = phi) and the wrist (A5 = 0).
    :func:`kr5lib.symbolic.kr5_arc_jacobian_determinant` derives it; it equals
    :func:`manipulability`.

    >>> round(float(jacobian_determinant([0, -90, 80, 0, 30, 0])) / 1e6, 3)
    136.185
    """
    m = singularity_measures(axes_deg)
    axes = np.asarray(axes_deg, dtype=float)
    return _A2 * RHO_MM * m[..., 1] * np.abs(np.sin(np.radians(m[..., 2]))) * np.abs(np.sin(np.radians(axes[..., 4])))


def _held_orientation_map(axes_deg, tool_mm):
    """K = the first three columns of J^-1 (rad per mm): the axis speeds per TCP velocity with w = 0."""
    return np.linalg.inv(np.asarray(jacobian(axes_deg, tool_mm)))[..., :, :3]


def velocity_ellipsoid(axes_deg, tool_mm=None):
    """The TCP velocities with the orientation held that axis speeds of norm 1 rad/s reach: ``(semi_axes_mm, directions)``.

    A LIN holds the orientation, so its axis speeds are qd = K v with K the first three columns
    of J^-1; |qd| <= 1 is the ellipsoid v^T K^T K v <= 1. Its semi-axes (mm/s per rad/s, largest
    first) are 1 / sigma_i(K), and the columns of ``directions`` (3x3) their unit vectors in
    $ROBROOT. A semi-axis falls to zero towards a singularity that takes that direction away
    (``numpy.linalg.LinAlgError`` exactly on one).

    >>> s, d = velocity_ellipsoid([0, -90, 80, 0, 30, 0])
    >>> s.round(1).tolist()
    [717.8, 284.6, 265.4]
    """
    _, S, Vt = np.linalg.svd(_held_orientation_map(axes_deg, tool_mm))      # |K v| = S_i along row i of Vt
    return 1.0 / S[..., ::-1], np.swapaxes(Vt[..., ::-1, :], -1, -2)


def force_ellipsoid(axes_deg, tool_mm=None):
    """The forces (N) the TCP delivers along a held orientation with axis torques of norm 1 N m.

    Power balance, tau . qd = f . v with qd = K v, gives f = K^T tau: the ellipsoid of the forces
    has the directions of :func:`velocity_ellipsoid` and the semi-axes 1000 / s (s in mm/s per
    rad/s), smallest first: where the arm moves fast it pushes weakly, and along a direction it
    is losing it holds ever larger forces.

    >>> f, d = force_ellipsoid([0, -90, 80, 0, 30, 0])
    >>> f.round(3).tolist()
    [1.393, 3.513, 3.768]
    """
    s, V = velocity_ellipsoid(axes_deg, tool_mm)
    return 1000.0 / s, V


def static_torques(axes_deg, wrench, tool_mm=None):
    """tau = J^T F (N m): the axis torques with which the arm applies the wrench F at the TCP (MR 5.2).

    ``wrench`` is (fx, fy, fz) in N, optionally followed by (mx, my, mz) in N m, in $ROBROOT,
    the wrench the TCP exerts on what it touches (or on a payload it holds up). The linear rows
    of J are taken in m per rad, so that N times m gives N m.

    >>> tau = static_torques([0, -90, 90, 0, 0, 0], [0, 0, 49.05])   # hold 5 kg at the flange
    >>> tau.round(2).tolist()
    [0.0, -36.05, -36.05, 0.0, -5.64, 0.0]
    """
    F = np.asarray(wrench, dtype=float)
    if F.shape[-1] == 3:
        F = np.concatenate([F, np.zeros(F.shape[:-1] + (3,))], axis=-1)
    if F.shape[-1] != 6 or not np.all(np.isfinite(F)):
        raise ValueError(f"static_torques: the wrench must be fx, fy, fz (N)[, mx, my, mz (N m)], got {wrench!r}")
    J = np.array(jacobian(axes_deg, tool_mm))
    J[..., :3, :] /= 1000.0
    return np.einsum("...ji,...j->...i", J, F) + 0.0


def zero_torque_wrench(axes_deg, tool_mm=None):
    """The wrench F (N, N m) at the TCP that needs no torque at all, J^T F = 0, scaled to |f| + |m| = 1.

    It exists only at a singularity (elsewhere J^T has no null space and this returns the wrench
    that needs the least torque, with ``sigma`` its torque per unit wrench). Unlike the "lost
    twist" of :func:`singular_directions`, it does not depend on a length scale: J^T F = 0
    holds or not whatever the units. Returns ``(sigma, F)``.

    >>> s, F = zero_torque_wrench([0, -90, 90, 0, 0, 0])
    >>> float(s) < 1e-9
    True
    """
    J = np.array(jacobian(axes_deg, tool_mm))
    J[..., :3, :] /= 1000.0
    U, S, Vt = np.linalg.svd(np.swapaxes(J, -1, -2))
    F = Vt[..., -1, :]
    F = F / (np.linalg.norm(F[..., :3], axis=-1) + np.linalg.norm(F[..., 3:], axis=-1))[..., None]
    sg = np.where(np.sum(F[..., :3], axis=-1) + 1e-3 * np.sum(F[..., 3:], axis=-1) < 0, -1.0, 1.0)
    return S[..., -1], F * sg[..., None]


def wrench_axis(wrench, at_mm=(0.0, 0.0, 0.0)):
    """The screw axis of a wrench (f in N, m in N m about the point ``at_mm``): ``(point_mm, direction, pitch_mm)``.

    Every wrench is a force f along a line plus a moment h f along the same line (Poinsot);
    the line passes through ``point_mm`` = at + f x m / |f|^2 (the point of it nearest ``at``),
    and h = f . m / |f|^2 is its pitch, in mm. A pure force has pitch 0. The wrenches of
    :func:`static_torques` and :func:`zero_torque_wrench` have their moment about the TCP.

    >>> p, d, h = wrench_axis([0, 0, 1, 0, -0.5, 0])     # 1 N up, 0.5 N m about -y: a force at x = 500 mm
    >>> (p.round(3) + 0.0).tolist(), d.tolist(), round(float(h), 9)
    ([500.0, 0.0, 0.0], [0.0, 0.0, 1.0], 0.0)
    """
    F = np.asarray(wrench, dtype=float)
    f, m = F[:3], F[3:]
    ff = float(f @ f)
    if ff < 1e-24:
        raise ValueError("wrench_axis: a pure moment (no force) has no axis")
    return np.asarray(at_mm, float) + 1000.0 * np.cross(f, m) / ff, f / np.sqrt(ff), 1000.0 * float(f @ m) / ff


# ---------------------------------------------------------------------------------------------
# Resolved-rate motion control (MR 6.3, RVC 8.2)

class ResolvedRate:
    """The result of :func:`resolved_rate`: times (s), axes (deg), axis speeds (deg/s), the TCP's
    distance from the path (mm) and its orientation error (deg) at every step."""

    def __init__(self, t, axes_deg, speeds_deg_s, path_error_mm, turn_error_deg):
        self.t, self.axes_deg, self.speeds_deg_s = t, axes_deg, speeds_deg_s
        self.path_error_mm, self.turn_error_deg = path_error_mm, turn_error_deg


def _rotvec(R):
    """The rotation vector (rad) of R (axis times angle), for angles below pi."""
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / 2.0
    s = np.linalg.norm(w)
    c = (np.trace(R) - 1.0) / 2.0
    ang = np.arctan2(s, c)
    return w * (ang / s) if s > 1e-12 else w


def resolved_rate(axes_deg, end_pose, duration_s, dt_s=0.012, damping_mm=0.0, gain_per_s=20.0):
    """Drive the flange along the straight line to ``end_pose`` (X, Y, Z mm, A, B, C deg) by resolved rates.

    At every step (12 ms, the controller's interpolation cycle) the twist along the line
    (constant speed, the orientation turned at a constant rate about one axis), plus
    ``gain_per_s`` times the pose error, is turned into axis speeds and integrated:

    * ``damping_mm`` = 0: qd = J^-1 xi (the pure inverse; it needs unbounded A4, A6 speeds at
      A5 = 0);
    * ``damping_mm`` = lambda > 0: damped least squares, qd = J^T (J J^T + lambda^2 I)^-1 xi with
      the linear rows of J and xi in units of 1000 mm (:data:`LENGTH_MM`): the speeds stay
      bounded near a singularity, at the cost of an error in the twist there.

    >>> r = resolved_rate([0, -90, 80, 0, 30, 0], kuka.forward([0, -80, 80, 0, 30, 0]), 1.0)
    >>> float(np.abs(r.path_error_mm).max()) < 0.1
    True
    """
    q = np.asarray(axes_deg, dtype=float).copy()
    end = np.asarray(end_pose, dtype=float)
    T0, T1 = kuka.forward_matrix(q), kuka.pose_to_matrix(end)
    p0, p1 = T0[:3, 3], T1[:3, 3]
    turn = _rotvec(T0[:3, :3].T @ T1[:3, :3])               # in the start frame
    n = int(round(duration_s / dt_s))
    t = np.arange(n + 1) * dt_s
    lam = damping_mm / LENGTH_MM
    Q, QD, E, W = np.empty((n + 1, 6)), np.zeros((n + 1, 6)), np.zeros(n + 1), np.zeros(n + 1)
    Q[0] = q

    def frame(s):
        ang = np.linalg.norm(turn) * s
        if ang > 0:
            k = turn / np.linalg.norm(turn)
            K = _skew(k)
            R = np.eye(3) + np.sin(ang) * K + (1 - np.cos(ang)) * K @ K
        else:
            R = np.eye(3)
        return p0 + s * (p1 - p0), T0[:3, :3] @ R

    v = (p1 - p0) / duration_s
    for k in range(n):
        p_ref, R_ref = frame(min((k + 1) / n, 1.0))
        w_ff = T0[:3, :3] @ turn / duration_s
        T = kuka.forward_matrix(q)
        e_p = p_ref - T[:3, 3]
        e_w = _rotvec(R_ref @ T[:3, :3].T)
        xi = np.r_[v + gain_per_s * e_p, w_ff + gain_per_s * e_w]
        J = np.array(jacobian(q))
        J[:3] /= LENGTH_MM
        xi[:3] /= LENGTH_MM
        if lam > 0:
            qd = J.T @ np.linalg.solve(J @ J.T + lam ** 2 * np.eye(6), xi)
        else:
            qd = np.linalg.solve(J, xi)
        q = q + np.degrees(qd) * dt_s
        Q[k + 1], QD[k] = q, np.degrees(qd)
        T = kuka.forward_matrix(q)
        p_now, R_now = frame(min((k + 1) / n, 1.0))
        d = T[:3, 3] - p0
        u = (p1 - p0) / max(np.linalg.norm(p1 - p0), 1e-12)
        E[k + 1] = np.linalg.norm(d - (d @ u) * u)
        W[k + 1] = np.degrees(np.linalg.norm(_rotvec(R_now @ T[:3, :3].T)))
    QD[n] = QD[n - 1]
    return ResolvedRate(t, Q, QD, E, W)

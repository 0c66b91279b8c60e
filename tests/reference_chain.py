"""The reference kinematic chain of reference/kr5-arc.md, written out from its numbers.

Independent of kr5lib on purpose: the tests hold kr5lib's DH model, its closed forms and
pinocchio against this chain of URDF-style joints (translate, roll-pitch-yaw, rotate about z).
"""
import numpy as np

PI = np.pi
# (origin xyz in m, rpy in rad) for A1..A6, then the fixed FLANGE
JOINTS = [
    ((0.0, 0.0, 0.400), (PI, 0.0, 0.0)),
    ((0.180, 0.0, 0.0), (PI / 2, 0.0, 0.0)),
    ((0.600, 0.0, 0.0), (0.0, 0.0, 0.0)),
    ((0.0, -0.120, 0.0), (0.0, -PI / 2, 0.0)),
    ((0.0, 0.0, -0.620), (0.0, PI / 2, 0.0)),
    ((0.0, 0.0, 0.0), (0.0, -PI / 2, 0.0)),
]
FLANGE = ((0.0, 0.0, -0.115), (0.0, PI / 2, -PI / 2))


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _origin(xyz, rpy):
    T = np.eye(4)
    T[:3, :3] = _rz(rpy[2]) @ _ry(rpy[1]) @ _rx(rpy[0])
    T[:3, 3] = xyz
    return T


def flange(axes_deg):
    """The flange frame (4x4, metres) for one set of KUKA axis angles in degrees."""
    T = np.eye(4)
    for (xyz, rpy), q in zip(JOINTS, np.radians(axes_deg)):
        Rq = np.eye(4)
        Rq[:3, :3] = _rz(q)
        T = T @ _origin(xyz, rpy) @ Rq
    return T @ _origin(*FLANGE)

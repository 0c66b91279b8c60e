"""Denavit-Hartenberg transforms and serial chains (seed 2.1-2.2, eq. 2.1).

The seed uses the standard DH convention: link frame i follows frame i-1 by

    T_{i-1}^{i} = Rz(theta_i) Tz(b_i) Tx(a_i) Rx(alpha_i)                    (eq. 2.1)

with joint offset b, joint angle theta, link length a and twist alpha. Lengths are in
metres and angles in radians inside this module; the controller's degrees and millimetres
live in :mod:`kr5lib.kuka`.

>>> import numpy as np
>>> T = dh_transform(np.pi / 2, 0.4, 0.18, np.pi / 2)
>>> np.round(T[:3, 3], 3)
array([0.  , 0.18, 0.4 ])
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["dh_transform", "DHChain", "KR5_ARC", "KR5_ARC_SEED", "planar_2r", "PLANAR_2R"]


def dh_transform(theta, b, a, alpha):
    """The 4x4 homogeneous transform of one DH row, eq. 2.1, batched over leading dimensions.

    All four arguments broadcast against each other; the result has shape ``(..., 4, 4)``.

    >>> dh_transform(0.0, 0.0, 1.0, 0.0)[:3, 3]
    array([1., 0., 0.])
    """
    theta, b, a, alpha = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (theta, b, a, alpha)))
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    T = np.zeros(theta.shape + (4, 4))
    T[..., 0, 0] = ct
    T[..., 0, 1] = -st * ca
    T[..., 0, 2] = st * sa
    T[..., 0, 3] = a * ct
    T[..., 1, 0] = st
    T[..., 1, 1] = ct * ca
    T[..., 1, 2] = -ct * sa
    T[..., 1, 3] = a * st
    T[..., 2, 1] = sa
    T[..., 2, 2] = ca
    T[..., 2, 3] = b
    T[..., 3, 3] = 1.0
    return T


@dataclass(frozen=True)
class DHChain:
    """A serial chain of revolute joints given by its DH table (one row per joint).

    ``b``, ``a`` in metres and ``alpha`` in radians, as in seed Table 2.1; the joint angles
    theta are the variables. ``frames(theta)`` multiplies the rows out as the recursion
    T_0^i = T_0^{i-1} T_{i-1}^i of seed 2.2.

    >>> chain = planar_2r(1.0, 0.5)
    >>> chain.forward([0.0, np.pi / 2])[:2, 3].round(6)
    array([1. , 0.5])
    """

    b: tuple
    a: tuple
    alpha: tuple
    name: str = "chain"

    @property
    def n(self) -> int:
        return len(self.b)

    def table(self):
        """The DH table as an ``(n, 3)`` array of columns b (m), a (m), alpha (deg)."""
        return np.column_stack([self.b, self.a, np.degrees(self.alpha)])

    def link_transforms(self, theta):
        """The n link transforms T_{i-1}^i, shape ``(..., n, 4, 4)``, for joint angles ``(..., n)`` rad."""
        theta = np.asarray(theta, dtype=float)
        if theta.shape[-1:] != (self.n,):
            raise ValueError(f"{self.name}: expected {self.n} joint angles in the last dimension, got shape {theta.shape}")
        return dh_transform(theta, np.asarray(self.b), np.asarray(self.a), np.asarray(self.alpha))

    def frames(self, theta):
        """Every link frame in the base frame: ``(..., n + 1, 4, 4)``, frame 0 being the identity."""
        links = self.link_transforms(theta)
        out = np.empty(links.shape[:-3] + (self.n + 1, 4, 4))
        out[..., 0, :, :] = np.eye(4)
        for i in range(self.n):
            out[..., i + 1, :, :] = out[..., i, :, :] @ links[..., i, :, :]
        return out

    def forward(self, theta):
        """The last frame T_0^n, ``(..., 4, 4)``."""
        return self.frames(theta)[..., -1, :, :]

    def with_alpha(self, i: int, alpha_rad: float, name: str | None = None) -> "DHChain":
        """A copy with the twist of joint ``i`` (1-based, as in the seed's table) replaced."""
        alpha = list(self.alpha)
        alpha[i - 1] = float(alpha_rad)
        return DHChain(self.b, self.a, tuple(alpha), name or self.name)


_DEG = np.pi / 180.0

#: Seed Table 2.1 exactly as printed: alpha5 = +90 deg (the typo; see ``KR5_ARC``).
KR5_ARC_SEED = DHChain(
    b=(0.400, 0.135, 0.135, 0.620, 0.0, 0.115),
    a=(0.180, 0.600, 0.120, 0.0, 0.0, 0.0),
    alpha=tuple(v * _DEG for v in (90.0, 180.0, -90.0, 90.0, 90.0, 0.0)),
    name="KR 5 arc, seed Table 2.1 as printed",
)

#: The KR 5 arc with alpha5 = -90 deg. With the angle map of seed Table 4.2 this chain puts
#: the flange where the controller shows it (X 915 mm at HOME); the printed +90 deg turns the
#: last axis back into the forearm (X 685 mm). Seed eq. 4.11 is the wrist of this chain.
KR5_ARC = KR5_ARC_SEED.with_alpha(5, -90.0 * _DEG, name="KR 5 arc, seed Table 2.1 with alpha5 = -90 deg")


def planar_2r(l1: float = 1.0, l2: float = 1.0) -> DHChain:
    """The planar 2R arm of seed 4.1.1 as a DH chain: links l1, l2 in the x-y plane.

    Its frame 2 origin is (x, y) of eq. 4.1-4.2.
    """
    return DHChain(b=(0.0, 0.0), a=(float(l1), float(l2)), alpha=(0.0, 0.0), name=f"planar 2R ({l1}, {l2})")


#: The 2R arm used in the course's examples (link lengths 1.0 m and 0.6 m).
PLANAR_2R = planar_2r(1.0, 0.6)

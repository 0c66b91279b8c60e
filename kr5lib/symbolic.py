"""The DH transforms of eq. 2.1 in sympy, multiplied out and simplified, for derivations.

Numbers of the KR 5 arc's table enter as exact rationals and the twists as exact angles, so
that cos(90 deg) is 0 and not 6e-17, and the products simplify to the closed forms that
the notebooks derive by hand. :func:`numeric` turns any of them into a numpy function;
the tests hold the results against :mod:`kr5lib.dh`.

>>> import sympy as sp
>>> t = sp.symbols("theta")
>>> dh_matrix(t, 0, 1, 0)[0, 3]
cos(theta)
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np
import sympy as sp

from .dh import KR5_ARC, DHChain

__all__ = ["dh_matrix", "chain_matrix", "joint_symbols", "kr5_arc", "planar_2r", "wrist_rotation", "numeric",
           "planar_2r_dynamics", "Dynamics2R", "christoffel_matrix", "kr5_arc_jacobian_determinant"]


def dh_matrix(theta, b, a, alpha):
    """The DH transform of eq. 2.1 as a sympy Matrix (any of the four may be symbols)."""
    ct, st, ca, sa = sp.cos(theta), sp.sin(theta), sp.cos(alpha), sp.sin(alpha)
    return sp.Matrix([
        [ct, -st * ca, st * sa, a * ct],
        [st, ct * ca, -ct * sa, a * st],
        [0, sa, ca, b],
        [0, 0, 0, 1],
    ])


def joint_symbols(n: int, name: str = "theta"):
    """``theta1 .. thetan`` as real sympy symbols."""
    return sp.symbols(f"{name}1:{n + 1}", real=True)


def _exact(value: float, unit=1):
    """A float of the DH table as an exact number: 0.135 -> 27/200, pi/2 -> pi/2."""
    return sp.nsimplify(value / unit, [sp.pi], rational=True) * unit


def chain_matrix(chain: DHChain, theta=None, upto: int | None = None, simplify: bool = True, start: int = 0):
    """T_start^upto, the product of DH rows start+1 .. upto with symbolic joint angles (seed 2.2).

    Defaults give T_0^n. Lengths become exact rationals and twists exact multiples of pi.
    """
    n = chain.n if upto is None else upto
    theta = joint_symbols(chain.n) if theta is None else theta
    T = sp.eye(4)
    for i in range(start, n):
        alpha = sp.nsimplify(chain.alpha[i] / np.pi, rational=True) * sp.pi
        T = T * dh_matrix(theta[i], _exact(chain.b[i]), _exact(chain.a[i]), alpha)
    return sp.simplify(T) if simplify else T


@lru_cache(maxsize=None)
def kr5_arc():
    """The KR 5 arc's T_0^6 (frame 6 of :data:`kr5lib.dh.KR5_ARC`) and its symbols theta1..6.

    Simplified in two halves, the arm T_0^3 and the wrist T_3^6 (eq. 4.11), whose product
    is then expanded: the same closed form as simplifying the whole product, ten times faster.
    """
    theta = joint_symbols(6)
    arm = chain_matrix(KR5_ARC, theta, upto=3)
    wrist = chain_matrix(KR5_ARC, theta, start=3)
    return (arm * wrist).applyfunc(sp.expand), theta


def wrist_rotation():
    """R_3^6 of the KR 5 arc (eq. 4.11), simplified, with its symbols theta4..theta6."""
    theta = joint_symbols(6)
    return chain_matrix(KR5_ARC, theta, start=3)[:3, :3], theta[3:]


def planar_2r():
    """x and y of the planar 2R arm's tip, eq. 4.1-4.2, with their symbols."""
    l1, l2 = sp.symbols("l1 l2", positive=True)
    t1, t2 = joint_symbols(2)
    T = dh_matrix(t1, 0, l1, 0) * dh_matrix(t2, 0, l2, 0)
    return sp.simplify(T[0, 3]), sp.simplify(T[1, 3]), (l1, l2, t1, t2)


class Dynamics2R:
    """The 2R arm's equations of motion tau = M(q) qdd + c(q, qd) + g(q) and their symbols.

    Attributes: ``tau`` (2x1), ``M`` (2x2), ``c`` (2x1, Coriolis and centrifugal), ``g``
    (2x1, gravity), the Lagrangian ``L``; symbols ``q`` (theta1, theta2), ``qd``, ``qdd`` and
    the parameters ``l1, r1, r2, m1, m2, I1, I2, grav``.
    """

    def __init__(self, **fields):
        self.__dict__.update(fields)

    @property
    def parameters(self):
        return (self.l1, self.r1, self.r2, self.m1, self.m2, self.I1, self.I2, self.grav)


@lru_cache(maxsize=None)
def planar_2r_dynamics():
    """The planar 2R arm of seed 4.1.1 in a vertical plane, its equations of motion by Lagrange.

    Link i has mass mi, its centre of mass ri along the link from joint i and inertia Ii about
    it; gravity grav points along -y. With the centres p1 = r1 (c1, s1) and
    p2 = l1 (c1, s1) + r2 (c12, s12),

        L = T - V,  T = 1/2 (m1 |p1'|^2 + I1 t1'^2 + m2 |p2'|^2 + I2 (t1' + t2')^2),
        V = grav (m1 p1_y + m2 p2_y),    tau_i = d/dt dL/dti' - dL/dti.

    >>> dyn = planar_2r_dynamics()
    >>> dyn.g[1]
    grav*m2*r2*cos(theta1 + theta2)
    >>> sp.factor(dyn.M[1, 1])
    I2 + m2*r2**2
    """
    t = sp.symbols("t", real=True)
    l1, r1, r2, m1, m2, I1, I2, grav = sp.symbols("l1 r1 r2 m1 m2 I1 I2 grav", positive=True)
    q = joint_symbols(2)
    qd = sp.symbols("thetadot1:3", real=True)
    qdd = sp.symbols("thetaddot1:3", real=True)
    f1, f2 = sp.Function("f1", real=True)(t), sp.Function("f2", real=True)(t)
    p1 = sp.Matrix([r1 * sp.cos(f1), r1 * sp.sin(f1)])
    p2 = sp.Matrix([l1 * sp.cos(f1) + r2 * sp.cos(f1 + f2), l1 * sp.sin(f1) + r2 * sp.sin(f1 + f2)])
    v1, v2 = p1.diff(t), p2.diff(t)

    def speed_squared(v):
        # |v|^2 with sin^2 + cos^2 and the angle-difference identity folded: what is left has
        # cos(theta2) and no other trigonometry, so the derivatives below need no simplifying
        return sp.expand(sp.trigsimp(sp.expand(v.dot(v))))

    T = (m1 * speed_squared(v1) + I1 * f1.diff(t) ** 2 + m2 * speed_squared(v2)
         + I2 * (f1.diff(t) + f2.diff(t)) ** 2) / 2
    V = grav * (m1 * p1[1] + m2 * p2[1])
    L = T - V
    # back from functions of time to plain symbols (the second derivatives first)
    subs = [(f1.diff(t, 2), qdd[0]), (f2.diff(t, 2), qdd[1]), (f1.diff(t), qd[0]), (f2.diff(t), qd[1]),
            (f1, q[0]), (f2, q[1])]
    tau = sp.Matrix([sp.expand((sp.diff(sp.diff(L, f.diff(t)), t) - sp.diff(L, f)).subs(subs)) for f in (f1, f2)])
    L = L.subs(subs)
    M = tau.jacobian(qdd).applyfunc(sp.simplify)
    g = tau.subs({qd[0]: 0, qd[1]: 0, qdd[0]: 0, qdd[1]: 0}).applyfunc(sp.simplify)
    c = (tau - M * sp.Matrix(qdd) - g).applyfunc(sp.simplify)
    return Dynamics2R(tau=tau, M=M, c=c, g=g, L=L, q=q, qd=qd, qdd=qdd,
                      l1=l1, r1=r1, r2=r2, m1=m1, m2=m2, I1=I1, I2=I2, grav=grav)


def christoffel_matrix(M, q, qd):
    """The Coriolis matrix C(q, qd) of a mass matrix M(q) by the Christoffel symbols of the first kind.

    c_ijk = (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) / 2 and C_ij = sum_k c_ijk qd_k, so that
    C qd is the Coriolis and centrifugal torque and Mdot - 2 C is skew-symmetric (the property
    that makes the Lyapunov argument of PD control work; Spong, Hutchinson and Vidyasagar 7.3).

    >>> dyn = planar_2r_dynamics()
    >>> C = christoffel_matrix(dyn.M, dyn.q, dyn.qd)
    >>> sp.simplify(C * sp.Matrix(dyn.qd) - dyn.c) == sp.zeros(2, 1)
    True
    """
    n = len(q)
    C = sp.zeros(n, n)
    for i in range(n):
        for j in range(n):
            C[i, j] = sum((sp.diff(M[i, j], q[k]) + sp.diff(M[i, k], q[j]) - sp.diff(M[j, k], q[i])) / 2 * qd[k]
                          for k in range(n))
    return C.applyfunc(sp.simplify)


@lru_cache(maxsize=None)
def kr5_arc_jacobian_determinant():
    """det J of the KR 5 arc as (arm, wrist, symbols): det J = arm * wrist in m^3 per rad^3, DH angles.

    For a wrist-partitioned arm, written at the wrist centre w, J is block-triangular: A1..A3
    move w, A4..A6 do not, so det J = det(dw/d(theta1..3)) * det(z3, z4, z5) (moving the point
    where the linear rows are taken does not change det J). ``arm`` is the first, ``wrist`` the
    second factor. The arm factor is -a2 rho r_w cos(theta3 - phi'), the wrist factor -sin theta5.

    >>> arm, wrist, theta = kr5_arc_jacobian_determinant()
    >>> wrist
    -sin(theta5)
    """
    theta = joint_symbols(6)
    # the products are left unsimplified: the determinant, written in sines and cosines of the single
    # angles (expand_trig) and factored, comes out as a polynomial times sin^2 + cos^2 factors, which
    # trigsimp folds; the same closed form as simplifying every product first, a fifth of the time
    w = chain_matrix(KR5_ARC, theta, upto=4, simplify=False)[:3, 3]     # the wrist centre, origin of frame 4 (m)
    det = w.jacobian(theta[:3]).det()
    arm = sp.factor(sp.trigsimp(sp.factor(sp.expand(sp.expand_trig(det)))))
    R36 = chain_matrix(KR5_ARC, theta, start=3, upto=5, simplify=False)  # frames 4 and 5 seen from frame 3
    R34 = chain_matrix(KR5_ARC, theta, start=3, upto=4, simplify=False)
    Z = sp.Matrix.hstack(sp.Matrix([0, 0, 1]), R34[:3, 2], R36[:3, 2])
    return arm, sp.simplify(Z.det()), theta


def numeric(expr, symbols):
    """A numpy function of ``symbols`` that evaluates ``expr`` (a scalar or a Matrix)."""
    return sp.lambdify(symbols, expr, modules="numpy")

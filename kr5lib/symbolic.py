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

__all__ = ["dh_matrix", "chain_matrix", "joint_symbols", "kr5_arc", "planar_2r", "wrist_rotation", "numeric"]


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


def numeric(expr, symbols):
    """A numpy function of ``symbols`` that evaluates ``expr`` (a scalar or a Matrix)."""
    return sp.lambdify(symbols, expr, modules="numpy")

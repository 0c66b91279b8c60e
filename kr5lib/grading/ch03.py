"""Graded tasks of chapter 03, inverse kinematics of the 2R arm (seed 4.1.1, eq. 4.3-4.4).

Expected values from :func:`kr5lib.ik.two_r`. Both elbow branches may come in either order.

>>> from kr5lib.grading.core import lookup
>>> lookup("03.two_r_ik").points
2
"""
import numpy as np

from kr5lib import ik
from kr5lib.grading.core import Mismatch, case_rng, graded, show, task
from kr5lib.grading.hints import angle_slips, name_slip

_L = [(1.0, 0.6), (0.5, 0.5), (0.6, 1.0)]


def _inside(n, seed):
    rng = case_rng(seed)
    out = []
    for l1, l2 in _L:
        r = rng.uniform(abs(l1 - l2) + 0.05, l1 + l2 - 0.05, n)
        phi = rng.uniform(-np.pi, np.pi, n)
        out += [(float(round(x, 4)), float(round(y, 4)), l1, l2) for x, y in zip(r * np.cos(phi), r * np.sin(phi))]
    return out


def _same_rows(call, got, expected, atol):
    """got and expected (2,) or (2, m) hold the same entries or rows, in either order (angles modulo 2 pi)."""
    try:
        g = np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        what = "numbers" if graded() else show(expected)
        raise Mismatch(f"{call} should be {what}, got {got!r}") from None
    if g.shape != expected.shape:
        raise Mismatch(f"{call} should have the shape {expected.shape}, got the shape {g.shape}: {show(g)}")
    for order in (g, g[::-1]):
        d = (order - expected + np.pi) % (2 * np.pi) - np.pi
        if np.all(np.abs(d) <= atol):
            return
    slips = angle_slips(expected, unit="rad", what="the angles")
    slip = name_slip(g, slips, 1e-6) or name_slip(g[::-1], slips, 1e-6)
    why = f": {slip}" if slip else ""
    if graded():
        raise Mismatch(f"{call} is wrong (in either order), got {show(g)}{why}")
    raise Mismatch(f"{call} should be (in either order) {show(expected)}, got {show(g)}{why}")


@task("03.elbow_angles", points=1, title="both elbow angles theta2 of eq. 4.3", forbid=("kr5lib.ik",))
def _check_elbow_angles(answer):
    for x, y, l1, l2 in _inside(2, 301):
        expected = ik.two_r(x, y, l1, l2)[:, 1]
        got = answer(x, y, l1, l2)
        try:
            got = np.asarray(got, dtype=float).reshape(2)         # two angles, as a list, tuple or array
        except (TypeError, ValueError):
            pass                                                  # _same_rows says what is wrong
        _same_rows(f"elbow_angles(x={x:g}, y={y:g}, l1={l1:g}, l2={l2:g})", got, expected, 1e-7)


@task("03.two_r_ik", points=2, title="both solutions (theta1, theta2) of the 2R arm, eq. 4.3-4.4",
      forbid=("kr5lib.ik",))
def _check_two_r_ik(answer):
    # the annulus's two rims, and points where l1 + l2 cos(theta2) < 0 (a plain arctan turns them round)
    edges = [(1.6, 0.0, 1.0, 0.6), (0.0, -0.4, 1.0, 0.6), (0.5, 0.2, 0.6, 1.0), (-0.3, -0.45, 0.6, 1.0)]
    for x, y, l1, l2 in _inside(3, 302) + edges:
        expected = ik.two_r(x, y, l1, l2)
        _same_rows(f"two_r_ik(x={x:g}, y={y:g}, l1={l1:g}, l2={l2:g})", answer(x, y, l1, l2), expected, 1e-7)


@task("03.reachable", points=1, title="is the point inside the reachable annulus?", forbid=("kr5lib.ik",))
def _check_reachable(answer):
    rng = case_rng(303)
    # both rims (reachable), just outside each, the hole when l2 > l1, and the centre when l1 = l2
    pts = [(1.6, 0.0, 1.0, 0.6), (0.4, 0.0, 1.0, 0.6), (0.0, 0.39, 1.0, 0.6), (1.2, 1.2, 1.0, 0.6), (0.0, 0.0, 0.5, 0.5),
           (0.0, -1.6, 0.6, 1.0), (-0.4, 0.0, 0.6, 1.0), (0.0, 0.2, 0.6, 1.0), (1.0, 1.25, 0.6, 1.0), (0.96, 1.28, 1.0, 0.6)]
    pts += [(float(x), float(y), 1.0, 0.6) for x, y in rng.uniform(-1.8, 1.8, (6, 2)).round(3)]
    for x, y, l1, l2 in pts:
        expected = bool(np.all(np.isfinite(ik.two_r(x, y, l1, l2, out_of_reach="nan"))))
        got = answer(x, y, l1, l2)
        if not isinstance(got, (bool, np.bool_)):
            raise Mismatch(f"reachable(x={x:g}, y={y:g}, l1={l1:g}, l2={l2:g}) should be True or False, got {got!r}")
        if bool(got) != expected:
            r = float(np.hypot(x, y))
            should = "is wrong" if graded() else f"should be {expected}"
            raise Mismatch(f"reachable(x={x:g}, y={y:g}, l1={l1:g}, l2={l2:g}) {should}, got {got!r} "
                           f"(the point is {r:.4g} from the first joint)")

"""Graded tasks of chapter 04, the wrist-partitioned 6R inverse kinematics (seed 2.4, 4.2.4).

Expected values from :mod:`kr5lib.kuka` and :mod:`kr5lib.ik`.

>>> from kr5lib.grading.core import lookup
>>> lookup("04.wrist_centre").points
2
"""
import numpy as np

from kr5lib import ik, kuka
from kr5lib.grading.core import Mismatch, expect_close, task


def _poses(n, seed):
    rng = np.random.default_rng(seed)
    axes = rng.uniform(np.maximum(kuka.LIMITS[:, 0], -150), np.minimum(kuka.LIMITS[:, 1], 150), (n, 6)).round(1)
    return [[915.0, 0.0, 1120.0, 0.0, 0.0, 0.0]] + kuka.forward(axes).round(3).tolist()


@task("04.rotation_abc", points=1, title="the rotation R = Rz(A) Ry(B) Rx(C) of eq. 4.7")
def _check_rotation_abc(answer):
    rng = np.random.default_rng(401)
    for a, b, c in [(0.0, 0.0, 0.0), (90.0, 0.0, 0.0), (0.0, 90.0, 0.0)] + rng.uniform(-180, 180, (3, 3)).round(1).tolist():
        expect_close(f"rotation_abc({a:g}, {b:g}, {c:g})", answer(a, b, c), kuka.abc_to_matrix([a, b, c]), atol=1e-9)


@task("04.wrist_centre", points=2, title="the wrist centre of a flange pose, eq. 4.8 for the KUKA flange")
def _check_wrist_centre(answer):
    for pose in _poses(4, 402):
        expected = ik.wrist_centre(kuka._as_dh_frame6(np.array(pose))) * 1000.0
        got = answer(list(pose))
        try:
            expect_close(f"wrist_centre({pose})", got, expected, atol=1e-6)
        except Mismatch as e:
            R = kuka.abc_to_matrix(pose[3:])
            along_z = np.asarray(pose[:3]) - 1000.0 * ik.B6 * R[:, 2]
            if np.shape(got) == (3,) and np.allclose(np.asarray(got, float), along_z, atol=1e-3):
                raise Mismatch(f"{e}: you stepped back along the flange's z axis, as eq. 4.8 does for DH frame 6; "
                               "the KUKA flange points along its x axis") from None
            raise


@task("04.status_turn", points=2, title="the status S and turn T of a set of axes")
def _check_status_turn(answer):
    rng = np.random.default_rng(403)
    cases = [kuka.HOME.tolist(), [0.0, -90.0, 90.0, 0.0, -30.0, -10.0], [170.0, -45.0, 5.0, 100.0, 20.0, -200.0]]
    cases += rng.uniform(np.maximum(kuka.LIMITS[:, 0], -170), np.minimum(kuka.LIMITS[:, 1], 170), (5, 6)).round(1).tolist()
    for axes in cases:
        expected = kuka.status_turn(axes)
        got = answer(list(axes))
        try:
            s, t = got
            ok = (int(s) == s and int(t) == t and (int(s), int(t)) == expected)
        except (TypeError, ValueError):
            raise Mismatch(f"status_turn({axes}) should be a pair (S, T) of integers, got {got!r}") from None
        if not ok:
            raise Mismatch(f"status_turn({axes}) should be (S, T) = {expected} "
                           f"(S 'B{expected[0]:03b}', T 'B{expected[1]:06b}'), got {got!r}")


@task("04.closest", points=1, title="the solution closest to the current axes")
def _check_closest(answer):
    rng = np.random.default_rng(404)
    checked = 0
    for pose in _poses(3, 405):
        sols = kuka.inverse(pose)
        if len(sols) < 2:
            continue
        checked += 1
        current = rng.uniform(-60, 60, 6).round(1)
        expected = kuka.closest(sols, current)
        got = answer(sols.copy(), current.copy())
        expect_close(f"closest(solutions, current={current.tolist()}) for the {len(sols)} solutions of pose {pose}",
                     got, expected, atol=1e-9)
    if checked < 3:       # the cases must test something, whatever kuka.inverse returns
        raise RuntimeError(f"04.closest: only {checked} of its poses have two or more solutions")

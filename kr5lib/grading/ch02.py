"""Graded tasks of chapter 02, forward kinematics (seed 2.2, eq. 2.1, 4.7, Table 4.2).

Expected values from :mod:`kr5lib.kuka` and :mod:`kr5lib.dh`.

>>> from kr5lib.grading.core import lookup
>>> lookup("02.flange_position").points
2
"""
import numpy as np

from kr5lib import dh, kuka
from kr5lib.grading.core import Mismatch, case_rng, expect_close, graded, show, task
from kr5lib.grading.hints import angle_slips, expect_close_or_slip, length_slips, name_slip


def _axes_cases(n, seed):
    rng = case_rng(seed)
    lo, hi = kuka.LIMITS[:, 0], kuka.LIMITS[:, 1]
    return [kuka.HOME.tolist()] + rng.uniform(np.maximum(lo, -170), np.minimum(hi, 170), (n, 6)).round(1).tolist()


@task("02.kuka_to_dh", points=1, title="controller axis angles to DH joint angles, Table 4.2", forbid=("kr5lib.kuka",))
def _check_kuka_to_dh(answer):
    for axes in _axes_cases(3, 201):
        expected = np.degrees(kuka.axes_to_dh(axes))
        expect_close_or_slip(f"kuka_to_dh({axes})", answer(list(axes)), expected, 1e-9,
                             angle_slips(expected, what="these DH angles"))


@task("02.flange_position", points=2, title="the flange position X, Y, Z of the KR 5 arc, eq. 2.1 and Table 4.2",
      forbid=("kr5lib.kuka",))
def _check_flange_position(answer):
    for axes in _axes_cases(4, 202):
        expected = kuka.forward(axes)[:3]
        got = answer(list(axes))
        try:
            expect_close(f"flange_position({axes})", got, expected, atol=1e-6)
        except Mismatch as e:
            literal = dh.KR5_ARC_SEED.forward(kuka.axes_to_dh(axes))[:3, 3] * 1000.0
            if np.shape(got) == (3,) and np.allclose(np.asarray(got, float), literal, atol=1e-3):
                raise Mismatch(f"{e}: that is where seed Table 2.1 as printed (alpha5 = +90 deg) puts the flange; "
                               "compare with the controller's HOME pose (X 915 mm)") from None
            slip = name_slip(got, length_slips(expected, what="X, Y and Z"), 1e-6)
            if slip:
                raise Mismatch(f"{e}: {slip}") from None
            raise


@task("02.abc_angles", points=2, title="the A, B, C angles of a rotation matrix, eq. 4.7 inverted",
      forbid=("kr5lib.kuka",))
def _check_abc_angles(answer):
    rng = case_rng(203)
    abc = [[0.0, 0.0, 0.0], [90.0, 0.0, 0.0], [0.0, 45.0, 0.0], [0.0, 0.0, -30.0]]
    abc += np.column_stack([rng.uniform(-170, 170, 4), rng.uniform(-80, 80, 4), rng.uniform(-170, 170, 4)]).round(1).tolist()
    for angles in abc:
        R = kuka.abc_to_matrix(angles)
        expected = kuka.matrix_to_abc(R)
        got = answer(R.copy())
        # when graded, R alone: the angles it is made of are the answer
        made = "" if graded() else f" = Rz({angles[0]:g}) Ry({angles[1]:g}) Rx({angles[2]:g})"
        expect_close_or_slip(f"abc_angles(R) for R{made} =\n{show(R)}\n",
                             got, expected, 1e-6, angle_slips(expected, what="A, B and C"), period=360.0)

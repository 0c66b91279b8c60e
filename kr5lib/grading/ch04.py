"""Graded tasks of chapter 04, the wrist-partitioned 6R inverse kinematics (seed 2.4, 4.2.4).

Expected values from :mod:`kr5lib.kuka` and :mod:`kr5lib.ik`. Besides the drawn cases every
checker has fixed ones on the boundaries its task names: the overhead area and A3 next to
phi for S and T, solutions that a Euclidean or a sum-of-times distance orders differently for
the closest one, and a tie in time.

>>> from kr5lib.grading.core import lookup
>>> lookup("04.wrist_centre").points
2
"""
import numpy as np

from kr5lib import dh, ik, kuka
from kr5lib.grading.core import Mismatch, case_rng, expect_close, graded, show, task
from kr5lib.grading.hints import angle_slips, cos_of_degrees, expect_close_or_slip, name_slip

#: What the chapter's text forbids in every task: the module that holds the answers.
_IK = ("kr5lib.ik",)


def _poses(n, seed):
    rng = case_rng(seed)
    axes = rng.uniform(np.maximum(kuka.LIMITS[:, 0], -150), np.minimum(kuka.LIMITS[:, 1], 150), (n, 6)).round(1)
    return [[915.0, 0.0, 1120.0, 0.0, 0.0, 0.0]] + kuka.forward(axes).round(3).tolist()


@task("04.rotation_abc", points=1, title="the rotation R = Rz(A) Ry(B) Rx(C) of eq. 4.7",
      forbid=_IK + ("kr5lib.kuka.abc_to_matrix", "kr5lib.kuka.pose_to_matrix", "kr5lib.kuka.frame_matrix"))
def _check_rotation_abc(answer):
    rng = case_rng(401)
    for a, b, c in [(0.0, 0.0, 0.0), (90.0, 0.0, 0.0), (0.0, 90.0, 0.0)] + rng.uniform(-180, 180, (3, 3)).round(1).tolist():
        expect_close_or_slip(f"rotation_abc({a:g}, {b:g}, {c:g})", answer(a, b, c), kuka.abc_to_matrix([a, b, c]),
                             1e-9, cos_of_degrees(lambda *abc: kuka.abc_to_matrix(abc), (a, b, c), what="A, B and C"))


@task("04.wrist_centre", points=2, title="the wrist centre of a flange pose, eq. 4.8 for the KUKA flange", forbid=_IK)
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


# S and T on their boundaries: overhead (wrist centre behind A1) with and without the other bits,
# A3 just above and just below phi = 10.954 deg (a rounded phi of 11 deg gets these wrong), A5 at
# 0 and just below, and every axis at 0 (not negative) or just below it.
_ST_CASES = [[0.0, -150.0, 90.0, 0.0, 30.0, 0.0], [0.0, -160.0, 60.0, 0.0, -20.0, 0.0],
             [45.0, -140.0, 120.0, 10.0, 40.0, -30.0], [-30.0, -170.0, 100.0, -20.0, -60.0, 90.0],
             [0.0, -60.0, 10.98, 0.0, 20.0, 0.0], [0.0, -60.0, 10.93, 0.0, 20.0, 0.0],
             [10.0, -70.0, 11.0, 0.0, -10.0, 0.0], [0.0, -90.0, 90.0, 0.0, 0.0, 0.0],
             [0.0, -90.0, 90.0, 0.0, -0.5, 0.0], [-0.5, -0.5, 90.0, -0.5, 5.0, -0.5]]


@task("04.status_turn", points=2, title="the status S and turn T of a set of axes",
      forbid=_IK + ("kr5lib.kuka.status_turn",))
def _check_status_turn(answer):
    rng = case_rng(403)
    cases = [kuka.HOME.tolist(), [0.0, -90.0, 90.0, 0.0, -30.0, -10.0], [170.0, -45.0, 5.0, 100.0, 20.0, -200.0]]
    cases += _ST_CASES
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
            raise Mismatch(f"status_turn({axes}): {_st_difference(expected, got)}")


def _st_difference(expected, got):
    """Which bits of S and T are wrong, in words (and, in the self-check, what they should be)."""
    names = ("the overhead bit (S bit 0)", "the elbow bit A3 >= phi (S bit 1)", "the wrist bit A5 < 0 (S bit 2)")
    try:
        s, t = int(got[0]), int(got[1])
    except (TypeError, ValueError, IndexError):
        return f"got {got!r}"
    wrong = [names[b] for b in range(3) if (s >> b & 1) != (expected[0] >> b & 1)]
    wrong += [f"T bit {b} (A{b + 1} < 0)" for b in range(6) if (t >> b & 1) != (expected[1] >> b & 1)]
    if s >> 3 or t >> 6 or s < 0 or t < 0:
        wrong.append("bits beyond S's three and T's six")
    what = f"got {got!r}: wrong " + ", ".join(wrong or ["value"])
    if not graded():
        what += f"; it should be (S, T) = {expected} (S 'B{expected[0]:03b}', T 'B{expected[1]:06b}')"
    return what


def _closest_cases(rng):
    """(solutions, current, what they are): fixed sets that tell the metrics apart, and real ones."""
    home = kuka.HOME
    fixed = [
        # A6 300 deg (0.27 s at 1128 deg/s) against A1 60 deg (0.31 s): Euclid and max-degrees pick A1
        np.array([home + [60.0, 0, 0, 0, 0, 0], home + [0, 0, 0, 0, 0, 300.0]]),
        # A1 and A2 30 deg each (0.16 s) against A1 35 deg alone (0.18 s): a sum of times picks the latter
        np.array([home + [35.0, 0, 0, 0, 0, 0], home + [30.0, 30.0, 0, 0, 0, 0]]),
        # the same time (A1 19.2 deg), the tie broken by the sum of squared differences
        np.array([home + [19.2, 10.0, 0, 0, 0, 0], home + [19.2, 0, 0, 0, 0, 0], home + [-30.0, 0, 0, 0, 0, 0]]),
    ]
    cases = [(sols, home.copy(), f"the solutions {sols.tolist()}") for sols in fixed]
    real = []
    for pose in _poses(8, 405):
        sols = kuka.inverse(pose)
        if len(sols) >= 2 and len(real) < 3:
            real.append((sols, rng.uniform(-60, 60, 6).round(1), f"the {len(sols)} solutions of pose {pose}"))
    if len(real) < 3:       # the cases must test something, whatever kuka.inverse returns
        raise RuntimeError(f"04.closest: only {len(real)} of 9 poses have two or more solutions")
    return cases + real


@task("04.closest", points=1, title="the solution closest to the current axes", forbid=_IK + ("kr5lib.kuka.closest",))
def _check_closest(answer):
    rng = case_rng(404)
    for sols, current, what in _closest_cases(rng):
        expected = kuka.closest(sols, current)
        got = answer(sols.copy(), current.copy())
        expect_close(f"closest(solutions, current={current.tolist()}) for {what}", got, expected, atol=1e-9)



# --- the 6R solution step by step (chapter 04): the arm and the wrist of one branch ---------------


def _should(expected):
    """'should be ... (deg), ' in the self-check; nothing of the answer when graded."""
    return "is wrong: " if graded() else f"should be {show(expected)} (deg), "


def _deg3(call, got):
    """The three angles the student returned, as floats, or a Mismatch that says what came back."""
    try:
        g = np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        raise Mismatch(f"{call} should return three angles in degrees, got {got!r}") from None
    if g.shape != (3,):
        raise Mismatch(f"{call} should return three angles in degrees (shape (3,)), got the shape {g.shape}: {show(g)}")
    return g


def _same_angles(a, b, atol):
    return bool(np.all(np.abs((np.asarray(a) - b + 180.0) % 360.0 - 180.0) <= atol))


def _arm_cases():
    """(wrist centre mm, shoulder, elbow): every branch of the arm, in front, overhead, stretched."""
    rng = case_rng(406)
    centres = [[800.0, 0.0, 1120.0],                                   # HOME
               [-250.0, 430.0, 900.0], [120.0, -80.0, 1500.0]]        # behind the base; above it
    axes = rng.uniform(kuka.LIMITS[:, 0] * 0.8, kuka.LIMITS[:, 1] * 0.8, (4, 6)).round(1)
    theta = kuka.axes_to_dh(axes)
    centres += (ik.wrist_centre(dh.KR5_ARC.forward(theta)) * 1000.0).round(3).tolist()
    cases = []
    for pw in centres:
        for shoulder in (0, 1):
            for elbow in (0, 1):
                try:
                    ik.arm_angles(np.array(pw) / 1000.0, shoulder, elbow)
                except ik.Unreachable:
                    continue
                cases.append((pw, shoulder, elbow))
    if {(s, e) for _, s, e in cases} != {(0, 0), (0, 1), (1, 0), (1, 1)}:
        raise RuntimeError("04.arm_angles: its cases must ask for every shoulder and elbow")
    return cases


@task("04.arm_angles", points=2,
      title="theta1, theta2, theta3 of one branch from the wrist centre (eq. 4.9, 4.3-4.4 with the offsets)",
      forbid=_IK)
def _check_arm_angles(answer):
    for pw, shoulder, elbow in _arm_cases():
        call = f"arm_angles({pw}, shoulder={shoulder}, elbow={elbow})"
        expected = np.degrees(ik.arm_angles(np.array(pw) / 1000.0, shoulder, elbow))
        got = _deg3(call, answer(list(pw), shoulder, elbow))
        if _same_angles(got, expected, 1e-6):
            continue
        for s in (0, 1):
            for e in (0, 1):
                try:
                    other = np.degrees(ik.arm_angles(np.array(pw) / 1000.0, s, e))
                except ik.Unreachable:
                    continue
                if (s, e) != (shoulder, elbow) and _same_angles(got, other, 1e-6):
                    raise Mismatch(f"{call} {_should(expected)}got {show(got)}: that is the branch "
                                   f"shoulder={s}, elbow={e}; check the signs that pick the branch")
        slip = name_slip(got, angle_slips(expected, what="theta1, theta2 and theta3"), 1e-6)
        if slip:
            raise Mismatch(f"{call} {_should(expected)}got {show(got)}: {slip}")
        raise Mismatch(f"{call} {_should(expected)}got {show(got)}; does your 2R arm start at the A2 "
                       "axis (180 mm out, 400 mm up) and reach the wrist centre with the 120 mm forearm offset?")


def _wrist_matrix(theta_deg):
    """R_3^6 of DH rows 4-6 for theta4..theta6 (deg), the product eq. 4.11 multiplies out."""
    R = np.eye(3)
    for i, t in zip((3, 4, 5), np.radians(theta_deg)):
        R = R @ dh.dh_transform(t, dh.KR5_ARC.b[i], dh.KR5_ARC.a[i], dh.KR5_ARC.alpha[i])[:3, :3]
    return R


def _wrist_cases():
    rng = case_rng(407)
    thetas = [[20.0, 30.0, 40.0], [-150.0, -75.0, 120.0], [170.0, 0.01, -35.0], [-60.0, -0.01, 80.0]]  # near the singularity
    thetas += rng.uniform([-180, -170, -180], [180, 170, 180], (4, 3)).round(2).tolist()
    return [(_wrist_matrix(t), flip) for t in thetas for flip in (0, 1)]


@task("04.wrist_angles", points=2, title="theta4, theta5, theta6 from R_3^6 (eq. 4.11, corrected), both wrists",
      forbid=_IK)
def _check_wrist_angles(answer):
    for R36, flip in _wrist_cases():
        call = f"wrist_angles(R36, flip={flip}) with R36 =\n{show(R36)}\n"
        expected = np.degrees(ik.wrist_angles(R36, flip))
        got = _deg3(call, answer(R36.copy(), flip))
        if _same_angles(got, expected, 1e-6):
            continue
        if not np.allclose(_wrist_matrix(got), R36, atol=1e-6):
            raise Mismatch(f"{call}{_should(expected)}got {show(got)}, which does not give R36 back: "
                           "check the signs you read from the last column and the last row of eq. 4.11")
        raise Mismatch(f"{call}{_should(expected)}got {show(got)}: the same rotation, but "
                       f"flip={flip} asks for theta5 {'>=' if flip == 0 else '<='} 0")
    # the singularity itself: only theta4 + theta6 is defined, any split that rebuilds R36 will do
    for theta in ([0.0, 0.0, 50.0], [30.0, 0.0, -100.0]):
        R36 = _wrist_matrix(theta)
        for flip in (0, 1):
            call = f"wrist_angles(R36, flip={flip}) at the singularity theta5 = 0 with R36 =\n{show(R36)}\n"
            got = _deg3(call, answer(R36.copy(), flip))
            if not (abs(got[1]) <= 1e-6 and np.allclose(_wrist_matrix(got), R36, atol=1e-6)):
                example = "" if graded() else f", for example {show(np.degrees(ik.wrist_angles(R36, flip)))} (deg)"
                raise Mismatch(f"{call}should have theta5 = 0 and angles that give R36 back{example}; got {show(got)}")

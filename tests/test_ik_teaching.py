"""The step-by-step inverse kinematics of chapter 04 (kr5lib.ik.one_branch and its steps) against
the batched solution, and the checkers of the two tasks that ask students to write those steps."""
import dataclasses
import numpy as np
import pytest

from kr5lib import dh, ik, kuka
from kr5lib.grading import core

LO, HI = kuka.LIMITS[:, 0], kuka.LIMITS[:, 1]
BRANCHES = [(k & 1, (k >> 1) & 1, (k >> 2) & 1) for k in range(8)]


def angle_diff(a, b):
    return np.abs((np.asarray(a) - b + np.pi) % (2 * np.pi) - np.pi)


def frame6(axes_deg):
    return dh.KR5_ARC.forward(kuka.axes_to_dh(axes_deg))


# ---------------------------------------------------------------- the teaching version = the fast one

def test_one_branch_equals_the_batched_solution_branch_by_branch_over_random_poses():
    axes = np.random.default_rng(91).uniform(LO, HI, (1500, 6))
    T = frame6(axes)
    batch = ik.kr5_arc(T)                                    # (N, 8, 6), NaN where a branch is out of reach
    solved = unreachable = 0
    for Ti, rows in zip(T, batch):
        for k, bits in enumerate(BRANCHES):
            if np.isnan(rows[k]).any():
                with pytest.raises(ik.Unreachable):
                    ik.one_branch(Ti, *bits)
                unreachable += 1
                continue
            th = ik.one_branch(Ti, *bits)
            assert angle_diff(th, rows[k]).max() < 1e-9, (k, np.degrees(th), np.degrees(rows[k]))
            solved += 1
    assert solved > 5000 and unreachable > 500          # both kinds of branch were met


def test_one_branch_in_controller_angles_equals_kuka_inverse_batch():
    axes = np.random.default_rng(92).uniform(LO, HI, (400, 6))
    poses = kuka.forward(axes)
    batch = kuka.inverse_batch(poses)
    T = kuka.forward_matrix(axes)
    for Tf, rows in zip(T, batch):
        T06 = np.eye(4)
        T06[:3, :3] = Tf[:3, :3] @ kuka.FLANGE_IN_6.T          # DH frame 6 from the KUKA flange
        T06[:3, 3] = Tf[:3, 3] / 1000.0
        for k, bits in enumerate(BRANCHES):
            if np.isnan(rows[k]).any():
                continue
            got = kuka.dh_to_axes(ik.one_branch(T06, *bits))
            assert np.abs((got - rows[k] + 180.0) % 360.0 - 180.0).max() < 1e-7
            got = 180.0 - (180.0 - got) % 360.0                    # into (-180, 180], as the batch gives them
            assert kuka.status_turn(got)[0] == k                   # the bits are the status S


def test_every_branch_gives_the_pose_back():
    axes = np.random.default_rng(93).uniform(LO, HI, (200, 6))
    for Ti in frame6(axes):
        for bits in BRANCHES:
            try:
                th = ik.one_branch(Ti, *bits)
            except ik.Unreachable:
                continue
            assert np.abs(dh.KR5_ARC.forward(th) - Ti).max() < 1e-9


def test_the_steps_are_the_ones_the_batch_takes():
    axes = np.random.default_rng(94).uniform(LO, HI, (100, 6))
    T = frame6(axes)
    batch = ik.kr5_arc(T)
    for Ti, rows in zip(T, batch):
        k = 2                                             # shoulder 0, elbow 1, wrist 0
        if np.isnan(rows[k]).any():
            continue
        arm = ik.arm_angles(ik.wrist_centre(Ti), 0, 1)
        assert angle_diff(arm, rows[k][:3]).max() < 1e-9
        R36 = ik.arm_rotation(*arm).T @ Ti[:3, :3]
        # R_0^3 R_3^6 is the whole rotation: the frames of the DH chain say the same
        assert np.abs(dh.KR5_ARC.frames(rows[k])[3, :3, :3] - ik.arm_rotation(*arm)).max() < 1e-9
        assert angle_diff(ik.wrist_angles(R36, 0), rows[k][3:]).max() < 1e-9


@pytest.mark.parametrize("a4_deg, a6_deg", [(0.0, 0.0), (40.0, -70.0), (-120.0, 200.0)])
def test_at_the_wrist_singularity_theta4_comes_from_near(a4_deg, a6_deg):
    axes = np.array([20.0, -70.0, 100.0, a4_deg, 0.0, a6_deg])
    T = frame6(axes)
    near = kuka.axes_to_dh(axes + [0, 0, 0, 25.0, 0, 0])
    batch = ik.kr5_arc(T, near=near)
    singular = 0
    for k, bits in enumerate(BRANCHES):
        if np.isnan(batch[k]).any():
            continue
        th = ik.one_branch(T, *bits, near=near)
        assert angle_diff(th, batch[k]).max() < 1e-9
        assert np.abs(dh.KR5_ARC.forward(th) - T).max() < 1e-9
        if abs(th[4]) < 1e-9:              # the arm of the pose itself: the wrist is straight
            assert angle_diff(th[3], near[3] + (np.pi if bits[2] else 0.0)) < 1e-12
            singular += 1
    assert singular == 2                   # its two wrists


def test_with_the_wrist_centre_on_the_first_axis_theta1_comes_from_near():
    R = kuka.abc_to_matrix([10.0, 20.0, 30.0])
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = np.array([0.0, 0.0, 1.3]) + ik.B6 * R[:, 2]        # wrist centre above the base
    near = np.radians([35.0, 0, 0, 0, 0, 0])
    batch = ik.kr5_arc(T, near=near)
    for k, bits in enumerate(BRANCHES):
        th = ik.one_branch(T, *bits, near=near)
        assert angle_diff(th, batch[k]).max() < 1e-9
        assert np.abs(dh.KR5_ARC.forward(th) - T).max() < 1e-9


def test_arm_angles_uses_both_offsets_and_the_2r_arm_of_chapter_03():
    pw = np.array([0.55, -0.32, 0.95])
    t1, t2, t3 = ik.arm_angles(pw, 0, 0)
    # the shoulder joint 180 mm out and 400 mm up, the forearm bent by atan(120/620)
    r = np.hypot(pw[0], pw[1])
    q = ik.two_r(r - 0.18, pw[2] - 0.4, 0.6, np.hypot(0.12, 0.62))[1]
    assert angle_diff(t1, np.arctan2(pw[1], pw[0])) < 1e-12 and angle_diff(t2, q[0]) < 1e-12
    assert angle_diff(t3, np.arctan2(0.12, 0.62) - np.pi / 2 - q[1]) < 1e-12


def test_out_of_reach_and_bad_bits_are_clear_errors():
    with pytest.raises(ik.Unreachable, match=r"wrist centre \(2000.0, 0.0, 400.0\) mm is 1820.0 mm from the A2 axis"):
        ik.arm_angles([2.0, 0.0, 0.4], 0, 0)
    with pytest.raises(ValueError, match="elbow must be 0 or 1"):
        ik.arm_angles([0.8, 0.0, 1.12], 0, -1)
    with pytest.raises(ValueError, match="flip must be 0 or 1"):
        ik.wrist_angles(np.eye(3), 2)


# ---------------------------------------------------------------- the checkers of 04.arm_angles and 04.wrist_angles

def student_arm(a1=180.0, a3=120.0, b1=400.0, swap_elbow=False, theta3_sign=-1, turn_r=True):
    """A student's arm_angles (mm in, deg out), right by default; the keywords make the usual slips."""
    def arm_angles(pw_mm, shoulder, elbow):
        xw, yw, zw = pw_mm
        theta1 = np.degrees(np.arctan2(yw, xw))
        r = np.hypot(xw, yw)
        if shoulder:
            theta1 += 180.0
            r = -r if turn_r else r
        x, y = r - a1, zw - b1
        l1, l2 = 600.0, np.hypot(a3, 620.0)
        delta = np.degrees(np.arctan2(a3, 620.0))
        c = (x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2)
        q2 = np.degrees(np.arccos(np.clip(c, -1, 1)))
        if bool(elbow) != swap_elbow:
            q2 = -q2
        q1 = np.degrees(np.arctan2(y, x) - np.arctan2(l2 * np.sin(np.radians(q2)), l1 + l2 * np.cos(np.radians(q2))))
        return theta1, q1, delta - 90.0 + theta3_sign * q2
    return arm_angles


def student_wrist(sign4=1, sign6=1, use_flip=True, singular_below=1e-12):
    """A student's wrist_angles (deg out), right by default; the keywords make the usual slips."""
    def wrist_angles(R36, flip):
        r = np.asarray(R36)
        s5 = np.hypot(r[0, 2], r[1, 2])
        if s5 > singular_below:
            t5 = np.arctan2(s5, r[2, 2])
            t4 = np.arctan2(-sign4 * r[1, 2], -sign4 * r[0, 2])
            t6 = np.arctan2(-sign6 * r[2, 1], sign6 * r[2, 0])
        else:
            t4, t5, t6 = 0.0, 0.0, np.arctan2(r[1, 0], r[0, 0])
        if flip and use_flip:
            t4, t5, t6 = t4 + np.pi, -t5, t6 + np.pi
        return np.degrees([t4, t5, t6])
    return wrist_angles


def blank(*args):
    raise NotImplementedError("write your answer here")


@pytest.fixture(autouse=True)
def fresh_results(monkeypatch):
    monkeypatch.delenv(core.RESULTS_ENV, raising=False)
    core.clear()
    yield
    core.clear()


def verdict(task_id, answer):
    core.check(task_id, answer)
    return core.results()[task_id]


def test_arm_angles_passes_the_solution_and_not_the_blank():
    assert verdict("04.arm_angles", student_arm()).passed
    assert verdict("04.arm_angles", blank).status == core.NOT_ATTEMPTED


@pytest.mark.parametrize("slip", [
    dict(a3=0.0),                 # the 120 mm forearm offset forgotten
    dict(a1=0.0),                 # the 180 mm shoulder offset forgotten
    dict(b1=0.0),                 # measured from the floor, not from the A2 axis
    dict(swap_elbow=True),        # the sign of q2 the wrong way round
    dict(theta3_sign=+1),         # theta3 = delta - 90 + q2
    dict(turn_r=False),           # theta1 + 180 without turning the arm's plane round
], ids=lambda d: ",".join(f"{k}={v}" for k, v in d.items()))
def test_arm_angles_rejects_a_wrong_offset_or_sign(slip):
    r = verdict("04.arm_angles", student_arm(**slip))
    assert r.status == core.NOT_YET and "should be" in r.message, r.message


def test_arm_angles_names_the_branch_a_swapped_sign_gives():
    assert "that is the branch" in verdict("04.arm_angles", student_arm(swap_elbow=True)).message


def test_wrist_angles_passes_the_solution_and_not_the_blank():
    assert verdict("04.wrist_angles", student_wrist()).passed
    # kr5lib's own teaching version is right with the task's rule lifted, and refused under it
    lifted = dataclasses.replace(core.lookup("04.wrist_angles"), forbid=())
    assert core._run(lifted, ik_wrist_deg).passed
    refused = verdict("04.wrist_angles", ik_wrist_deg)
    assert not refused.passed and "not to use kr5lib.ik" in refused.message, refused.message
    assert verdict("04.wrist_angles", blank).status == core.NOT_ATTEMPTED


def ik_wrist_deg(R36, flip):
    return np.degrees(ik.wrist_angles(R36, flip))


@pytest.mark.parametrize("slip", [
    dict(sign4=-1),               # theta4 from (r23, r13) instead of (-r23, -r13)
    dict(sign6=-1),               # theta6 from (r32, -r31)
    dict(use_flip=False),         # the second wrist never given
    dict(singular_below=1e-3),    # near the singularity treated as on it
    dict(singular_below=-1.0),    # the singularity not handled at all
], ids=lambda d: ",".join(f"{k}={v}" for k, v in d.items()))
def test_wrist_angles_rejects_a_wrong_sign_flip_or_singularity(slip):
    r = verdict("04.wrist_angles", student_wrist(**slip))
    assert r.status == core.NOT_YET and "should" in r.message, r.message


def test_wrist_angles_says_when_the_rotation_is_right_but_the_wrist_is_the_other_one():
    assert "flip=1 asks for theta5 <= 0" in verdict("04.wrist_angles", student_wrist(use_flip=False)).message
    assert "does not give R36 back" in verdict("04.wrist_angles", student_wrist(sign4=-1)).message

"""Graded tasks of chapter 11, the capstone (seed chapter 5): the approach pose, and a program of the
student's own that is generated and replayed to see whether it does the job.

The open-ended task has no single right answer: the student's ``seam_program(targets, start_axes)``
returns the text of an input file in the seed's format or a :class:`kr5lib.krl.Program` (in plain
data: its .src and .dat texts), and the checker generates them with :func:`kr5lib.krl.emit.emit`,
replays them with
:func:`kr5lib.krl.replay.replay_text` (in memory, no files; when grading, in a limited subprocess of
its own, see :func:`kr5lib.grading.core.isolated`) and reads the log: the robot must start
at ``start_axes``, keep every axis within its range and speed of Table 4.1, and bring the flange to
every target in order, within ``REACH_MM`` and ``REACH_DEG``.

>>> from kr5lib.grading.core import lookup
>>> lookup("11.seam_program").points
4
"""
import numpy as np

from kr5lib import kuka
from kr5lib.grading.core import Mismatch, case_rng, expect_close, isolated, task
from kr5lib.krl import emit, inputfmt, replay
from kr5lib.krl.program import Program, ProgramError

#: how close the replayed flange must come to a target: position (mm) and orientation (deg)
REACH_MM, REACH_DEG = 1.0, 0.5
#: the longest a program may run (s): a replay of hours would stall the grading
MAX_DURATION_S = 120.0


@task("11.approach_pose", points=1, title="the approach pose: back from a target along the tool direction")
def _check_approach_pose(answer):
    rng = case_rng(1101)
    cases = [([915.0, 0.0, 1120.0, 0.0, 0.0, 0.0], 50.0), ([800.0, 200.0, 600.0, 0.0, 90.0, 0.0], 100.0),
             ([700.0, -300.0, 900.0, 45.0, 30.0, -60.0], 25.0), ([600.0, 100.0, 500.0, -120.0, -40.0, 170.0], 0.0)]
    for _ in range(3):
        cases.append((np.r_[rng.uniform([400, -500, 300], [1000, 500, 1300]),
                            rng.uniform([-180, -89, -180], [180, 89, 180])].round(2).tolist(),
                      round(float(rng.uniform(10, 200)), 1)))
    for pose, d in cases:
        R = kuka.abc_to_matrix(pose[3:])
        expected = np.r_[np.asarray(pose[:3]) - d * R[:, 0], pose[3:]]
        got = answer(list(pose), d)
        try:
            expect_close(f"approach_pose({pose}, {d:g})", got, expected, atol=1e-6, period=None)
        except Mismatch as e:
            along_z = np.r_[np.asarray(pose[:3]) - d * R[:, 2], pose[3:]]
            if np.shape(got) == (6,) and np.allclose(np.asarray(got, float), along_z, atol=1e-3):
                raise Mismatch(f"{e}: you stepped back along the flange's z axis; the tool points along "
                               "the flange's x axis") from None
            raise


def _seam_cases(rng):
    """(start_axes, targets (k, 6) flange poses): a fixed seam and drawn ones, all reachable."""
    start = kuka.HOME.copy()
    seam = np.array([[20.0, -80.0, 100.0, 10.0, 60.0, 0.0], [0.0, -70.0, 110.0, 0.0, 50.0, 20.0],
                     [-25.0, -85.0, 95.0, -10.0, 65.0, -15.0]])
    cases = [(start, kuka.forward(seam))]
    for _ in range(2):
        s0 = (kuka.HOME + rng.uniform(-20, 20, 6)).round(1)
        s0[4] = round(float(rng.uniform(20, 60)), 1)
        axes = rng.uniform([-120, -120, 30, -90, 20, -170], [120, -40, 140, 90, 110, 170], (int(rng.integers(2, 5)), 6))
        cases.append((s0, kuka.forward(axes.round(1))))
    return cases


def _krl_texts(got):
    """The (src, dat) KRL texts of an answer: a Program, an input file's text, or the pair of texts itself.

    The pair is the plain-data form of a Program (``emit.emit(program)``), the one a kernel can hand back."""
    if isinstance(got, (tuple, list)) and len(got) == 2 and all(isinstance(x, str) for x in got):
        return got[0], got[1], "SEAM"
    if isinstance(got, str):
        try:
            got = inputfmt.parse_input(got, file="your input text", name="SEAM")
        except ProgramError as e:
            raise Mismatch(f"the input text cannot be read: {e}") from None
    if not isinstance(got, Program):
        raise Mismatch(f"seam_program should return the text of an input file or a kr5lib.krl Program, "
                       f"got {type(got).__name__}")
    waits = sum(getattr(c, "seconds", 0.0) for c in got.commands)
    if waits > MAX_DURATION_S:
        raise Mismatch(f"the program waits {waits:g} s, more than the {MAX_DURATION_S:g} s a seam may take")
    try:
        src, dat = emit.emit(got)
    except (ProgramError, ValueError) as e:
        raise Mismatch(f"the program cannot be generated: {e}") from None
    return src, dat, got.name


def _orientation_error_deg(R_log, R_target):
    c = (np.einsum("nij,ij->n", R_log, R_target) - 1.0) / 2.0       # trace(R_target^T R) = cos, per sample
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


@task("11.seam_program", points=4, title="a program that reaches every target in order within the limits, replayed")
def _check_seam_program(answer):
    rng = case_rng(1102)
    for start, targets in _seam_cases(rng):
        got = answer(targets.copy(), start.copy())
        # the student's program is parsed and replayed where it cannot stall or take the grader
        # (when grading: a subprocess with a time limit, in the sandbox); in the self-check, here
        isolated(_judge_seam, got, start, targets)


def _judge_seam(got, start, targets):
    """Raise Mismatch unless the program ``got`` (what seam_program returned) replays from
    ``start`` through every target in order, within the ranges and speeds of Table 4.1."""
    start, targets = np.asarray(start, float), np.asarray(targets, float)
    call = f"seam_program({len(targets)} targets, start_axes={start.tolist()})"
    try:
        src, dat, name = _krl_texts(got)
    except Mismatch as e:
        raise Mismatch(f"{call}: {e}") from None
    try:
        log = replay.replay_text(src, dat, f"{name}.src", f"{name}.dat")
    except (ProgramError, ValueError) as e:
        raise Mismatch(f"{call}: the program cannot be replayed: {e}") from None
    if log.duration > MAX_DURATION_S:
        raise Mismatch(f"{call}: the replay takes {log.duration:.1f} s, more than {MAX_DURATION_S:g} s")
    if not np.allclose(log.axes[0], start, atol=1e-6):
        raise Mismatch(f"{call}: the replay starts at {np.round(log.axes[0], 3).tolist()}, not at start_axes: "
                       "begin with HOME (or a PTP) to start_axes")
    out = (log.axes < kuka.LIMITS[:, 0] - 1e-9) | (log.axes > kuka.LIMITS[:, 1] + 1e-9)
    if out.any():
        k, i = np.argwhere(out)[0]
        raise Mismatch(f"{call}: at t = {log.t[k]:.3f} s A{i + 1} = {log.axes[k, i]:.3f} deg is beyond its range "
                       f"{kuka.LIMITS[i, 0]:g} .. {kuka.LIMITS[i, 1]:g} deg")
    fast = np.abs(log.axes_vel) > kuka.VMAX * (1 + 1e-9)
    if fast.any():
        k, i = np.argwhere(fast)[0]
        raise Mismatch(f"{call}: at t = {log.t[k]:.3f} s A{i + 1} turns at {abs(log.axes_vel[k, i]):.1f} deg/s, "
                       f"faster than its {kuka.VMAX[i]:g} deg/s")
    flange = kuka.pose_to_matrix(kuka.forward(log.axes))
    k0 = 0
    for n, target in enumerate(targets, start=1):
        T = kuka.pose_to_matrix(target)
        dist = np.linalg.norm(flange[k0:, :3, 3] - T[:3, 3], axis=1)
        turn = _orientation_error_deg(flange[k0:, :3, :3], T[:3, :3])
        hit = np.flatnonzero((dist <= REACH_MM) & (turn <= REACH_DEG))
        if len(hit) == 0:
            after = f" after target {n - 1} (t = {log.t[k0]:.3f} s)" if n > 1 else ""
            j = int(np.argmin(dist))
            raise Mismatch(f"{call}: the replay never brings the flange to target {n} "
                           f"{np.round(target, 3).tolist()}{after}: it comes within {dist[j]:.2f} mm "
                           f"(turned {turn[j]:.2f} deg); it must come within {REACH_MM:g} mm and {REACH_DEG:g} deg")
        k0 += int(hit[0])

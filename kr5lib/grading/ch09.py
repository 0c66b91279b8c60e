"""Graded tasks of chapter 09, verifying the program (seed 4.2.3, Fig. 4.10-4.11).

Expected values come from :mod:`kr5lib.krl`: ``emit.whole_percent`` (a REAL assigned to an
INT), ``verify.via_point_blend``, ``verify.cycloid_error`` on replayed programs,
``verify.read_log_csv``, and for the step count ``emit.cycloid_steps`` against eq. 4.6.

>>> from kr5lib.grading.core import lookup
>>> lookup("09.blend").points
2
"""
import functools
import math

import numpy as np

from kr5lib import kuka, trajectory
from kr5lib.grading.core import Mismatch, case_rng, expect_close, graded, show, task
from kr5lib.krl import emit, replay, verify
from kr5lib.krl.program import Program


@task("09.krl_int", points=1, title="a REAL assigned to an INT, as KRL rounds it", forbid=("kr5lib.krl",))
def _check_krl_int(answer):
    # halves go away from zero (round() takes 12.5 to 12 and -2.5 to -2), int() cuts 12.6 to 12
    xs = [12.6, 12.4, 2.5, -2.5, 0.49, -0.5, 3.0, 0.0, 99.5, -7.51, 12.5, 0.5, -12.5, -12.6]
    rng = case_rng(901)
    xs += (rng.integers(-200, 200, 3) + 0.5).tolist() + rng.uniform(-500, 500, 3).round(3).tolist()
    for x in xs:
        got = answer(x)
        want = emit.whole_percent(x)
        if not isinstance(got, (int, np.integer)) or isinstance(got, bool) or int(got) != want:
            should = "is wrong" if graded() else f"should be the INT {want}"
            kind = "" if isinstance(got, (int, np.integer)) and not isinstance(got, bool) else " (not an int)"
            raise Mismatch(f"krl_int({x:g}) {should}, got {got!r}{kind}")


@task("09.blend", points=2, title="the via-point blend of C_PTP: its time and how far the point is missed",
      forbid=("kr5lib.krl",))
def _check_blend(answer):
    cases = [([96.0, 0, 0, 0, 0, 0], [0, 96.0, 0, 0, 0, 0], [768.0, 768, 1240, 1460, 2576, 4512]),
             ([96.0, 0, 0, 0, 0, 0], [-96.0, 0, 0, 0, 0, 0], [768.0] * 6),
             ([10.0, 20, 30, 0, 0, 0], [10.0, 20, 30, 0, 0, 0], [768.0, 768, 1240, 1460, 2576, 4512]),
             ([0, 0, 40.0, 0, 0, 0], [0, 0, 43.1, 5.0, 0, 0], [768.0, 768, 1240, 1460, 2576, 4512])]
    for v_in, v_out, a in cases:
        call = f"via_point_blend({v_in}, {v_out}, {a})"
        got = answer(np.array(v_in), np.array(v_out), np.array(a))
        if not isinstance(got, (tuple, list)) or len(got) != 2:
            raise Mismatch(f"{call} should return (tau, miss), got {show(got) if got is not None else None}")
        ref = verify.via_point_blend(v_in, v_out, a)
        expect_close(call + "[0] (tau, s)", got[0], ref.tau, atol=1e-9)
        expect_close(call + "[1] (miss per axis, deg)", got[1], ref.miss_deg, atol=1e-9)


def _replayed(q0, qf, T, N, before=None, wait_s=None):
    """The log of HOME q0 (then a PTP to before), the cycloid to qf, and a WAIT after it."""
    p = Program("GRADE").home(q0)
    if before is not None:
        p.ptp(before, 50)
    p.cycloid(qf, T, N)
    if wait_s:
        p.wait(wait_s)
    src, dat = emit.emit(p)
    return replay.replay_text(src, dat, "GRADE.src", "GRADE.dat")


@task("09.cycloid_error", points=2, title="the rms velocity error of a replayed cycloid, % of its peak",
      forbid=("kr5lib.krl",))
def _check_cycloid_error(answer):
    # the replay ends early (N = 100), late (N = 400: every step stretched to a 12 ms cycle), stands
    # still after the cycloid (WAIT: the window runs to t0 + 1.5 T, and the intended velocity is 0 after
    # t0 + T), starts after a PTP (t0 > 0) and runs in the negative direction
    rng = case_rng(903)
    cases = [([-90, -90, 60, 0, 90, 0], [-90, -90, 120, 0, 90, 0], 3.0, 100, None, None),
             ([-90, -90, 60, 0, 90, 0], [-90, -90, 120, 0, 90, 0], 3.0, 10, None, None),
             ([0, -90, 90, 0, 30, 0], [0, -90, 80, 0, 30, 0], 2.0, 50, None, 1.0),
             ([0, -90, 60, 0, 30, 0], [0, -90, 100, 0, 30, 0], 1.2, 400, None, None),
             ([0, -90, 90, 0, 30, 0], [0, -90, 30, 0, 30, 0], 1.5, 60, [0, -90, 100, 0, 30, 0], 0.5),
             ([0, -90, 50, 0, 30, 0], [0, -90, float(50 + rng.integers(5, 80)), 0, 30, 0],
              round(float(rng.uniform(1.5, 3.0)), 2), int(rng.integers(10, 150)), None, 1.0)]
    for q0, qf, T, N, before, wait_s in cases:
        log = _replayed(q0, qf, T, N, before, wait_s)
        start = q0 if before is None else before
        t0 = log.targets[0 if before is None else 1][0]
        j = 2
        want = verify.cycloid_error(log, start, qf, T, t0, axis=j).velocity_rms_pct
        call = (f"velocity_error_pct(t, vel, {start[j]}, {qf[j]}, {T:g}, {t0:.4f}) for N = {N}, "
                f"a replay of {log.t[-1]:.3f} s")
        got = answer(log.t.copy(), log.axes_vel[:, j].copy(), float(start[j]), float(qf[j]), T, t0)
        expect_close(call, got, want, atol=1e-6)


@task("09.read_log", points=1, title="the RSI-like CSV log read back into arrays", forbid=("kr5lib.krl",))
def _check_read_log(answer):
    log = _replayed([-90, -90, 60, 0, 90, 0], [-90, -90, 70, 0, 90, 0], 0.6, 12)
    text = log.csv_text()
    got = answer(text)
    if not isinstance(got, (tuple, list)) or len(got) != 2:
        raise Mismatch(f"read_log(text) should return (t, axes), got {show(got) if got is not None else None}")
    t, axes, _ = verify.read_log_csv(text)
    expect_close("read_log(text)[0] (t, s)", got[0], t, atol=1e-9)
    expect_close("read_log(text)[1] (axes, deg)", got[1], axes, atol=1e-9)


def step_error_pct(axis, dq_deg, duration_s, steps):
    """The largest gap between the whole-percent speed of a C_PTP step and the cycloid's speed.

    One axis moves ``dq_deg`` in ``duration_s`` on the cycloid cut into ``steps`` steps (chapter 08):
    step I runs at its whole percent of VMAX (``emit.cycloid_steps``); the gap is taken against
    eq. 4.6 at both ends of every step, in percent of the peak speed 2 |dq| / T.

    >>> round(step_error_pct(2, 60.0, 3.0, 100), 3)
    7.75
    """
    q0 = np.zeros(6)
    qf = q0.copy()
    qf[axis] = dq_deg
    pct = emit.cycloid_steps(q0, qf, duration_s, steps)[1][:, axis]
    speed = pct * kuka.VMAX[axis] / 100.0
    ends = np.abs(trajectory.cycloid(0.0, dq_deg, duration_s, np.arange(steps + 1) * duration_s / steps).qd)
    gap = np.maximum(np.abs(speed - ends[:-1]), np.abs(speed - ends[1:]))
    return float(100.0 * gap.max() / (2.0 * abs(dq_deg) / duration_s))


@functools.lru_cache(maxsize=256)
def fewest_steps(axis, dq_deg, duration_s, bound_pct):
    """The fewest steps N (2 <= N <= :func:`most_steps`) whose :func:`step_error_pct` stays within
    bound_pct, or None. Each N is a whole C_PTP staircase worked out step by step, so the answer to a
    case is kept (a class graded in one run asks the same cases of every notebook).

    >>> fewest_steps(2, 60.0, 3.0, 10.0) == next(n for n in range(2, 251) if step_error_pct(2, 60.0, 3.0, n) <= 10.0)
    True
    """
    return next((n for n in range(2, most_steps(duration_s) + 1)
                 if step_error_pct(axis, dq_deg, duration_s, n) <= bound_pct), None)


def most_steps(duration_s):
    """The most steps N whose moves last at least one 12 ms interpolation cycle: N <= T / 0.012."""
    return int(math.floor(duration_s / replay.IPO_CYCLE_S + 1e-9))


@task("09.step_count", points=2, title="the fewest steps N whose whole-percent staircase stays within a bound",
      forbid=("kr5lib.krl",))
def _check_step_count(answer):
    # the seed's 60 deg in 3 s, bounds that only many steps meet or that the 1 % floor makes impossible,
    # a bound met only at the 12 ms limit itself, moves in the negative direction and on other axes
    rng = case_rng(904)
    cases = [(2, 60.0, 3.0, 20.0), (2, 60.0, 3.0, 10.0), (2, 60.0, 3.0, 7.0), (0, -90.0, 2.0, 12.0),
             (5, 300.0, 1.0, 5.0), (1, 10.0, 3.0, 30.0), (3, 200.0, 1.5, 3.0),
             (3, 128.0, 1.0, 2.51),           # met first at N = 83, the most steps of 12 ms in 1 s
             (2, 149.0, 1.2, 2.1),            # met first at N = 100 = T / 0.012: steps of exactly one cycle
             (5, 300.0, 1.0, 2.2)]            # met only by steps shorter than a cycle: None
    cases += [(int(j), float(rng.choice([-1, 1]) * rng.uniform(20, 0.9 * kuka.VMAX[j])), 2.0,
               round(float(rng.uniform(3, 25)), 1)) for j in rng.integers(0, 6, 2)]
    for axis, dq, T, bound in cases:
        call = f"step_count(axis={axis}, dq_deg={dq:g}, T={T:g}, bound_pct={bound:g})"
        want = fewest_steps(axis, dq, T, bound)
        got = answer(axis, dq, T, bound)
        if want is None:
            if got is not None:
                if graded():
                    raise Mismatch(f"{call} is wrong, got {got!r}")
                raise Mismatch(f"{call} should be None: no N up to {most_steps(T)} (steps of at least 12 ms) "
                               f"stays within {bound:g} %, got {got!r}")
            continue
        if got is None or isinstance(got, bool) or not isinstance(got, (int, np.integer)):
            raise Mismatch(f"{call} should be a whole number of steps N, got {got!r}")
        if int(got) != want:
            if graded():
                raise Mismatch(f"{call} is wrong, got {got!r}")
            raise Mismatch(f"{call} should be {want}, got {got!r}")

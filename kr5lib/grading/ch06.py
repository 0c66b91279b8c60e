"""Graded tasks of chapter 06, trajectories (seed 2.3, 4.2.3, eq. 2.3, 4.5, 4.6, Fig. 4.4, Table 4.1).

Expected values come from :mod:`kr5lib.trajectory`: ``cycloid``, ``trapezoid_timing``,
``ptp_timing`` and ``check_limits``.

>>> from kr5lib.grading.core import lookup
>>> lookup("06.cycloid").points
2
"""
import numpy as np

from kr5lib import kuka
from kr5lib import trajectory as tr
from kr5lib.grading.core import Mismatch, case_rng, expect_close, graded, show, task
from kr5lib.grading.hints import angle_slips, expect_close_or_slip, speed_slips


def _pair(call, got, n=2):
    """The answer as a tuple of n items, or a Mismatch that says what came back."""
    if not isinstance(got, (tuple, list)) or len(got) != n:
        raise Mismatch(f"{call} should return {n} values (a tuple), got {show(got) if got is not None else None}")
    return got


@task("06.cycloid", points=2, title="the cycloid of eq. 4.5 and its velocity, eq. 4.6", forbid=("kr5lib.trajectory",))
def _check_cycloid(answer):
    rng = case_rng(501)
    cases = [(60.0, 120.0, 3.0), (-90.0, -120.0, 1.5), (0.0, 45.0, 0.8), (10.0, 10.0, 2.0)]
    cases += [(float(a), float(b), float(T)) for a, b, T in
              zip(rng.uniform(-150, 150, 2).round(1), rng.uniform(-150, 150, 2).round(1),
                  rng.uniform(0.5, 4.0, 2).round(2))]
    for q0, qf, T in cases:
        t = np.linspace(0.0, T, 7)
        call = f"cycloid({q0:g}, {qf:g}, {T:g}, np.linspace(0, {T:g}, 7))"
        got = _pair(call, answer(q0, qf, T, t))
        ref = tr.cycloid(q0, qf, T, t)
        expect_close_or_slip(call + "[0] (the angle, deg)", got[0], ref.q, 1e-6, angle_slips(ref.q, what="the angles"))
        expect_close_or_slip(call + "[1] (the velocity, deg/s)", got[1], ref.qd, 1e-6,
                             speed_slips(ref.qd, what="the velocities"))


@task("06.trapezoid_timing", points=2,
      title="shortest trapezoid: duration and ramp time, with the triangular case", forbid=("kr5lib.trajectory",))
def _check_trapezoid_timing(answer):
    # both shapes, a negative distance, and the boundary |d| = v^2 / a where they meet
    cases = [(30.0, 38.4, 768.0), (90.0, 192.0, 768.0), (1.0, 100.0, 100.0), (45.0, 365.0, 1460.0),
             (-30.0, 38.4, 768.0), (5.0, 644.0, 2576.0), (-1.0, 100.0, 100.0), (48.0, 192.0, 768.0)]
    rng = case_rng(502)
    for v in rng.uniform(20, 600, 3).round(1):
        a = float(v * rng.uniform(2, 8))
        cases.append((float(rng.choice([-1, 1]) * rng.uniform(0.1, 3) * v * v / a), float(v), a))
    for d, v, a in cases:
        call = f"trapezoid_timing({d:g}, {v:g}, {a:g})"
        got = _pair(call, answer(d, v, a))
        dur, ramp = tr.trapezoid_timing(d, v, a)
        expect_close(call + "[0] (the duration, s)", got[0], dur, atol=1e-9)
        expect_close(call + "[1] (the ramp time, s)", got[1], ramp, atol=1e-9)


@task("06.ptp_sync", points=2, title="synchronised PTP: the common duration and the leading axis",
      forbid=("kr5lib.trajectory",))
def _check_ptp_sync(answer):
    rng = case_rng(503)
    cases = [([-90, -90, 90, 0, 90, 0], [-60, -120, 120, 45, 60, 45], 20.0),
             ([0, -90, 90, 0, 0, 0], [10, -85, 92, 0, 3, 300], 100.0),
             ([0, -90, 90, 0, 0, 0], [1, -89, 91, 0, 1, 1], 50.0)]
    for _ in range(2):
        q0 = rng.uniform(kuka.LIMITS[:, 0], kuka.LIMITS[:, 1]).round(1)
        q1 = rng.uniform(kuka.LIMITS[:, 0], kuka.LIMITS[:, 1]).round(1)
        cases.append((q0.tolist(), q1.tolist(), float(rng.integers(5, 101))))
    for q0, q1, vel in cases:
        call = f"ptp_sync({q0}, {q1}, {vel:g})"
        got = _pair(call, answer(np.array(q0, float), np.array(q1, float), vel))
        tm = tr.ptp_timing(q0, q1, vel, 100.0)
        expect_close(call + "[0] (the duration, s)", got[0], tm.duration, atol=1e-9)
        # every axis that is at its speed or acceleration limit sets the time (ties are allowed)
        use = np.maximum(np.abs(tm.velocity) / (vel / 100 * tr.axis_vmax()),
                         np.abs(tm.acceleration) / tr.axis_amax())
        leading = [int(i) for i in np.flatnonzero(use >= 1 - 1e-9)]
        try:
            axis = int(np.asarray(got[1]))
        except (TypeError, ValueError):
            axis = None
        if axis not in leading:
            want = " or ".join(str(i) for i in leading)
            should = "is not an axis that sets the time" if graded() else f"should be {want}"
            raise Mismatch(f"{call}[1] (the leading axis, 0 for A1 ... 5 for A6) {should}, got {show(got[1])}")


@task("06.first_violation", points=1, title="the first speed violation: axis and time", forbid=("kr5lib.trajectory",))
def _check_first_violation(answer):
    t = np.linspace(0.0, 2.0, 201)
    home = np.array(kuka.HOME)
    cases = [([0, 0, 0, 0, 0, 200], 1.0), ([50, 0, 0, 0, 0, 0], 2.0), ([250, 0, 0, 0, 0, 0], 2.0),
             ([0, 100, 60, 0, 300, 0], 1.0), ([0, 10, -20, 200, 0, 0], 1.0),
             ([-300, 0, 0, 0, 0, 0], 2.0),            # too fast in the negative direction: -300 deg/s
             ([192, 0, 0, 0, 0, 0], 2.0),             # peaks at exactly VMAX at t = 1 s: allowed
             ([255, -256, 0, 0, 0, 0], 2.0),          # A1 and A2 start at the same sample, A2 by more
             ([0, 0, 0, -400, 0, 0], 2.0)]
    rng = case_rng(504)
    cases += [(rng.uniform(-1, 1, 6).round(2) * kuka.VMAX * rng.uniform(0.6, 1.2), 2.0) for _ in range(2)]
    for move, T in cases:
        move = [float(v) for v in np.round(move, 2)]
        p = tr.cycloid(home, home + move, T, t)
        found = [v for v in tr.check_limits(t, p, speed="lab") if v.kind == "speed"]
        expected = None if not found else min(((v.t_start, v.axis) for v in found))
        call = f"first_violation(t, qd) for a cycloid from HOME by {move} in {T:g} s"
        got = answer(t, p.qd.copy())
        if expected is None:
            if got is not None:
                should = "is wrong" if graded() else "should be None (no axis is faster than VMAX)"
                raise Mismatch(f"{call} {should}, got {show(got)}")
            continue
        if got is None:
            raise Mismatch(f"{call} should be a pair (axis, time): an axis is too fast, got None")
        got = _pair(call, got)
        try:
            axis, when = int(got[0]), float(got[1])
        except (TypeError, ValueError):
            raise Mismatch(f"{call} should be a pair (axis index 0..5, time in s), got {show(tuple(got))}") from None
        wrong = [w for w, bad in (("axis", axis != expected[1]),
                                  ("time", not np.isclose(when, expected[0], atol=1e-9))) if bad]
        if wrong:
            should = "" if graded() else f": it should be ({expected[1]}, {expected[0]:g})"
            raise Mismatch(f"{call}: the {' and the '.join(wrong)} of {show(tuple(got))} "
                           f"{'is' if len(wrong) == 1 else 'are'} wrong{should}")

"""Graded tasks of chapter 05, velocity kinematics and singularities.

Expected values from :mod:`kr5lib.velocity`: ``jacobian``, ``singularity_measures``,
``analytic_jacobian``, ``static_torques`` and ``velocity_ellipsoid``. The hidden cases come from ``case_rng`` with a fixed salt per task (and the grader's secret when graded).

>>> from kr5lib.grading.core import lookup
>>> lookup("05.jacobian_column").points
2
"""
import numpy as np

from kr5lib import kuka, velocity
from kr5lib.grading.core import Mismatch, case_rng, expect_close, graded, show, task

_NAMES = ("wrist", "shoulder", "elbow")


def _axes(n, seed):
    rng = case_rng(seed)
    return rng.uniform(kuka.LIMITS[:, 0], kuka.LIMITS[:, 1], (n, 6)).round(1)


def _column_at(axes, i, point_mm):
    """Column i of the Jacobian of the body point that is at ``point_mm`` (base frame) now, moving with the flange."""
    point = kuka.pose_to_matrix(np.r_[np.asarray(point_mm, dtype=float), 0.0, 0.0, 0.0])
    tool = kuka.flange_to_tcp(point, base=kuka.forward(axes))[:3, 3]      # the point in the flange's frame
    return velocity.jacobian(axes, tool_mm=tool)[:, i]


@task("05.jacobian_column", points=2, title="one column of the Jacobian of a point on the tool: z x (p - o) and z")
def _check_jacobian_column(answer):
    rng = case_rng(501)
    cases = [(kuka.HOME.tolist(), 0, [915.0, 0.0, 1120.0]), ([0.0, 0.0, 0.0, 0.0, 0.0, 0.0], 1, [1515.0, 0.0, 400.0]),
             ([0.0, -90.0, 90.0, 0.0, 30.0, 0.0], 2, [1000.0, 50.0, 1000.0]), (kuka.HOME.tolist(), 5, [915.0, 80.0, 1000.0])]
    axes = _axes(6, 501)
    for a, i in zip(axes, (3, 4, 5, 0, 1, 2)):
        p = kuka.forward(a)[:3] + rng.uniform(-200, 200, 3).round(0)
        cases.append((a.tolist(), i, p.tolist()))
    for a, i, p in cases:
        expected = _column_at(a, i, p)
        call = f"jacobian_column({a}, {i}, {p})"
        got = answer(list(a), i, list(p))
        try:
            expect_close(call, got, expected, atol=1e-6)
        except Mismatch as e:
            g = np.asarray(got, dtype=float) if np.shape(got) == (6,) else None
            if g is not None and np.allclose(g, -expected, atol=1e-6) and np.any(np.abs(expected) > 1e-6) and i in (0, 1, 3, 5):
                raise Mismatch(f"{e}: the sign of the whole column is off; A{i + 1} turns against the DH angle "
                               "(Table 4.2), use the joint axes of the controller's frames") from None
            if g is not None and np.allclose(g[:3], expected[:3] / 1000.0, atol=1e-6):
                raise Mismatch(f"{e}: the linear part is in m per rad; the task asks for mm per rad") from None
            if g is not None and np.allclose(g, velocity.jacobian(a)[:, i], atol=1e-6) and not np.allclose(g, expected, atol=1e-6):
                raise Mismatch(f"{e}: that is the flange's column; the point p moves with the flange but is elsewhere") from None
            raise


def _shoulder_case(a2_deg, distance_mm, a1=0.0, a5=30.0):
    """Axes whose wrist centre is ``distance_mm`` from the A1 axis (A3 moved off the shoulder singularity)."""
    a3 = float(velocity.shoulder_singular_a3(a2_deg))
    base = np.array([a1, a2_deg, a3, 20.0, a5, 0.0])
    probe = base.copy()
    probe[2] += 1e-4
    per_deg = velocity.singularity_measures(probe)[1] / 1e-4         # mm per deg, near the singularity
    base[2] += distance_mm / per_deg
    return base


@task("05.singularities", points=2, title="which of the three singularities a set of axes is on")
def _check_singularities(answer):
    phi = kuka.PHI_DEG
    rng = case_rng(502)
    cases = [kuka.HOME.tolist(), [10.0, -60.0, phi, 0.0, 45.0, 0.0], [0.0, -60.0, 0.0, 0.0, 45.0, 0.0],
             [30.0, -120.0, float(velocity.shoulder_singular_a3(-120.0)), 20.0, 30.0, 0.0],
             [30.0, -120.0, float(velocity.shoulder_singular_a3(-120.0)), 20.0, 0.0, 0.0],
             [0.0, -100.0, phi, 0.0, 0.0, 0.0], [0.0, -90.0, 90.0, 0.0, 1.0, 0.0], [0.0, -90.0, 90.0, 0.0, -0.001, 0.0]]
    # near, not on: between 0.02 and 0.5 deg, and between 0.2 and 0.9 mm (and just inside the tolerances)
    for k in range(3):
        off = float(rng.uniform(0.02, 0.5)) * (1 if k % 2 else -1)
        cases.append([0.0, -80.0, 70.0, 10.0, round(off, 4), 0.0])
        cases.append([5.0, -70.0, round(phi + off, 6), 0.0, 40.0, 0.0])
        cases.append(_shoulder_case(-120.0 + 10 * k, float(rng.uniform(0.2, 0.9)), a1=10.0 * k).tolist())
    cases += [[0.0, -80.0, 70.0, 10.0, -0.025, 0.0], [5.0, -70.0, phi + 0.03, 0.0, 40.0, 0.0],
              _shoulder_case(-110.0, 0.25).tolist()]
    cases.append([0.0, -80.0, 70.0, 10.0, 0.006, 0.0])
    cases.append([0.0, -70.0, phi - 0.006, 0.0, 40.0, 0.0])
    cases.append(_shoulder_case(-115.0, 0.06).tolist())
    cases += _axes(4, 502).tolist()
    for a in cases:
        m = velocity.singularity_measures(a)
        expected = (bool(abs(m[0]) < 0.01), bool(m[1] < 0.1), bool(abs(m[2]) < 0.01))
        call = f"singularities({[round(v, 6) for v in a]})"
        got = answer(list(a))
        try:
            values = tuple(bool(v) for v in got)
        except TypeError:
            raise Mismatch(f"{call} should be three booleans (wrist, shoulder, elbow), got {show(got)}") from None
        if len(values) != 3 or values != expected:
            wrong = [n for n, g, e in zip(_NAMES, values, expected) if g != e] if len(values) == 3 else []
            hint = f" (wrong: {', '.join(wrong)})" if wrong else ""
            should = "is wrong" if graded() else f"should be (wrist, shoulder, elbow) = {expected}"
            raise Mismatch(f"{call} {should}, got {got!r}{hint}")


def _poses_away(n, seed):
    out = []
    for a in _axes(4 * n, seed):
        m = velocity.singularity_measures(a)
        if abs(m[0]) > 10 and m[1] > 100 and abs(m[2]) > 10 and abs(abs(kuka.forward(a)[4]) - 90) > 10:
            out.append(a)
        if len(out) == n:
            return out
    raise RuntimeError("too few poses away from the singularities")


@task("05.abc_rates", points=2, title="the rates of A, B, C from the axis speeds: the analytic Jacobian")
def _check_abc_rates(answer):
    rng = case_rng(503)
    cases = [([0.0, -90.0, 80.0, 0.0, 30.0, 0.0], [0.0, 0.0, 0.0, 0.0, 10.0, 0.0]),
             ([20.0, -70.0, 100.0, 10.0, 50.0, 5.0], [5.0, -3.0, 2.0, 10.0, -8.0, 20.0])]
    cases += [(a.tolist(), rng.uniform(-30, 30, 6).round(1).tolist()) for a in _poses_away(4, 504)]
    for a, qd in cases:
        expected = np.degrees(velocity.analytic_jacobian(a)[3:] @ np.radians(qd))
        call = f"abc_rates({a}, {qd})"
        got = answer(list(a), list(qd))
        try:
            expect_close(call, got, expected, atol=1e-6)
        except Mismatch as e:
            g = np.asarray(got, dtype=float) if np.shape(got) == (3,) else None
            w = np.degrees(velocity.jacobian(a)[3:] @ np.radians(qd))
            if g is not None and np.allclose(g, w, atol=1e-6):
                raise Mismatch(f"{e}: that is the angular velocity w; the rates of A, B, C are E(A, B)^-1 w") from None
            raise


@task("05.static_torques", points=2, title="the axis torques that hold a force at the TCP: tau = J^T F")
def _check_static_torques(answer):
    rng = case_rng(505)
    cases = [([0.0, 0.0, 0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 49.05], [0.0, 0.0, 0.0]),
             ([0.0, -60.0, 100.0, 0.0, 50.0, 0.0], [0.0, 0.0, -50.0], [150.0, 0.0, 80.0])]
    for a in _axes(4, 506):
        cases.append((a.tolist(), rng.uniform(-100, 100, 3).round(1).tolist(), rng.uniform(-100, 200, 3).round(0).tolist()))
    for a, f, tool in cases:
        expected = velocity.static_torques(a, f, tool_mm=tool)
        call = f"static_torques({a}, {f}, {tool})"
        got = answer(list(a), list(f), list(tool))
        try:
            expect_close(call, got, expected, atol=1e-6)
        except Mismatch as e:
            g = np.asarray(got, dtype=float) if np.shape(got) == (6,) else None
            if g is not None and np.allclose(g, 1000.0 * expected, atol=1e-3):
                raise Mismatch(f"{e}: those are N mm; the task asks for N m (the Jacobian's linear rows are in mm per rad)") from None
            raise


@task("05.ellipsoid_axis", points=2, title="the shortest axis of the TCP's velocity ellipsoid with the orientation held")
def _check_ellipsoid_axis(answer):
    phi = kuka.PHI_DEG
    cases = [[0.0, -60.0, phi + 30.0, 0.0, 45.0, 0.0], [0.0, -60.0, phi + 2.0, 0.0, 45.0, 0.0]]
    cases += [a.tolist() for a in _poses_away(4, 507)]
    for a in cases:
        s, V = velocity.velocity_ellipsoid(a)
        got = answer(list(a))
        call = f"ellipsoid_axis({a})"
        try:
            length, direction = got
        except (TypeError, ValueError):
            raise Mismatch(f"{call} should return two things, (semi_axis, direction), got {show(got)}") from None
        expect_close(f"{call}[0] (the semi-axis, mm/s per rad/s)", length, s[-1], atol=1e-6 * max(1.0, s[-1]))
        d = np.asarray(direction, dtype=float)
        if d.shape != (3,) or abs(abs(float(d @ V[:, -1])) - 1.0) > 1e-6 or abs(np.linalg.norm(d) - 1) > 1e-6:
            raise Mismatch(f"{call}[1] is not the unit vector along that semi-axis (either sign)"
                           + ("" if graded() else f", such as {show(V[:, -1])}") + f": got {show(direction)}")

"""Graded tasks of chapter 10, dynamics.

Expected values from the 2R arm's equations of :mod:`kr5lib.symbolic` written out, and from
:mod:`kr5lib.dynamics` (gravity with a payload, the mass matrix and h for computed torque). The hidden cases come from ``case_rng`` with a fixed salt per task (and
the grader's secret when graded).

>>> from kr5lib.grading.core import lookup
>>> lookup("10.gravity_2r").points
2
"""
import numpy as np

from kr5lib import dynamics, kuka
from kr5lib.grading.core import Mismatch, case_rng, expect_close, task

G = dynamics.GRAVITY_M_S2


def _gravity_2r(t1_deg, t2_deg, l1, l2, m1, m2):
    """g(q) of the 2R arm of uniform rods in a vertical plane (the g of symbolic.planar_2r_dynamics)."""
    t1, t12 = np.radians(t1_deg), np.radians(t1_deg + t2_deg)
    tau2 = m2 * G * l2 / 2 * np.cos(t12)
    return np.array([(m1 * l1 / 2 + m2 * l1) * G * np.cos(t1) + tau2, tau2])


@task("10.gravity_2r", points=2, title="the gravity torques of the 2R arm of two uniform rods")
def _check_gravity_2r(answer):
    rng = case_rng(1001)
    cases = [(0.0, 0.0, 1.0, 0.6, 10.0, 6.0), (90.0, 0.0, 1.0, 0.6, 10.0, 6.0), (30.0, -60.0, 0.8, 0.5, 4.0, 2.0)]
    for _ in range(4):
        t1, t2 = rng.uniform(-180, 180, 2).round(1)
        l1, l2 = rng.uniform(0.2, 1.5, 2).round(2)
        m1, m2 = rng.uniform(1, 20, 2).round(1)
        cases.append((float(t1), float(t2), float(l1), float(l2), float(m1), float(m2)))
    for case in cases:
        call = "gravity_2r({:g}, {:g}, {:g}, {:g}, {:g}, {:g})".format(*case)
        expected = _gravity_2r(*case)
        got = answer(*case)
        try:
            expect_close(call, got, expected, atol=1e-6)
        except Mismatch as e:
            t1, t2, l1, l2, m1, m2 = case
            tips = _gravity_2r(t1, t2, 2 * l1, 2 * l2, m1, m2) - np.array([m2 * l1 * G * np.cos(np.radians(t1)), 0])
            if np.shape(got) == (2,) and np.allclose(np.asarray(got, float), tips, atol=1e-6):
                raise Mismatch(f"{e}: a uniform rod's centre of mass is in its middle, not at its tip") from None
            raise


def _mass_matrix_2r(t2_deg, l1, l2, m1, m2, own_inertia=True):
    """M(q) of the 2R arm of two uniform rods (the M of symbolic.planar_2r_dynamics with r = l/2, I = m l^2/12)."""
    c2 = np.cos(np.radians(t2_deg))
    i1, i2 = (m1 * l1 ** 2 / 12, m2 * l2 ** 2 / 12) if own_inertia else (0.0, 0.0)
    m22 = i2 + m2 * l2 ** 2 / 4
    m12 = m22 + m2 * l1 * l2 / 2 * c2
    m11 = i1 + m1 * l1 ** 2 / 4 + m2 * l1 ** 2 + 2 * m12 - m22
    return np.array([[m11, m12], [m12, m22]])


@task("10.mass_matrix_2r", points=2, title="the mass matrix of the 2R arm of two uniform rods")
def _check_mass_matrix_2r(answer):
    rng = case_rng(1002)
    cases = [(0.0, 1.0, 0.6, 10.0, 6.0), (90.0, 1.0, 0.6, 10.0, 6.0), (180.0, 0.8, 0.5, 4.0, 2.0)]
    for _ in range(4):
        cases.append((round(float(rng.uniform(-180, 180)), 1), *(float(v) for v in rng.uniform(0.2, 1.5, 2).round(2)),
                      *(float(v) for v in rng.uniform(1, 20, 2).round(1))))
    for case in cases:
        call = "mass_matrix_2r({:g}, {:g}, {:g}, {:g}, {:g})".format(*case)
        expected = _mass_matrix_2r(*case)
        got = answer(*case)
        try:
            expect_close(call, got, expected, atol=1e-9)
        except Mismatch as e:
            g = np.asarray(got, dtype=float) if np.shape(got) == (2, 2) else None
            if g is not None and np.allclose(g, _mass_matrix_2r(*case, own_inertia=False), atol=1e-9):
                raise Mismatch(f"{e}: a rod turning about its centre has the inertia m l^2 / 12 besides m r^2") from None
            raise


@task("10.payload_gravity", points=2, title="the extra gravity torques of a payload at the flange")
def _check_payload_gravity(answer):
    rng = case_rng(1003)
    cases = [([0.0, 0.0, 0.0, 0.0, 0.0, 0.0], 5.0), (kuka.HOME.tolist(), 5.0), ([30.0, -45.0, 60.0, 20.0, -40.0, 10.0], 3.5)]
    for _ in range(4):
        a = rng.uniform(kuka.LIMITS[:, 0] * 0.9, kuka.LIMITS[:, 1] * 0.9).round(1)
        cases.append((a.tolist(), round(float(rng.uniform(0.5, 5.0)), 2)))
    for a, mass in cases:
        expected = dynamics.gravity(a, payload=dynamics.Payload(mass)) - dynamics.gravity(a)
        call = f"payload_gravity({a}, {mass:g})"
        got = answer(list(a), mass)
        try:
            expect_close(call, got, expected, atol=1e-6)
        except Mismatch as e:
            g = np.asarray(got, dtype=float) if np.shape(got) == (6,) else None
            if g is not None and np.allclose(g * G, expected, atol=1e-6):
                raise Mismatch(f"{e}: the payload's weight is m g, in N, not its mass") from None
            if g is not None and np.allclose(g, -expected, atol=1e-6):
                raise Mismatch(f"{e}: the sign is off: the drives hold the payload up, against its weight") from None
            raise


def _computed_torque(M, h, q, qd, q_ref, qd_ref, qdd_ref, wn):
    e, ed = np.radians(np.subtract(q_ref, q)), np.radians(np.subtract(qd_ref, qd))
    return np.asarray(M) @ (np.radians(qdd_ref) + 2 * wn * ed + wn ** 2 * e) + np.asarray(h)


@task("10.computed_torque", points=2, title="one step of computed-torque control")
def _check_computed_torque(answer):
    rng = case_rng(1004)
    cases = []
    for k in range(6):
        a = rng.uniform(kuka.LIMITS[:, 0] * 0.8, kuka.LIMITS[:, 1] * 0.8).round(1)
        qd = rng.uniform(-50, 50, 6).round(1)
        M, h = dynamics.mass_matrix(a), dynamics.bias(a, qd)
        dq = rng.uniform(-2, 2, 6).round(2) if k else np.zeros(6)
        cases.append((M, h, a, qd, a + dq, qd + rng.uniform(-5, 5, 6).round(1), rng.uniform(-100, 100, 6).round(1),
                      float(2 * np.pi * rng.uniform(2, 10))))
    for M, h, q, qd, q_ref, qd_ref, qdd_ref, wn in cases:
        expected = _computed_torque(M, h, q, qd, q_ref, qd_ref, qdd_ref, wn)
        call = f"computed_torque(M, h, {q.tolist()}, {qd.tolist()}, q_ref, qd_ref, qdd_ref, {wn:.4f})"
        got = answer(M.copy(), h.copy(), q.copy(), qd.copy(), q_ref.copy(), qd_ref.copy(), qdd_ref.copy(), wn)
        try:
            expect_close(call, got, expected, atol=1e-6)
        except Mismatch as e:
            g = np.asarray(got, dtype=float) if np.shape(got) == (6,) else None
            fb = np.radians(qdd_ref) + 2 * wn * np.radians(qd_ref - qd) + wn ** 2 * np.radians(q_ref - q)
            if g is not None and np.allclose(g, M @ np.radians(qdd_ref) + (fb - np.radians(qdd_ref)) + h, atol=1e-6):
                raise Mismatch(f"{e}: the feedback terms must go through M(q) too: tau = M (qdd* + Kd ed + Kp e) + h") from None
            raise

"""The checkers of chapters 05 and 10 accept right answers and reject the near misses students write.

Each near miss is run in the self-check and graded (with a grader's secret mixed into the drawn cases);
graded messages must not give the expected value away. ``NEAR_MISSES`` is also held by tests/test_checkers.py.
"""
import numpy as np
import pytest

from kr5lib import dynamics, kuka, model, velocity
from kr5lib.grading import core


@pytest.fixture(autouse=True)
def fresh():
    core.clear()
    yield
    core.clear()


@pytest.fixture(params=[None, 20261220], ids=["self-check", "graded"])
def secret(request, monkeypatch):
    monkeypatch.setattr(core, "_SECRET", request.param)
    return request.param


def outcome(task_id, answer):
    core.check(task_id, answer)
    return core.results()[task_id]


G = dynamics.GRAVITY_M_S2


# --- 05 ---------------------------------------------------------------------------------------

def column_from_frames(axes, i, point_mm):
    """z x (p - o), z from the URDF chain, whose joint values are the controller's axes."""
    T = model.link_frames(axes)
    z, o = T[i + 1, :3, 2], T[i + 1, :3, 3] * 1000
    return np.r_[np.cross(z, np.asarray(point_mm, float) - o), z]


def column_dh_signs(axes, i, point_mm):
    """The near miss: the DH chain's column, without the controller's signs of Table 4.2."""
    sign = np.array([-1, -1, 1, -1, 1, -1])
    return column_from_frames(axes, i, point_mm) * sign[i]


def singularities_right(axes):
    m = velocity.singularity_measures(axes)
    return abs(m[0]) < 0.01, m[1] < 0.1, abs(m[2]) < 0.01


def singularities_by_hand(axes):
    """From the pose: the wrist centre 115 mm back along the flange's x axis."""
    pose = kuka.forward(axes)
    w = pose[:3] - 115.0 * kuka.abc_to_matrix(pose[3:])[:, 0]
    return abs(axes[4]) < 0.01, bool(np.hypot(w[0], w[1]) < 0.1), abs(axes[2] - kuka.PHI_DEG) < 0.01


def singularities_tol(deg=0.01, mm=0.1):
    def f(axes):
        m = velocity.singularity_measures(axes)
        return abs(m[0]) < deg, m[1] < mm, abs(m[2]) < deg
    return f


def _E(abc_deg):
    return velocity.abc_rate_matrix(abc_deg)


def abc_rates_right(axes, qd):
    w = velocity.jacobian(axes)[3:] @ np.radians(qd)
    return np.degrees(np.linalg.solve(_E(kuka.forward(axes)[3:]), w))


def static_right(axes, f, tool):
    return velocity.jacobian(axes, tool_mm=tool)[:3].T @ np.asarray(f, float) / 1000.0


def ellipsoid_right(axes):
    s, V = velocity.velocity_ellipsoid(axes)
    return s[-1], V[:, -1]


def ellipsoid_unconstrained(axes):
    """The near miss: J_v J_v^T, every axis free, the orientation not held."""
    Jv = velocity.jacobian(axes)[:3]
    w, V = np.linalg.eigh(Jv @ Jv.T)
    return np.sqrt(w[0]), V[:, 0]


def ellipsoid_no_sqrt(axes):
    K = np.linalg.inv(velocity.jacobian(axes))[:, :3]
    w, V = np.linalg.eigh(K.T @ K)
    return 1.0 / w[-1], V[:, -1]


# --- 10 ---------------------------------------------------------------------------------------

def gravity_2r(t1, t2, l1, l2, m1, m2, g=9.81):
    c1, c12 = np.cos(np.radians(t1)), np.cos(np.radians(t1 + t2))
    return np.array([(m1 * l1 / 2 + m2 * l1) * g * c1 + m2 * g * l2 / 2 * c12, m2 * g * l2 / 2 * c12])


def gravity_2r_pinocchio(t1, t2, l1, l2, m1, m2):
    import pinocchio as pin
    mdl, data = dynamics.planar_2r_model(l1, l2, m1, m2)
    return pin.computeGeneralizedGravity(mdl, data, np.radians([t1, t2]))


def mass_2r(t2, l1, l2, m1, m2, inertia=True, degrees_in_cos=False):
    c2 = np.cos(t2) if degrees_in_cos else np.cos(np.radians(t2))
    r1, r2 = l1 / 2, l2 / 2
    I1, I2 = (m1 * l1 ** 2 / 12, m2 * l2 ** 2 / 12) if inertia else (0.0, 0.0)
    m22 = I2 + m2 * r2 ** 2
    m12 = m22 + m2 * l1 * r2 * c2
    m11 = I1 + m1 * r1 ** 2 + I2 + m2 * (l1 ** 2 + r2 ** 2 + 2 * l1 * r2 * c2)
    return np.array([[m11, m12], [m12, m22]])


def mass_2r_pinocchio(t2, l1, l2, m1, m2):
    import pinocchio as pin
    mdl, data = dynamics.planar_2r_model(l1, l2, m1, m2)
    M = pin.crba(mdl, data, np.radians([0.0, t2]))
    return np.triu(M) + np.triu(M, 1).T                   # pinocchio fills the upper triangle


def payload_right(axes, mass):
    return velocity.jacobian(axes)[:3].T @ np.array([0, 0, mass * G]) / 1000.0


def ct_right(M, h, q, qd, qr, qdr, qddr, wn):
    e, ed = np.radians(np.subtract(qr, q)), np.radians(np.subtract(qdr, qd))
    return M @ (np.radians(qddr) + 2 * wn * ed + wn ** 2 * e) + h


RIGHT = {
    "05.jacobian_column": [column_from_frames, lambda a, i, p: velocity.jacobian(
        a, tool_mm=kuka.forward_matrix(a)[:3, :3].T @ (np.asarray(p, float) - kuka.forward(a)[:3]))[:, i]],
    "05.singularities": [singularities_right, singularities_by_hand],
    "05.abc_rates": [abc_rates_right, lambda a, qd: np.degrees(velocity.analytic_jacobian(a)[3:] @ np.radians(qd))],
    "05.static_torques": [static_right, lambda a, f, t: velocity.static_torques(a, f, tool_mm=t)],
    "05.ellipsoid_axis": [ellipsoid_right, lambda a: (ellipsoid_right(a)[0], -ellipsoid_right(a)[1])],
    "10.gravity_2r": [gravity_2r, gravity_2r_pinocchio],
    "10.mass_matrix_2r": [mass_2r, mass_2r_pinocchio],
    "10.payload_gravity": [payload_right, lambda a, m: dynamics.gravity(a, payload=dynamics.Payload(m)) - dynamics.gravity(a)],
    "10.computed_torque": [ct_right],
}

NEAR_MISSES = {
    "05.jacobian_column": {
        "DH signs": column_dh_signs,
        "m per rad": lambda a, i, p: np.r_[column_from_frames(a, i, p)[:3] / 1000, column_from_frames(a, i, p)[3:]],
        "the next axis": lambda a, i, p: column_from_frames(a, min(i + 1, 5), p),
        "the flange, not the point": lambda a, i, p: velocity.jacobian(a)[:, i],
        "frame i, not i + 1": lambda a, i, p: np.r_[np.cross(model.link_frames(a)[i, :3, 2], np.asarray(p, float) - model.link_frames(a)[i, :3, 3] * 1000),
                                                     model.link_frames(a)[i, :3, 2]],
        "p - o swapped": lambda a, i, p: np.r_[-column_from_frames(a, i, p)[:3], column_from_frames(a, i, p)[3:]],
    },
    "05.singularities": {
        "A3 = 0 for the elbow": lambda a: (abs(a[4]) < 0.01, singularities_right(a)[1], abs(a[2]) < 0.01),
        "no shoulder": lambda a: (abs(a[4]) < 0.01, False, singularities_right(a)[2]),
        "exact zero only": lambda a: (a[4] == 0, singularities_right(a)[1], singularities_right(a)[2]),
        "flange on the A1 axis": lambda a: (abs(a[4]) < 0.01, bool(np.hypot(*kuka.forward(a)[:2]) < 0.1), singularities_right(a)[2]),
        "0.01 rad for 0.01 deg": singularities_tol(deg=np.degrees(0.01)),
        "0.05 deg": singularities_tol(deg=0.05),
        "1 mm": singularities_tol(mm=1.0),
        "0.5 mm": singularities_tol(mm=0.5),
    },
    "05.abc_rates": {
        "w itself": lambda a, qd: np.degrees(velocity.jacobian(a)[3:] @ np.radians(qd)),
        "E transposed": lambda a, qd: np.degrees(_E(kuka.forward(a)[3:]).T @ (velocity.jacobian(a)[3:] @ np.radians(qd))),
        "(C, B, A) order": lambda a, qd: abc_rates_right(a, qd)[::-1],
        "radians out": lambda a, qd: np.radians(abc_rates_right(a, qd)),
    },
    "05.static_torques": {
        "N mm": lambda a, f, t: static_right(a, f, t) * 1000.0,
        "J for J^T": lambda a, f, t: (velocity.jacobian(a, tool_mm=t)[:, :3] @ np.asarray(f, float)) / 1000.0,
        "flange, not the TCP": lambda a, f, t: static_right(a, f, [0, 0, 0]),
        "sign": lambda a, f, t: -static_right(a, f, t),
    },
    "05.ellipsoid_axis": {
        "orientation not held": ellipsoid_unconstrained,
        "no square root": ellipsoid_no_sqrt,
        "the longest axis": lambda a: (velocity.velocity_ellipsoid(a)[0][0], velocity.velocity_ellipsoid(a)[1][:, 0]),
        "the right length, the longest direction": lambda a: (ellipsoid_right(a)[0], velocity.velocity_ellipsoid(a)[1][:, 0]),
    },
    "10.gravity_2r": {
        "g = 9.8": lambda t1, t2, l1, l2, m1, m2: gravity_2r(t1, t2, l1, l2, m1, m2, g=9.8),
        "theta2 absolute": lambda t1, t2, l1, l2, m1, m2: gravity_2r(t1, 0.0, l1, l2, m1, m2),
        "masses at the tips": lambda t1, t2, l1, l2, m1, m2: np.array(
            [(m1 + m2) * l1 * G * np.cos(np.radians(t1)) + m2 * G * l2 * np.cos(np.radians(t1 + t2)),
             m2 * G * l2 * np.cos(np.radians(t1 + t2))]),
        "sin for cos": lambda t1, t2, l1, l2, m1, m2: gravity_2r(t1 + 90, t2, l1, l2, m1, m2),
    },
    "10.mass_matrix_2r": {
        "no rod inertia": lambda t2, l1, l2, m1, m2: mass_2r(t2, l1, l2, m1, m2, inertia=False),
        "cos of degrees": lambda t2, l1, l2, m1, m2: mass_2r(t2, l1, l2, m1, m2, degrees_in_cos=True),
        "2 l1 r2 in M12": lambda t2, l1, l2, m1, m2: mass_2r(t2, l1, l2, m1, m2) + np.array(
            [[0, 1], [1, 0]]) * m2 * l1 * l2 / 2 * np.cos(np.radians(t2)),
        "M12 without I2": lambda t2, l1, l2, m1, m2: mass_2r(t2, l1, l2, m1, m2) - np.array([[0, 1], [1, 0]]) * m2 * l2 ** 2 / 12,
    },
    "10.payload_gravity": {
        "mass, not weight": lambda a, m: payload_right(a, m) / G,
        "the weight's sign": lambda a, m: -payload_right(a, m),
        "mm levers": lambda a, m: payload_right(a, m) * 1000.0,
        "the wrist centre": lambda a, m: velocity.jacobian(a, tool_mm=[-115.0, 0, 0])[:3].T @ np.array([0, 0, m * G]) / 1000.0,
    },
    "10.computed_torque": {
        "feedback without M": lambda M, h, q, qd, qr, qdr, qddr, wn: M @ np.radians(qddr) + h + 2 * wn * np.radians(qdr - qd) + wn ** 2 * np.radians(qr - q),
        "degrees": lambda M, h, q, qd, qr, qdr, qddr, wn: M @ (qddr + 2 * wn * (qdr - qd) + wn ** 2 * (qr - q)) + h,
        "no h": lambda M, h, q, qd, qr, qdr, qddr, wn: ct_right(M, h, q, qd, qr, qdr, qddr, wn) - h,
        "e = q - q*": lambda M, h, q, qd, qr, qdr, qddr, wn: ct_right(M, h, qr, qdr, q, qd, qddr, wn),
        "wn in Hz": lambda M, h, q, qd, qr, qdr, qddr, wn: ct_right(M, h, q, qd, qr, qdr, qddr, wn / (2 * np.pi)),
    },
}

HINTS = {("05.jacobian_column", "DH signs"): "sign of the whole column",
         ("05.jacobian_column", "m per rad"): "mm per rad",
         ("05.jacobian_column", "the flange, not the point"): "flange's column",
         ("05.singularities", "no shoulder"): "shoulder",
         ("05.singularities", "A3 = 0 for the elbow"): "elbow",
         ("05.singularities", "0.01 rad for 0.01 deg"): "wrist",
         ("05.singularities", "1 mm"): "shoulder",
         ("05.abc_rates", "w itself"): "E(A, B)^-1",
         ("05.static_torques", "N mm"): "N m",
         ("10.gravity_2r", "masses at the tips"): "middle",
         ("10.mass_matrix_2r", "no rod inertia"): "m l^2 / 12",
         ("10.payload_gravity", "mass, not weight"): "m g",
         ("10.payload_gravity", "the weight's sign"): "sign",
         ("10.computed_torque", "feedback without M"): "through M(q)"}


@pytest.mark.parametrize("task_id, k", [(t, k) for t in RIGHT for k in range(len(RIGHT[t]))])
def test_right_answers_pass(task_id, k, secret):
    core.lookup(task_id).checker(RIGHT[task_id][k])


@pytest.mark.parametrize("task_id, kind", [(t, k) for t in NEAR_MISSES for k in NEAR_MISSES[t]])
def test_near_misses_fail_with_a_message_that_names_the_mistake(task_id, kind, secret):
    r = outcome(task_id, NEAR_MISSES[task_id][kind])
    assert not r.passed, f"{task_id}: the near miss '{kind}' passed"
    assert r.status == core.NOT_YET
    hint = HINTS.get((task_id, kind))
    if hint:
        assert hint in r.message, r.message


def _expected_shown(task_id, message):
    """Numbers of the expected value that a graded message would give away (its first case's answer)."""
    return "should be" in message and "shape" not in message and "booleans" not in message


@pytest.mark.parametrize("task_id, kind", [(t, k) for t in NEAR_MISSES for k in NEAR_MISSES[t]])
def test_graded_messages_do_not_give_the_expected_value_away(task_id, kind, monkeypatch):
    monkeypatch.setattr(core, "_SECRET", 7)
    r = outcome(task_id, NEAR_MISSES[task_id][kind])
    assert not _expected_shown(task_id, r.message), r.message
    assert "such as" not in r.message, r.message


def test_every_task_of_05_and_10_has_near_misses():
    assert sorted(NEAR_MISSES) == sorted(t.id for c in ("05", "10") for t in core.tasks_of(c))


def test_singularities_graded_near_the_tolerances():
    """A near miss with a tolerance between the task's and 50 times it must fail, graded too."""
    from kr5lib.grading import ch05
    for d in (0.2, 0.5, 0.9):
        a = ch05._shoulder_case(-120.0, d)
        assert abs(velocity.singularity_measures(a)[1] - d) < 0.02

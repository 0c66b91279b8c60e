"""Dynamics of the KR 5 arc: gravity, RNEA against M qdd + h, energy, a PD controller, profiles."""
import numpy as np
import pytest

from kr5lib import dynamics, kuka, meshes, model, trajectory

import pinocchio as pin  # noqa: E402  (only model.py, dynamics.py and the tests import it)


def random_state(n, seed):
    rng = np.random.default_rng(seed)
    q = rng.uniform(kuka.LIMITS[:, 0], kuka.LIMITS[:, 1], (n, 6))
    qd = rng.uniform(-1, 1, (n, 6)) * kuka.VMAX
    qdd = rng.uniform(-1, 1, (n, 6)) * trajectory.AMAX
    return q, qd, qdd


def test_the_model_weighs_the_published_127_kg():
    m, _ = model.load()
    inertials = meshes.link_inertials()
    # pinocchio keeps the moving links; the base stands on the floor
    assert pin.computeTotalMass(m) + inertials["base"][0] == pytest.approx(model.MASS_KG, abs=1e-3)
    assert [round(m.inertias[i].mass, 6) for i in range(7)] == [round(inertials[k][0], 6) for k in model.LINK_NAMES]
    # heavier near the base, light at the wrist: the column and the arm carry the motors
    masses = [inertials[k][0] for k in model.LINK_NAMES]
    assert masses[1] > masses[2] and masses[3] > masses[4] > masses[5] > masses[6] > 0


def test_every_link_inertia_is_physical():
    for link, (mass, com, (ixx, ixy, ixz, iyy, iyz, izz)) in meshes.link_inertials().items():
        inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        eig = np.linalg.eigvalsh(inertia)
        assert eig[0] > 0, link
        assert eig[2] <= eig[0] + eig[1] + 1e-12, f"{link}: triangle inequality of principal moments"


def test_gravity_torque_on_a1_is_zero_in_every_configuration():
    q, _, _ = random_state(3000, 1)
    g = dynamics.gravity(q)
    assert np.abs(g[:, 0]).max() < 1e-9
    # while A2 and A3 carry real loads
    assert np.abs(g[:, 1]).max() > 100.0 and np.abs(g[:, 2]).max() > 30.0


def test_gravity_is_the_gradient_of_the_potential_energy():
    q, _, _ = random_state(40, 2)
    h = 1e-4
    g = dynamics.gravity(q)
    for i in range(6):
        step = np.zeros(6)
        step[i] = np.degrees(h)
        dV = (dynamics.energy(q + step, 0.0)[1] - dynamics.energy(q - step, 0.0)[1]) / (2 * h)
        np.testing.assert_allclose(g[:, i], dV, atol=1e-6)


def test_rnea_equals_mass_matrix_times_acceleration_plus_bias():
    q, qd, qdd = random_state(500, 3)
    tau = dynamics.torques(q, qd, qdd)
    M = dynamics.mass_matrix(q)
    h = dynamics.bias(q, qd)
    np.testing.assert_allclose(tau, np.einsum("nij,nj->ni", M, np.radians(qdd)) + h, rtol=0, atol=1e-9)
    # and the pieces: h at rest is gravity, RNEA at rest is gravity
    np.testing.assert_allclose(dynamics.bias(q, 0.0), dynamics.gravity(q), atol=1e-12)
    np.testing.assert_allclose(dynamics.torques(q), dynamics.gravity(q), atol=1e-12)


def test_mass_matrix_is_symmetric_positive_definite_and_gives_the_kinetic_energy():
    q, qd, _ = random_state(200, 4)
    M = dynamics.mass_matrix(q)
    assert np.array_equal(M, np.swapaxes(M, 1, 2))
    assert np.all(np.linalg.eigvalsh(M) > 0)
    w = np.radians(qd)
    kin, _ = dynamics.energy(q, qd)
    np.testing.assert_allclose(kin, 0.5 * np.einsum("ni,nij,nj->n", w, M, w), rtol=1e-12)


def test_forward_dynamics_undoes_the_inverse_dynamics():
    q, qd, qdd = random_state(300, 5)
    tau = dynamics.torques(q, qd, qdd)
    np.testing.assert_allclose(dynamics.accelerations(q, qd, tau), qdd, rtol=0, atol=1e-6)


def test_batched_and_single_calls_agree():
    q, qd, qdd = random_state(12, 6)
    tau = dynamics.torques(q.reshape(3, 4, 6), qd.reshape(3, 4, 6), qdd.reshape(3, 4, 6))
    assert tau.shape == (3, 4, 6)
    np.testing.assert_array_equal(tau[1, 2], dynamics.torques(q[6], qd[6], qdd[6]))
    assert dynamics.mass_matrix(q.reshape(3, 4, 6)).shape == (3, 4, 6, 6)


@pytest.mark.parametrize("call, match", [
    (lambda: dynamics.torques([0, 0, 0, 0, 0]), "axes_deg: expected 6 values"),
    (lambda: dynamics.torques(np.zeros(6), [0, 0, np.nan, 0, 0, 0]), "vel_deg_s: A3 of row 0 is nan"),
    (lambda: dynamics.torques(np.zeros((4, 6)), np.zeros((3, 6))), "vel_deg_s: shape .3, 6. does not match"),
    (lambda: dynamics.accelerations(np.zeros(6), 0.0, [1, 2, 3]), "torques_nm"),
    (lambda: dynamics.simulate(np.zeros(6), duration_s=0.1, dt_s=0.0), "dt_s"),
])
def test_bad_input_is_named(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_free_fall_conserves_energy_within_1e_7_without_damping():
    # RK4 at dt = 1 ms for 1 s from rest: the arm folds down under gravity
    sim = dynamics.simulate([0, -60, 60, 30, 40, 0], duration_s=1.0, dt_s=1e-3)
    kin, pot = dynamics.energy(sim.axes_deg, sim.vel_deg_s)
    assert kin.max() > 100.0                       # it really falls: hundreds of joules
    assert np.abs(kin + pot - (kin[0] + pot[0])).max() < 1e-7 * kin.max()
    # with damping the energy only goes down
    b = [20.0, 20.0, 10.0, 0.5, 0.5, 0.05]
    damped = dynamics.simulate([0, -60, 60, 30, 40, 0], duration_s=0.5, damping_nms_rad=b).energy()
    assert np.all(np.diff(damped) < 1e-9) and damped[-1] < damped[0] - 10.0


def test_a_step_too_long_for_stiff_damping_is_reported():
    with pytest.raises(FloatingPointError, match="diverged"):
        dynamics.simulate([0, -60, 60, 30, 40, 0], duration_s=0.5, damping_nms_rad=20.0)


def test_the_arm_falls_with_the_brakes_off():
    sim = dynamics.simulate(kuka.HOME, duration_s=0.3)
    assert sim.axes_deg[-1, 2] - kuka.HOME[2] > 10.0      # the forearm drops


def test_a_pd_controller_with_gravity_compensation_holds_the_arm():
    target = np.array([20.0, -60.0, 60.0, 30.0, 40.0, 0.0])
    hold = dynamics.simulate(target, duration_s=1.0, control=dynamics.pd_controller(target))
    assert np.abs(hold.axes_deg - target).max() < 1e-9
    # from 10 deg away it settles on the target within 1 s (5 Hz, critically damped)
    start = target + np.array([10.0, 10.0, -10.0, 10.0, 10.0, 10.0])
    sim = dynamics.simulate(start, duration_s=1.5, control=dynamics.pd_controller(target))
    assert np.abs(sim.axes_deg[sim.t >= 1.0] - target).max() < 0.01
    # without gravity compensation it sags by a steady error, but holds
    sag = dynamics.simulate(target, duration_s=1.5, control=dynamics.pd_controller(target, gravity_compensation=False))
    err = sag.axes_deg[-1] - target
    assert 0.1 < np.abs(err).max() < 10.0 and np.abs(sag.vel_deg_s[-1]).max() < 0.5


def seed_experiment(profile, n=3001):
    """A3 from 60 to 120 deg in 3 s (the seed's RSI test), the other axes at HOME."""
    t = np.linspace(0.0, 3.0, n)
    start, end = kuka.HOME.copy(), kuka.HOME.copy()
    start[2], end[2] = 60.0, 120.0
    p = trajectory.PROFILES[profile](start, end, 3.0, t)
    return t, p, dynamics.torques(p.q, p.qd, p.qdd)


def test_trapezoid_torque_steps_where_the_cycloid_torque_is_continuous():
    _, _, tau_trap = seed_experiment("trapezoid")
    _, _, tau_cyc = seed_experiment("cycloid")
    step_trap = np.abs(np.diff(tau_trap[:, 2])).max()
    step_cyc = np.abs(np.diff(tau_cyc[:, 2])).max()
    assert step_trap > 50 * step_cyc
    # the trapezoid's step is M33 times its acceleration jump (the speed is small there)
    t, p, _ = seed_experiment("trapezoid")
    k = np.argmax(np.abs(np.diff(tau_trap[:, 2])))
    jump = np.radians(p.qdd[k + 1, 2] - p.qdd[k, 2])
    M33 = dynamics.mass_matrix(p.q[k])[2, 2]
    assert step_trap == pytest.approx(abs(M33 * jump), rel=0.02)


@pytest.mark.parametrize("profile", ["cycloid", "trapezoid", "quintic"])
def test_work_of_the_drives_is_the_change_of_energy(profile):
    t, p, tau = seed_experiment(profile, n=6001)
    P = dynamics.power(tau, p.qd).sum(axis=1)
    work = np.sum(0.5 * (P[1:] + P[:-1]) * np.diff(t))
    kin, pot = dynamics.energy(p.q, p.qd)
    assert work == pytest.approx((kin[-1] + pot[-1]) - (kin[0] + pot[0]), abs=1e-3)
    assert abs(work) > 1.0                         # the forearm is lifted or lowered


def test_lagrange_equations_of_the_2r_arm_equal_pinocchios_rnea():
    from kr5lib import symbolic

    dyn = symbolic.planar_2r_dynamics()
    l1, l2, m1, m2, g = 1.0, 0.6, 10.0, 6.0, 9.81
    values = {dyn.l1: l1, dyn.r1: l1 / 2, dyn.r2: l2 / 2, dyn.m1: m1, dyn.m2: m2,
              dyn.I1: m1 * l1 ** 2 / 12, dyn.I2: m2 * l2 ** 2 / 12, dyn.grav: g}
    tau = symbolic.numeric(dyn.tau.subs(values), (*dyn.q, *dyn.qd, *dyn.qdd))
    M = symbolic.numeric(dyn.M.subs(values), dyn.q)
    mdl, data = dynamics.planar_2r_model(l1, l2, m1, m2, g)
    rng = np.random.default_rng(11)
    for q, qd, qdd in rng.uniform(-3, 3, (200, 3, 2)):
        expected = pin.rnea(mdl, data, q, qd, qdd)
        np.testing.assert_allclose(np.ravel(tau(*q, *qd, *qdd)), expected, rtol=0, atol=1e-10)
        Mp = pin.crba(mdl, data, q)
        np.testing.assert_allclose(np.asarray(M(*q), dtype=float), np.triu(Mp) + np.triu(Mp, 1).T, atol=1e-12)
    # the parts: c is quadratic in the speeds, g does not depend on them
    assert all(sp_free_of(e, dyn.qdd) for e in dyn.c) and all(sp_free_of(e, dyn.qd + dyn.qdd) for e in dyn.g)


def sp_free_of(expr, symbols):
    return not (expr.free_symbols & set(symbols))


# --- Newton-Euler in numpy, M from the link Jacobians, the payload, computed torque ---

def _random_state(n, seed):
    rng = np.random.default_rng(seed)
    return (rng.uniform(kuka.LIMITS[:, 0], kuka.LIMITS[:, 1], (n, 6)), rng.uniform(-1, 1, (n, 6)) * kuka.VMAX,
            rng.uniform(-300, 300, (n, 6)))


@pytest.mark.parametrize("payload", [None, dynamics.Payload(5.0, (10.0, -20.0, 80.0), (0.01, 0.02, 0.03))])
def test_numpy_newton_euler_equals_pinocchios_rnea(payload):
    q, v, a = _random_state(50, 101)
    for k in range(50):
        assert np.allclose(dynamics.newton_euler(q[k], v[k], a[k], payload=payload),
                           dynamics.torques(q[k], v[k], a[k], payload=payload), atol=1e-9)


@pytest.mark.parametrize("payload", [None, dynamics.RATED_PAYLOAD])
def test_mass_matrix_from_link_jacobians_equals_crba(payload):
    q, _, _ = _random_state(50, 102)
    for k in range(50):
        assert np.allclose(dynamics.mass_matrix_from_jacobians(q[k], payload=payload),
                           dynamics.mass_matrix(q[k], payload=payload), atol=1e-10)


def test_the_rated_payload_against_a_hand_computation():
    stretched = np.zeros(6)                      # flange 1515 mm out at the height of A2... levers by hand
    g0 = dynamics.gravity(stretched)
    g5 = dynamics.gravity(stretched, payload=dynamics.RATED_PAYLOAD)
    w = 5.0 * dynamics.GRAVITY_M_S2
    assert np.isclose(g5[1] - g0[1], -w * (1.515 - 0.180))      # A2: lever from A2 to the flange
    assert np.isclose(g5[2] - g0[2], -w * (1.515 - 0.180 - 0.600))  # A3
    assert round(100 * (g5[1] / g0[1] - 1)) == 18 and round(100 * (g5[2] / g0[2] - 1)) == 87
    M0 = dynamics.mass_matrix(stretched)
    M5 = dynamics.mass_matrix(stretched, payload=dynamics.RATED_PAYLOAD)
    assert np.isclose(M5[4, 4] - M0[4, 4], 5.0 * 0.115 ** 2)   # A5 swings the 5 kg at b6 = 115 mm
    assert M5[4, 4] > 10 * M0[4, 4]
    assert dynamics.RATED_PAYLOAD.krl() == "{M 5.0, CM {X 0.0, Y 0.0, Z 0.0, A 0.0, B 0.0, C 0.0}, J {X 0.0, Y 0.0, Z 0.0}}"


def test_payload_gravity_is_j_transpose_of_its_weight():
    from kr5lib import velocity
    P = dynamics.Payload(4.0, (30.0, 10.0, 60.0))
    for a in _random_state(10, 103)[0]:
        extra = dynamics.gravity(a, payload=P) - dynamics.gravity(a)
        assert np.allclose(extra, velocity.static_torques(a, [0, 0, 4.0 * dynamics.GRAVITY_M_S2], tool_mm=P.com_mm), atol=1e-9)


def test_payload_is_refused_when_it_makes_no_sense():
    with pytest.raises(ValueError, match="mass"):
        dynamics.Payload(-1.0)


def test_skew_symmetry_of_mdot_minus_2c_for_the_2r_arm():
    import sympy as sp
    from kr5lib import symbolic
    dyn = symbolic.planar_2r_dynamics()
    C = symbolic.christoffel_matrix(dyn.M, dyn.q, dyn.qd)
    Mdot = sum((dyn.M.diff(q) * qd for q, qd in zip(dyn.q, dyn.qd)), sp.zeros(2, 2))
    N = (Mdot - 2 * C).applyfunc(sp.simplify)
    assert (N + N.T).applyfunc(sp.simplify) == sp.zeros(2, 2) and N != sp.zeros(2, 2)
    assert (C * sp.Matrix(dyn.qd) - dyn.c).applyfunc(sp.simplify) == sp.zeros(2, 1)


def test_torque_jump_of_the_trapezoid_is_m33_times_its_acceleration_jump_at_any_sampling():
    start, end = kuka.HOME.copy(), kuka.HOME.copy()
    start[2], end[2] = 60.0, 120.0
    t = np.linspace(0, 3, 30001)
    qdd = trajectory.trapezoid(start, end, 3.0, t).qdd[:, 2]
    t_ramp = t[int(np.argmax(np.abs(np.diff(qdd)) > 1.0))]          # the first ramp's end
    for h in (1e-3, 1e-4, 1e-6):
        p = trajectory.trapezoid(start, end, 3.0, np.array([t_ramp - h, t_ramp + 2 * h]))
        tau = dynamics.torques(p.q, p.qd, p.qdd)
        assert abs(abs(tau[1, 2] - tau[0, 2]) - 1.75) < 0.01 + 200 * h
    jump = dynamics.torque_jump(p.q[0], [0, 0, 30.0, 0, 0, 0])
    assert round(float(jump[2]), 2) == 1.75


def test_the_cycloids_torque_rate_is_bounded_whatever_the_sampling():
    start, end = kuka.HOME.copy(), kuka.HOME.copy()
    start[2], end[2] = 60.0, 120.0
    rates = []
    for n in (3001, 30001):
        t = np.linspace(0, 3, n)
        p = trajectory.cycloid(start, end, 3.0, t)
        rates.append(np.abs(np.diff(dynamics.torques(p.q, p.qd, p.qdd)[:, 2])).max() / (t[1] - t[0]))
    assert abs(rates[0] - rates[1]) < 0.01 * rates[1] and round(rates[1], 1) == 32.7


def test_computed_torque_tracks_the_seeds_cycloid():
    start, end = kuka.HOME.copy(), kuka.HOME.copy()
    start[2], end[2] = 60.0, 120.0

    def ref(t):
        p = trajectory.cycloid(start, end, 3.0, np.array([t]))
        return p.q[0], p.qd[0], p.qdd[0]

    sim = dynamics.simulate(start, duration_s=3.0, dt_s=2e-3, control=dynamics.computed_torque_controller(ref))
    err = sim.axes_deg - trajectory.cycloid(start, end, 3.0, sim.t).q
    assert np.abs(err).max() < 0.05

"""Dynamics of the KR 5 arc with pinocchio: joint torques, mass matrix, gravity, forward dynamics.

The equations of motion of the arm are

    tau = M(q) qdd + C(q, qd) qd + g(q) = M(q) qdd + h(q, qd)

with q the axis angles A1..A6 (the controller's signs, radians inside), M the 6x6 mass matrix,
h the Coriolis, centrifugal and gravity torques and tau the torques the drives put on the axes
(N m, positive in the axis's positive direction). pinocchio computes them from the URDF
meshes/kr5_arc.urdf, whose masses come from the link meshes with 127 kg in all
(:func:`kr5lib.meshes.link_inertials`):

* :func:`torques`, the inverse dynamics by the recursive Newton-Euler algorithm (RNEA);
* :func:`mass_matrix` by the composite rigid body algorithm (CRBA), :func:`gravity`,
  :func:`bias` (h);
* :func:`accelerations`, the forward dynamics by the articulated body algorithm (ABA);
* :func:`simulate`, which integrates the forward dynamics (classical Runge-Kutta, fixed
  step) with the brakes off, with or without a controller such as :func:`pd_controller`.

Units at the boundary are the controller's: axes in deg, speeds in deg/s, accelerations in
deg/s^2; torques in N m, energies in J, powers in W. Gear friction, motor inertia and the
joint limits are not modelled (the simulated arm passes through its end stops).

>>> tau = gravity([0, 0, 0, 0, 0, 0])        # stretched out level in front
>>> round(float(tau[0]), 9) + 0.0, round(float(tau[1]), 1)   # A1 is vertical: gravity never turns it
(0.0, -359.1)
"""
from __future__ import annotations

import numpy as np

from . import model

__all__ = ["torques", "gravity", "bias", "mass_matrix", "accelerations", "energy", "power",
           "simulate", "pd_controller", "planar_2r_model", "GRAVITY_M_S2", "Simulation", "Payload",
           "RATED_PAYLOAD", "payload_model", "newton_euler", "mass_matrix_from_jacobians",
           "computed_torque_controller", "torque_jump"]

#: standard gravity, m/s^2, along -z of $ROBROOT (the robot stands on the floor)
GRAVITY_M_S2 = 9.81


class Payload:
    """A load on the flange: ``mass_kg``, its centre of mass ``com_mm`` (X, Y, Z in the flange frame)
    and its inertia about that centre ``inertia_kgm2`` (Jx, Jy, Jz along the flange's axes), as
    KRL's LOAD_DATA[n] = {M, CM {X, Y, Z, A, B, C}, J {X, Y, Z}} states it (A, B, C of CM zero here).

    >>> Payload(5.0, (0, 0, 80)).krl()
    '{M 5.0, CM {X 0.0, Y 0.0, Z 80.0, A 0.0, B 0.0, C 0.0}, J {X 0.0, Y 0.0, Z 0.0}}'
    """

    def __init__(self, mass_kg, com_mm=(0.0, 0.0, 0.0), inertia_kgm2=(0.0, 0.0, 0.0)):
        self.mass_kg = float(mass_kg)
        self.com_mm = tuple(float(v) for v in com_mm)
        self.inertia_kgm2 = tuple(float(v) for v in inertia_kgm2)
        if not (np.isfinite(self.mass_kg) and self.mass_kg >= 0) or len(self.com_mm) != 3 \
                or len(self.inertia_kgm2) != 3 or min(self.inertia_kgm2) < 0:
            raise ValueError(f"Payload: need a mass >= 0 kg, a centre X, Y, Z (mm) and inertias >= 0 (kg m^2), "
                             f"got {mass_kg!r}, {com_mm!r}, {inertia_kgm2!r}")

    def key(self):
        return (self.mass_kg, self.com_mm, self.inertia_kgm2)

    def krl(self):
        x, y, z = self.com_mm
        jx, jy, jz = self.inertia_kgm2
        return (f"{{M {self.mass_kg:.1f}, CM {{X {x:.1f}, Y {y:.1f}, Z {z:.1f}, A 0.0, B 0.0, C 0.0}}, "
                f"J {{X {jx:.4g}, Y {jy:.4g}, Z {jz:.4g}}}}}").replace("J {X 0, Y 0, Z 0}", "J {X 0.0, Y 0.0, Z 0.0}")

    def __repr__(self):
        return f"Payload({self.mass_kg:g} kg at {self.com_mm} mm)"


#: the KR 5 arc's rated payload, 5 kg (KUKA's data sheet), here at the flange's centre
RATED_PAYLOAD = Payload(5.0)

_PAYLOAD_MODELS = {}


def payload_model(payload):
    """A copy of the arm's pinocchio model with ``payload`` added to the body of A6: ``(model, data)``.

    The payload's inertia (in the flange frame) is moved into A6's joint frame by the flange's
    placement and added to the link's; the URDF and the course's own model stay as they are.
    """
    if payload is None:
        return model.load()
    k = payload.key()
    if k not in _PAYLOAD_MODELS:
        import pinocchio as pin

        base, _ = model.load()
        m = pin.Model(base)
        frame = m.frames[m.getFrameId("flange")]
        load = pin.Inertia(payload.mass_kg, np.asarray(payload.com_mm) / 1000.0, np.diag(payload.inertia_kgm2))
        m.inertias[frame.parentJoint] = m.inertias[frame.parentJoint] + frame.placement.act(load)
        _PAYLOAD_MODELS[k] = (m, m.createData())
    return _PAYLOAD_MODELS[k]


def _model(payload=None):
    return payload_model(payload)


def _joint_array(name, value, shape=None):
    """``value`` in degrees (or deg/s ...) as radians, broadcast to ``shape``; checks 6 values and finiteness."""
    a = np.asarray(value, dtype=float)
    if a.ndim == 0 and shape is not None:
        a = np.full(shape, float(a))
    if a.ndim == 0 or a.shape[-1] != 6:
        raise ValueError(f"{name}: expected 6 values A1..A6 in the last dimension, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a.reshape(-1, 6)))[0]
        raise ValueError(f"{name}: A{bad[1] + 1} of row {bad[0]} is {a.reshape(-1, 6)[tuple(bad)]}, not a finite number")
    if shape is not None:
        try:
            a = np.broadcast_to(a, shape)
        except ValueError:
            raise ValueError(f"{name}: shape {a.shape} does not match the axes' shape {shape}") from None
    return np.radians(a)


def _rows(axes_deg, *others):
    """Axes and the other joint arrays (name, value) as (n, 6) radians, with the batch shape."""
    q = _joint_array("axes_deg", axes_deg)
    out = [q.reshape(-1, 6)]
    for name, value in others:
        out.append(np.ascontiguousarray(_joint_array(name, value, q.shape).reshape(-1, 6)))
    return q.shape[:-1], out


def torques(axes_deg, vel_deg_s=0.0, acc_deg_s2=0.0, payload=None):
    """Joint torques (N m) that give the accelerations at the axes and speeds: RNEA, ``(..., 6)``.

    ``vel_deg_s`` and ``acc_deg_s2`` broadcast against the axes (0 for a scalar 0). With both
    zero this is :func:`gravity`.

    >>> torques([0, -90, 90, 0, 0, 0], 0.0, [100.0, 0, 0, 0, 0, 0]).round(1)[0]   # A1 speeds up
    np.float64(14.0)
    """
    import pinocchio as pin

    shape, (q, v, a) = _rows(axes_deg, ("vel_deg_s", vel_deg_s), ("acc_deg_s2", acc_deg_s2))
    m, d = _model(payload)
    out = np.empty_like(q)
    for k in range(len(q)):
        out[k] = pin.rnea(m, d, q[k], v[k], a[k])
    return out.reshape(shape + (6,))


def gravity(axes_deg, payload=None):
    """The torques (N m) that hold the arm still against gravity, g(q), ``(..., 6)``.

    >>> gravity([0, -90, 90, 0, 0, 0]).round(1)     # HOME: A2 and A3 hold the level forearm
    array([  0. , -41.6, -41.6,  -0. ,  -0.4,  -0. ])
    """
    import pinocchio as pin

    shape, (q,) = _rows(axes_deg)
    m, d = _model(payload)
    out = np.empty_like(q)
    for k in range(len(q)):
        out[k] = pin.computeGeneralizedGravity(m, d, q[k])
    return out.reshape(shape + (6,))


def bias(axes_deg, vel_deg_s, payload=None):
    """h(q, qd) = C(q, qd) qd + g(q) (N m): the torques needed for zero acceleration, ``(..., 6)``."""
    import pinocchio as pin

    shape, (q, v) = _rows(axes_deg, ("vel_deg_s", vel_deg_s))
    m, d = _model(payload)
    out = np.empty_like(q)
    for k in range(len(q)):
        out[k] = pin.nonLinearEffects(m, d, q[k], v[k])
    return out.reshape(shape + (6,))


def mass_matrix(axes_deg, payload=None):
    """The mass matrix M(q) (kg m^2, symmetric positive definite): CRBA, ``(..., 6, 6)``.

    Torque in N m = M @ acceleration in rad/s^2.

    >>> M = mass_matrix([0, -90, 90, 0, 0, 0])
    >>> bool(np.allclose(M, M.T)), bool(np.all(np.linalg.eigvalsh(M) > 0))
    (True, True)
    """
    import pinocchio as pin

    shape, (q,) = _rows(axes_deg)
    m, d = _model(payload)
    out = np.empty((len(q), 6, 6))
    for k in range(len(q)):
        out[k] = pin.crba(m, d, q[k])
    upper = np.triu(out)                              # pinocchio fills the upper triangle
    out = upper + np.swapaxes(np.triu(out, 1), -1, -2)
    return out.reshape(shape + (6, 6))


def accelerations(axes_deg, vel_deg_s, torques_nm, payload=None):
    """Forward dynamics: the accelerations (deg/s^2) that torques (N m) give at axes and speeds (ABA).

    >>> accelerations([0, -90, 90, 0, 0, 0], 0.0, gravity([0, -90, 90, 0, 0, 0])).round(9) + 0.0
    array([0., 0., 0., 0., 0., 0.])
    """
    import pinocchio as pin

    shape, (q, v) = _rows(axes_deg, ("vel_deg_s", vel_deg_s))
    tau = np.asarray(torques_nm, dtype=float)
    if tau.shape[-1:] != (6,) or not np.all(np.isfinite(tau)):
        raise ValueError(f"torques_nm: expected 6 finite torques A1..A6 (N m) in the last dimension, got {tau!r}")
    tau = np.broadcast_to(tau, shape + (6,)).reshape(-1, 6)
    m, d = _model(payload)
    out = np.empty_like(q)
    for k in range(len(q)):
        out[k] = pin.aba(m, d, q[k], v[k], tau[k])
    return np.degrees(out).reshape(shape + (6,))


def energy(axes_deg, vel_deg_s, payload=None):
    """Kinetic and potential energy (J) of the arm: ``(kinetic, potential)``, each of the batch shape.

    The potential energy is m g z summed over the links (zero at the floor of $ROBROOT).
    """
    import pinocchio as pin

    shape, (q, v) = _rows(axes_deg, ("vel_deg_s", vel_deg_s))
    m, d = _model(payload)
    kin, pot = np.empty(len(q)), np.empty(len(q))
    for k in range(len(q)):
        kin[k] = pin.computeKineticEnergy(m, d, q[k], v[k])
        pot[k] = pin.computePotentialEnergy(m, d, q[k])
    return kin.reshape(shape), pot.reshape(shape)


def power(torques_nm, vel_deg_s):
    """The mechanical power (W) each drive delivers, tau * omega with omega in rad/s, ``(..., 6)``.

    >>> power([10.0, 0, 0, 0, 0, -2.0], [90.0, 0, 0, 0, 0, 90.0]).round(3)[[0, 5]]
    array([15.708, -3.142])
    """
    return np.asarray(torques_nm, dtype=float) * np.radians(np.asarray(vel_deg_s, dtype=float))


def pd_controller(target_deg, kp_nm_rad=None, kd_nms_rad=None, gravity_compensation=True, payload=None):
    """A joint PD controller, tau = Kp (q* - q) + Kd (0 - qd) [+ g(q)], as ``f(t, q_deg, qd_deg_s)``.

    ``kp_nm_rad`` and ``kd_nms_rad`` are per axis (N m/rad, N m s/rad); the defaults are
    Kp_i = M_ii w^2 and Kd_i = 2 M_ii w with w = 2 pi 5 Hz and M the mass matrix at the target:
    each axis would be critically damped at 5 Hz if it were alone. M is not diagonal, so the axes
    push one another and the response is not that (an axis may overshoot); it still converges,
    by the Lyapunov function V = 1/2 qd^T M qd + 1/2 e^T Kp e, whose rate is -qd^T Kd qd. With
    ``gravity_compensation`` the controller adds g(q) (of the model with ``payload``), so that it
    holds the target without a steady error.
    """
    target = np.asarray(target_deg, dtype=float)
    _joint_array("target_deg", target)
    if kp_nm_rad is None or kd_nms_rad is None:
        inertia = np.diag(mass_matrix(target, payload=payload))
        wn = 2 * np.pi * 5.0
        kp = inertia * wn ** 2 if kp_nm_rad is None else np.asarray(kp_nm_rad, dtype=float)
        kd = 2 * inertia * wn if kd_nms_rad is None else np.asarray(kd_nms_rad, dtype=float)
    else:
        kp, kd = np.asarray(kp_nm_rad, dtype=float), np.asarray(kd_nms_rad, dtype=float)

    def control(t, q_deg, qd_deg_s):
        tau = kp * np.radians(target - q_deg) - kd * np.radians(qd_deg_s)
        return tau + gravity(q_deg, payload=payload) if gravity_compensation else tau

    control.target_deg = target
    return control


class Simulation:
    """The result of :func:`simulate`: times (s), axes (deg), speeds (deg/s), torques applied (N m)."""

    def __init__(self, t, axes_deg, vel_deg_s, torques_nm):
        self.t, self.axes_deg, self.vel_deg_s, self.torques_nm = t, axes_deg, vel_deg_s, torques_nm

    def energy(self, payload=None):
        """Kinetic plus potential energy (J) at every sample."""
        kin, pot = energy(self.axes_deg, self.vel_deg_s, payload=payload)
        return kin + pot


def simulate(axes_deg, vel_deg_s=0.0, duration_s=1.0, dt_s=1e-3, control=None, damping_nms_rad=0.0, payload=None):
    """Integrate the arm's motion with the brakes off: classical 4th-order Runge-Kutta, fixed step.

    ``control(t, q_deg, qd_deg_s) -> tau`` (N m) is held over each step (a digital
    controller sampling at 1/dt_s); without one the drives give no torque and the arm falls.
    ``damping_nms_rad`` (one value or one per axis) adds viscous friction -b qd; the step
    must stay short against I / b of the light wrist axes, or the integration diverges
    (a FloatingPointError says so). Without damping and
    control the total energy stays constant to the integrator's error: in a 1 s fall from
    rest at dt 1 ms it drifts by about 2e-10 of the kinetic energy the fall reaches (the
    tests hold it to 1e-7; RK4's error grows as dt^4).

    >>> sim = simulate([0, -90, 90, 0, 0, 0], duration_s=0.2)
    >>> sim.axes_deg.shape, bool(sim.axes_deg[-1, 2] > 100)     # the forearm drops: A3 grows
    ((201, 6), True)
    """
    import pinocchio as pin

    q0 = _joint_array("axes_deg", axes_deg).reshape(6)
    v0 = _joint_array("vel_deg_s", vel_deg_s, (6,)).reshape(6)
    if not (np.isfinite(duration_s) and duration_s > 0 and np.isfinite(dt_s) and 0 < dt_s <= duration_s):
        raise ValueError(f"simulate: need 0 < dt_s ({dt_s}) <= duration_s ({duration_s})")
    n = int(round(duration_s / dt_s))
    m, d = _model(payload)
    b = np.broadcast_to(np.asarray(damping_nms_rad, dtype=float), (6,))

    def f(q, v, tau):
        return v, pin.aba(m, d, q, v, tau - b * v)   # noqa: B023

    t = np.arange(n + 1) * dt_s
    Q, V, T = np.empty((n + 1, 6)), np.empty((n + 1, 6)), np.zeros((n + 1, 6))
    q, v = q0.copy(), v0.copy()
    Q[0], V[0] = q, v
    for k in range(n):
        tau = np.zeros(6) if control is None else np.asarray(
            control(t[k], np.degrees(q), np.degrees(v)), dtype=float)
        T[k] = tau
        k1q, k1v = f(q, v, tau)
        k2q, k2v = f(q + 0.5 * dt_s * k1q, v + 0.5 * dt_s * k1v, tau)
        k3q, k3v = f(q + 0.5 * dt_s * k2q, v + 0.5 * dt_s * k2v, tau)
        k4q, k4v = f(q + dt_s * k3q, v + dt_s * k3v, tau)
        q = q + dt_s / 6.0 * (k1q + 2 * k2q + 2 * k3q + k4q)
        v = v + dt_s / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            raise FloatingPointError(f"simulate: the integration diverged at t = {t[k + 1]:.4g} s; "
                                     f"dt_s = {dt_s} is too long for these gains or this damping")
        Q[k + 1], V[k + 1] = q, v
    if control is not None:
        T[n] = control(t[n], np.degrees(q), np.degrees(v))
    return Simulation(t, np.degrees(Q), np.degrees(V), T)


def planar_2r_model(l1_m=1.0, l2_m=0.6, m1_kg=10.0, m2_kg=6.0, g_m_s2=GRAVITY_M_S2):
    """A pinocchio model of the planar 2R arm of seed 4.1.1 standing in a vertical plane.

    Both joints turn about z; link i is a thin uniform rod of length li along its x axis
    (centre of mass at li / 2, inertia mi li^2 / 12 about it); gravity points along -y, so
    theta1 = 0 holds the arm level. Returns ``(model, data)``; q is (theta1, theta2) in rad.
    :func:`kr5lib.symbolic.planar_2r_dynamics` derives the same arm's equations by Lagrange.
    """
    import pinocchio as pin

    mdl = pin.Model()
    parent = 0
    for i, (length, mass, x0) in enumerate(((l1_m, m1_kg, 0.0), (l2_m, m2_kg, l1_m))):
        placement = pin.SE3(np.eye(3), np.array([x0, 0.0, 0.0]))
        jid = mdl.addJoint(parent, pin.JointModelRZ(), placement, f"joint{i + 1}")
        inertia = pin.Inertia(mass, np.array([length / 2, 0.0, 0.0]),
                              np.diag([1e-12, mass * length ** 2 / 12, mass * length ** 2 / 12]))
        mdl.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
        parent = jid
    mdl.gravity.linear = np.array([0.0, -g_m_s2, 0.0])
    return mdl, mdl.createData()


def computed_torque_controller(reference, wn_hz=5.0, payload=None, model_payload="same"):
    """Computed-torque control, tau = M(q) (qdd* + Kd ed + Kp e) + h(q, qd), as ``f(t, q_deg, qd_deg_s)``.

    ``reference(t)`` returns the wanted (q*, qd*, qdd*) in deg, deg/s, deg/s^2; e = q* - q. With
    the model exact, the error obeys ed' + Kd ed + Kp e = 0 on every axis apart, with
    Kp = w^2 and Kd = 2 w (w = 2 pi ``wn_hz``): critically damped, decoupled. ``model_payload``
    is the payload the controller believes in ("same": the one the arm carries, ``payload``).
    """
    believed = payload if isinstance(model_payload, str) and model_payload == "same" else model_payload
    w = 2 * np.pi * wn_hz
    kp, kd = w ** 2, 2 * w

    def control(t, q_deg, qd_deg_s):
        q_ref, qd_ref, qdd_ref = (np.asarray(v, dtype=float) for v in reference(t))
        e, ed = np.radians(q_ref - q_deg), np.radians(qd_ref - qd_deg_s)
        a = np.radians(qdd_ref) + kd * ed + kp * e
        return mass_matrix(q_deg, payload=believed) @ a + bias(q_deg, qd_deg_s, payload=believed)

    return control


def torque_jump(axes_deg, acc_jump_deg_s2, payload=None):
    """The step of the joint torques (N m) when the accelerations jump by ``acc_jump_deg_s2`` at once: M(q) dqdd.

    Speeds and angles do not jump, so neither do the Coriolis and gravity terms: the torque
    jumps by exactly M(q) times the acceleration's jump (in rad/s^2), however finely it is
    sampled. The trapezoid of chapter 06 has such jumps at the ends of its ramps.

    >>> float(torque_jump([0, -90, 90, 0, 0, 0], [0, 0, 30, 0, 0, 0])[2].round(2)) > 0
    True
    """
    return mass_matrix(axes_deg, payload=payload) @ np.radians(np.asarray(acc_jump_deg_s2, dtype=float))


def newton_euler(axes_deg, vel_deg_s=0.0, acc_deg_s2=0.0, payload=None):
    """Inverse dynamics by the recursive Newton-Euler algorithm written out in numpy (one pose, N m).

    The same as :func:`torques` (pinocchio's RNEA), for reading: the link inertias and the joint
    placements are taken from the pinocchio model, every joint turns about its frame's z.

    * outwards, link by link: angular velocity w_i = R^T w_(i-1) + z qd_i, angular acceleration
      dw_i = R^T dw_(i-1) + (R^T w_(i-1)) x z qd_i + z qdd_i, the joint origin's acceleration
      a_i = R^T (a_(i-1) + dw_(i-1) x p + w_(i-1) x (w_(i-1) x p)), starting from a_0 = -gravity
      (the base accelerating upwards stands for gravity pulling down), and the centre of mass's
      a_c = a_i + dw_i x c + w_i x (w_i x c);
    * inwards: the force f_i = m a_c + R f_(i+1) and the moment about the joint
      n_i = I dw + w x I w + c x m a_c + R n_(i+1) + p x R f_(i+1); the torque is tau_i = z . n_i.
    """
    m, _ = _model(payload)
    q = _joint_array("axes_deg", axes_deg).reshape(6)
    qd = _joint_array("vel_deg_s", vel_deg_s, (6,)).reshape(6)
    qdd = _joint_array("acc_deg_s2", acc_deg_s2, (6,)).reshape(6)
    z = np.array([0.0, 0.0, 1.0])
    w, dw, a = np.zeros(3), np.zeros(3), -np.asarray(m.gravity.linear, dtype=float)
    Rs, ps, fs, ns = [], [], [], []
    for i in range(6):
        X = m.jointPlacements[i + 1]
        c, s = np.cos(q[i]), np.sin(q[i])
        R = X.rotation @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        p = X.translation
        a = R.T @ (a + np.cross(dw, p) + np.cross(w, np.cross(w, p)))
        wp = R.T @ w
        w = wp + z * qd[i]
        dw = R.T @ dw + np.cross(wp, z * qd[i]) + z * qdd[i]
        inertia = m.inertias[i + 1]
        com, I, mass = inertia.lever, inertia.inertia, inertia.mass
        ac = a + np.cross(dw, com) + np.cross(w, np.cross(w, com))
        Rs.append(R), ps.append(p)
        fs.append(mass * ac)
        ns.append(I @ dw + np.cross(w, I @ w) + np.cross(com, mass * ac))
    tau = np.empty(6)
    f_next, n_next = np.zeros(3), np.zeros(3)
    for i in range(5, -1, -1):
        f = fs[i] + (Rs[i + 1] @ f_next if i < 5 else 0.0)
        n = ns[i] + (Rs[i + 1] @ n_next + np.cross(ps[i + 1], Rs[i + 1] @ f_next) if i < 5 else 0.0)
        tau[i] = n[2]
        f_next, n_next = f, n
    return tau


def mass_matrix_from_jacobians(axes_deg, payload=None):
    """M(q) = sum over the links of m J_v^T J_v + J_w^T R I R^T J_w (kg m^2), from each link's Jacobian.

    The kinetic energy is 1/2 qd^T M qd, and link i's is 1/2 m |v_c|^2 + 1/2 w^T (R I R^T) w with
    v_c = J_v qd the velocity of its centre of mass and w = J_w qd; the columns of J_v and J_w
    are those of chapter 05, z_j x (c - o_j) and z_j, for the axes j up to i. Held to CRBA.
    """
    import pinocchio as pin

    m, d = _model(payload)
    q = _joint_array("axes_deg", axes_deg).reshape(6)
    pin.forwardKinematics(m, d, q)
    z = [d.oMi[j + 1].rotation[:, 2] for j in range(6)]
    o = [d.oMi[j + 1].translation for j in range(6)]
    M = np.zeros((6, 6))
    for i in range(6):
        X, inertia = d.oMi[i + 1], m.inertias[i + 1]
        c = X.translation + X.rotation @ inertia.lever
        Jv, Jw = np.zeros((3, 6)), np.zeros((3, 6))
        for j in range(i + 1):
            Jv[:, j] = np.cross(z[j], c - o[j])
            Jw[:, j] = z[j]
        Iw = X.rotation @ inertia.inertia @ X.rotation.T
        M += inertia.mass * Jv.T @ Jv + Jw.T @ Iw @ Jw
    return M

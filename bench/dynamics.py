"""Speed of the inverse dynamics along a trajectory on this machine.

A 10,000-sample trajectory (every axis on a cycloid between two random poses within
Table 4.1, 10 s at 1 kHz) goes through dynamics.torques (pinocchio's RNEA, one call per
sample); also timed: the mass matrix along the same samples and a 1 s simulation of the
free fall (RK4, 1 ms, four ABA calls per step). Each figure is the best of several
repeats. Targets: RNEA along the 10,000 samples in under 50 ms, and at most 1.2 times a bare
loop of pinocchio.rnea over the same samples in radians, measured in the same run (with and
without the rated 5 kg payload on the flange).
"""
import numpy as np
from timing import best

from kr5lib import dynamics, kuka, trajectory


def main():
    rng = np.random.default_rng(0)
    a0, a1 = rng.uniform(kuka.LIMITS[:, 0], kuka.LIMITS[:, 1], (2, 6))
    t = np.linspace(0.0, 10.0, 10_000)
    p = trajectory.cycloid(a0, a1, 10.0, t)
    t_rnea = best(lambda: dynamics.torques(p.q, p.qd, p.qdd))
    P = dynamics.RATED_PAYLOAD
    t_load = best(lambda: dynamics.torques(p.q, p.qd, p.qdd, payload=P))
    import pinocchio as pin

    m, d = dynamics.payload_model(None)
    q, v, a = (np.ascontiguousarray(np.radians(x)) for x in (p.q, p.qd, p.qdd))

    def bare():
        out = np.empty_like(q)
        for k in range(len(q)):
            out[k] = pin.rnea(m, d, q[k], v[k], a[k])
        return out

    t_bare = best(bare)
    assert np.allclose(bare(), dynamics.torques(p.q, p.qd, p.qdd))
    t_crba = best(lambda: dynamics.mass_matrix(p.q))
    t_sim = best(lambda: dynamics.simulate(kuka.HOME, duration_s=1.0, dt_s=1e-3), repeat=3)
    print(f"RNEA along 10,000 samples   {t_rnea * 1e3:7.2f} ms  ({t_rnea / 1e4 * 1e6:.2f} us per sample; target < 50 ms)")
    print(f"bare pinocchio.rnea loop    {t_bare * 1e3:7.2f} ms  (dynamics.torques: {t_rnea / t_bare:.2f} x; target <= 1.2 x)")
    print(f"RNEA with the 5 kg payload  {t_load * 1e3:7.2f} ms  ({t_load / t_bare:.2f} x the bare loop)")
    print(f"CRBA along 10,000 samples   {t_crba * 1e3:7.2f} ms")
    print(f"free fall, 1 s at 1 ms RK4  {t_sim * 1e3:7.2f} ms")


if __name__ == "__main__":
    main()

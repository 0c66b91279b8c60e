"""Compare a replayed program with what was intended (chapter 09, seed Fig. 4.10-4.11).

>>> import numpy as np
>>> miss = via_point_blend([100.0, 0.0], [0.0, 100.0], [400.0, 400.0])
>>> round(miss.tau, 6), miss.miss_deg.round(4).tolist()
(0.25, [3.125, 3.125])
"""
from __future__ import annotations

from collections import namedtuple

import numpy as np

__all__ = ["seed_loop_points", "Blend", "via_point_blend", "CycloidError", "intended_cycloid", "cycloid_error", "read_log_csv"]

def seed_loop_points(q0, qf, duration_s, steps):
    """The points of the seed's own cycloid loop (Appendix A), mistakes included, and their times.

    ``FOR I = 1 TO N STEP 2``, point ``q0 + (qf - q0) ((I+1)/(N-1) - SIN(I*360/(N-1))/6.2831853)``;
    the time of point I is taken as I T / N, where the seed meant it to be. Returns (t (k,), q (k,)).

    >>> t, q = seed_loop_points(60.0, 120.0, 3.0, 100)
    >>> len(q), round(float(q[-1]), 3)          # 50 points, the last one beyond 120
    (50, 120.606)
    """
    I = np.arange(1, steps + 1, 2)
    frac = (I + 1) / (steps - 1) - np.sin(np.radians(I * 360.0 / (steps - 1))) / 6.2831853
    return I * duration_s / steps, q0 + (qf - q0) * frac


Blend = namedtuple("Blend", "tau miss_deg")
Blend.__doc__ = """A via-point blend: its time tau (s) and how far each axis misses the point (deg)."""


def via_point_blend(v_in, v_out, amax):
    """The blend at a via point between two C_PTP moves, as the replay models it.

    The velocity of every axis changes linearly from ``v_in`` to ``v_out`` (deg/s, one per axis)
    in the shortest time the accelerations ``amax`` (deg/s^2) allow, the same time tau for all
    axes, centred on the via point; each axis passes the point at ``tau |v_out - v_in| / 8``.

        tau = max_j |v_out,j - v_in,j| / a_j,        miss_j = tau |v_out,j - v_in,j| / 8
    """
    dv = np.asarray(v_out, float) - np.asarray(v_in, float)
    tau = float(np.max(np.abs(dv) / np.asarray(amax, float)))
    return Blend(tau, tau * np.abs(dv) / 8.0)


CycloidError = namedtuple("CycloidError", "t0 duration angle_deg velocity_rms_pct velocity_max_pct")
CycloidError.__doc__ = """How far a replayed cycloid is from eq. 4.5-4.6 on one axis.

t0 (s) when it starts; duration (s) it took; angle_deg the largest angle error; velocity_rms_pct
and velocity_max_pct the rms and largest velocity error in percent of the intended peak speed."""


def intended_cycloid(t, q0, qf, duration, t0):
    """Eq. 4.5-4.6 at the log's times t, starting at t0: a Profile of (len(t), 6) arrays."""
    from kr5lib import trajectory
    return trajectory.cycloid(np.asarray(q0, float), np.asarray(qf, float), float(duration),
                              np.asarray(t, float) - t0)


def cycloid_error(log, q0, qf, duration, t0, axis=None):
    """The :class:`CycloidError` of the replayed ``log`` against the cycloid q0 -> qf in ``duration``.

    ``t0`` is when the cycloid starts (the time its first target's predecessor is reached);
    ``axis`` (0..5) defaults to the axis that moves most. The cycloid's end is taken as the
    time the log reaches qf for good.
    """
    q0 = np.asarray(q0, float)
    qf = np.asarray(qf, float)
    j = int(np.argmax(np.abs(qf - q0))) if axis is None else int(axis)
    ideal = intended_cycloid(log.t, q0, qf, duration, t0)
    peak = 2.0 * abs(qf[j] - q0[j]) / duration
    dv = log.axes_vel[:, j] - ideal.qd[:, j]
    window = (log.t >= t0) & (log.t <= t0 + 1.5 * duration)
    arrived = np.flatnonzero(np.abs(log.axes[:, j] - qf[j]) > 1e-9)
    end = log.t[arrived[-1] + 1] if len(arrived) and arrived[-1] + 1 < len(log.t) else log.t[-1]
    return CycloidError(float(t0), float(end - t0), float(np.abs(log.axes[window, j] - ideal.q[window, j]).max()),
                        float(100 * np.sqrt(np.mean(dv[window] ** 2)) / peak),
                        float(100 * np.abs(dv[window]).max() / peak))


def read_log_csv(text, measured=False):
    """The RSI-like CSV (:meth:`kr5lib.krl.replay.Log.csv_text`) back as (t (N,), axes (N, 6), pose (N, 6)),
    the commanded values; with ``measured`` also the measured axes (N, 6) (NaN for a log without them).
    Lines starting with ``#`` (the controller profile the log was planned with) are skipped.

    >>> t, q, p, m = read_log_csv("t_s,A1,A2,A3,A4,A5,A6,X,Y,Z,A,B,C\\n0,1,2,3,4,5,6,7,8,9,10,11,12\\n", measured=True)
    >>> q.tolist(), bool(np.isnan(m).all())
    ([[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]], True)
    """
    rows = [r for r in text.splitlines() if r.strip() and not r.startswith("#")]     # '#': comment lines
    if not rows or not rows[0].startswith("t_s,"):
        raise ValueError("not a replay log: the header line must be t_s,A1,...")
    cols = rows[0].split(",")
    data = np.array([[float(v) for v in r.split(",")] for r in rows[1:]]).reshape(-1, len(cols))
    if measured:
        meas = data[:, 13:19] if len(cols) >= 19 else np.full((len(data), 6), np.nan)
        return data[:, 0], data[:, 1:7], data[:, 7:13], meas
    return data[:, 0], data[:, 1:7], data[:, 7:13]

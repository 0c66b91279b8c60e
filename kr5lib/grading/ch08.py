"""Graded tasks of chapter 08, KRL generation (seed 4.2.2-4.2.3, eq. 4.5-4.6, Appendix A).

Expected values come from :mod:`kr5lib.krl`: ``emit.cycloid_steps`` (the points and whole
percents of the C_PTP cycloid), ``emit.emit`` (the PTP fold and the E6POS line of the .dat) and
``program.check_name``. A line of KRL that differs is reported by the part that differs, never
by printing the expected line when graded.

>>> from kr5lib.grading.core import lookup
>>> lookup("08.cycloid_percent").points
2
"""
import re

import numpy as np

from kr5lib import kuka
from kr5lib.grading.core import Mismatch, case_rng, expect_close, graded, show, task
from kr5lib.krl import emit
from kr5lib.krl.program import KRL_KEYWORDS, Program, ProgramError, check_name


def _cases(seed):
    rng = case_rng(seed)
    cases = [([-90, -90, 60, 0, 90, 0], [-90, -90, 120, 0, 90, 0], 3.0, 100),      # the seed's Fig. 4.10
             ([0, -90, 90, 0, 30, 0], [-40, -60, 90, 10, 30, -90], 2.0, 20),        # negative directions
             ([10, -80, 100, 0, 0, 0], [10, -80, 100, 0, 0, 0.5], 1.0, 5),
             # the middle step of every axis wants exactly 12.5 %: 13 as KRL rounds, 12 as numpy does
             ([0, -90, 90, 0, 0, 0], [24, -66, 128.75, 45.625, 80.5, 141], 2.0, 5)]
    for _ in range(2):
        q0 = rng.uniform(kuka.LIMITS[:, 0] + 10, kuka.LIMITS[:, 1] - 10).round(1)
        qf = rng.uniform(kuka.LIMITS[:, 0] + 10, kuka.LIMITS[:, 1] - 10).round(1)
        T = float(max(np.max(2 * np.abs(qf - q0) / kuka.VMAX) * 1.5, 0.5).round(2))
        cases.append((q0.tolist(), qf.tolist(), T, int(rng.integers(2, 60))))
    return cases


@task("08.cycloid_points", points=2, title="the end point of every C_PTP step of the cycloid, eq. 4.5",
      forbid=("kr5lib.krl",))
def _check_cycloid_points(answer):
    for q0, qf, T, N in _cases(701):
        call = f"cycloid_points({q0}, {qf}, {T:g}, {N})"
        got = answer(np.array(q0, float), np.array(qf, float), T, N)
        expect_close(call, got, emit.cycloid_steps(q0, qf, T, N)[0], atol=1e-6)


@task("08.cycloid_percent", points=2, title="the whole-percent $VEL_AXIS of every C_PTP step, eq. 4.6",
      forbid=("kr5lib.krl",))
def _check_cycloid_percent(answer):
    for q0, qf, T, N in _cases(702):
        call = f"cycloid_percent({q0}, {qf}, {T:g}, {N})"
        got = answer(np.array(q0, float), np.array(qf, float), T, N)
        want = emit.cycloid_steps(q0, qf, T, N)[1]
        expect_close(call, got, want, atol=1e-9)
        g = np.asarray(got)
        if not np.all(g == np.round(g)):
            raise Mismatch(f"{call} should hold whole percents, got {show(g)}")


def _fold_of(k, vel):
    p = Program("X").home(kuka.HOME)
    for i in range(k):
        p.ptp([5.0 * (i + 1), -90, 90, 0, 0, 0], vel)
    src, _ = emit.emit(p)
    lines = src.split("\r\n")
    start = lines.index(next(l for l in lines if l.startswith(f";FOLD PTP P{k} ")))
    end = lines.index(";ENDFOLD", start)
    return lines[start:end + 1]


_PARTS = re.compile(r"[A-Za-z0-9_$.+-]+|[^\sA-Za-z0-9_$.+-]")


def _line_difference(call, i, got, want):
    """A Mismatch for line i: which part differs (the expected line only in the self-check).

    KRL is not case sensitive and indentation does not matter."""
    if got is None:
        return Mismatch(f"{call}: line {i} is missing" + ("" if graded() else f": it should be {want!r}"))
    if want is None:
        return Mismatch(f"{call}: line {i} {got!r} is one too many: the lines should have ended")
    g, w = _PARTS.findall(got.upper()), _PARTS.findall(want.upper())
    k = next((k for k in range(max(len(g), len(w))) if k >= len(g) or k >= len(w) or g[k] != w[k]), None)
    mine = _PARTS.findall(got)
    if k is None:          # the same parts, other spacing
        where = "its spacing between the parts"
    elif k >= len(g):
        where = f"it ends too early, after {' '.join(mine[-3:])!r}"
    elif k >= len(w):
        where = f"it goes on after the end, from {mine[k]!r}"
    else:
        where = f"part {k + 1}, {mine[k]!r}" + (f" (after {' '.join(mine[max(0, k - 2):k])!r})" if k else "")
    msg = f"{call}: line {i} {got!r} differs at {where}"
    if not graded():
        msg += f"; it should be {want!r}"
    return Mismatch(msg)


def _expect_lines(call, got, want):
    """Raise Mismatch unless the lines got (a list of strings or one string) are the lines want."""
    if isinstance(got, str):
        got = got.splitlines()
    if not isinstance(got, (list, tuple)):
        raise Mismatch(f"{call} should return a list of lines, got {got!r}")
    lines = [str(l).strip() for l in got if str(l).strip()]
    exp = [l.strip() for l in want]
    for i in range(max(len(lines), len(exp))):
        g = lines[i] if i < len(lines) else None
        e = exp[i] if i < len(exp) else None
        if g is None or e is None or " ".join(g.upper().split()) != " ".join(e.upper().split()):
            raise _line_difference(call, i + 1, g, e)


@task("08.ptp_fold", points=2, title="one PTP fold of KRL, as the generator writes it", forbid=("kr5lib.krl",))
def _check_ptp_fold(answer):
    # halves: 12.5 and 2.5 go up (Python's round() takes them to the even 12 and 2), 33.6 is not cut to 33
    cases = [(1, 25), (3, 100), (12, 7), (2, 33.4), (5, 99.5), (4, 12.5), (7, 2.5), (9, 33.6)]
    rng = case_rng(703)
    cases += [(int(rng.integers(1, 31)), float(rng.integers(1, 100)) + 0.5), (int(rng.integers(1, 31)),
              round(float(rng.uniform(1, 100)), 1))]
    for k, vel in cases:
        _expect_lines(f"ptp_fold({k}, {vel:g})", answer(k, vel), _fold_of(k, vel))


@task("08.krl_name", points=1, title="is it a valid KRL program name?", forbid=("kr5lib.krl",))
def _check_krl_name(answer):
    names = ["KUKASRC", "kukasrc", "P_1", "$MY", "_X", "A" * 24, "A" * 25, "1ST", "MY-PROG", "", "END",
             "for", "PICK PLACE", "TOOL2", "Ä", "Wait", "x" * 23 + "1", "9" * 3, "A.B"]
    rng = case_rng(704)
    alphabet = np.array(list("ABCXYZ_$019abz-"))
    while len(names) < 25:
        name = "".join(rng.choice(alphabet, int(rng.integers(1, 28))))
        if name.upper() not in KRL_KEYWORDS:      # the notebook lists the keywords it needs, not all of them
            names.append(name)
    for name in names:
        try:
            check_name(name)
            want = True
        except ProgramError:
            want = False
        got = answer(name)
        if got is not want:
            if not isinstance(got, bool):
                raise Mismatch(f"is_krl_name({name!r}) should be True or False, got {got!r}")
            raise Mismatch(f"is_krl_name({name!r}) " + ("is wrong" if graded() else f"should be {want}") + f", got {got!r}")


def _e6pos_line_of(k, axes):
    """The .dat line the generator writes for point k at the flange pose of axes, with their S and T."""
    s, t = kuka.status_turn(axes)
    return f"DECL E6POS XP{k}={emit._pos_value(kuka.forward(np.asarray(axes, float)), s, t)}"


@task("08.e6pos_line", points=2, title="the E6POS line of a point in the .dat, with its S and T",
      forbid=("kr5lib.krl",))
def _check_e6pos_line(answer):
    rng = case_rng(705)
    # HOME; A1 a hair above 0 (Y and A round to -0.000000, which is written 0.0); the overhead area
    # (S bit 0); every axis negative (T 63, S bit 2); numbers that need all six decimals
    cases = [(1, [0.0, -90.0, 90.0, 0.0, 0.0, 0.0]), (4, [1e-8, -90.0, 90.0, 0.0, 20.0, 0.0]),
             (2, [0.0, -150.0, 90.0, 0.0, 30.0, 0.0]), (3, [-10.0, -100.0, -5.0, -20.0, -30.0, -40.0]),
             (11, [12.345678, -80.123456, 100.5, 3.25, 45.0, 0.001])]
    lo, hi = np.maximum(kuka.LIMITS[:, 0], -150), np.minimum(kuka.LIMITS[:, 1], 150)
    cases += [(int(rng.integers(1, 30)), rng.uniform(lo, hi).round(3).tolist()) for _ in range(3)]
    for k, axes in cases:
        want = _e6pos_line_of(k, axes)
        _expect_lines(f"e6pos_line({k}, {axes})", [answer(k, list(axes))], [want])

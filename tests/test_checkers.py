"""Every checker against the solution notebook's own answer and the near misses students write.

The right answers are the functions of solutions/NN_*.ipynb, run here in-process (their definition
cells only), so the solutions stay the one source. Each near miss is a wrong answer of a kind the
task text warns about; its checker must reject it with a Mismatch, in the self-check and when graded
(a grader's secret mixed into the drawn cases). The fixed cases on the boundaries are what make them
fail whatever is drawn.
"""
import ast
import math
import re
from pathlib import Path

import nbformat
import numpy as np
import pytest

from kr5lib import dh, dynamics, kuka, trajectory, velocity
from kr5lib.grading import core

ROOT = Path(__file__).resolve().parents[1]
SOLUTIONS = sorted((ROOT / "solutions").glob("*.ipynb"))
SECRETS = [None, 20260917]
_DEFINITIONS = (ast.Import, ast.ImportFrom, ast.FunctionDef, ast.Assign)


def _namespace(path: Path) -> dict:
    """The names the solution notebook's definition cells make (imports, constants, functions)."""
    ns = {"__name__": f"solution_{path.stem}"}
    for cell in nbformat.read(path, as_version=4).cells:
        if cell.cell_type != "code" or "grading.check(" in cell.source or "grading.summary(" in cell.source:
            continue
        if cell.source.lstrip().startswith("%"):
            continue
        tree = ast.parse(cell.source)
        if tree.body and all(isinstance(n, _DEFINITIONS) for n in tree.body):
            exec(compile(tree, f"{path.name}", "exec"), ns)
    return ns


_NS = {p.name[:2]: _namespace(p) for p in SOLUTIONS}
_CHECKED = {m.group(1): (p.name[:2], m.group(2)) for p in SOLUTIONS
            for c in nbformat.read(p, as_version=4).cells
            for m in re.finditer(r'grading\.check\("([0-9]{2}\.\w+)", (\w+)\)', c.source)}


def solution(task_id):
    chapter, name = _CHECKED[task_id]
    return _NS[chapter][name]


@pytest.fixture(params=SECRETS, ids=["self-check", "graded"])
def secret(request, monkeypatch):
    monkeypatch.setattr(core, "_SECRET", request.param)
    return request.param


def _rejects(task_id, answer):
    """The checker's message for a wrong answer (it must raise, with a Mismatch or the answer's error)."""
    with pytest.raises(Exception) as info:
        core.lookup(task_id).checker(answer)
    assert not isinstance(info.value, (AssertionError, RuntimeError, KeyError)), info.value
    return str(info.value)


@pytest.mark.parametrize("task_id", sorted(_CHECKED))
def test_the_solution_passes_its_checker(task_id, secret):
    core.lookup(task_id).checker(solution(task_id))


def test_every_task_has_near_misses():
    assert sorted(NEAR_MISSES) == sorted(_CHECKED) == sorted(t.id for c in _NS for t in core.tasks_of(c))


# --- the near misses, by task ---------------------------------------------------------------------------

def _s(task_id):
    return lambda *a: solution(task_id)(*a)


def _chain_reversed(thetas, table):
    T = np.eye(4)
    for th, (b, a, al) in zip(thetas, table):
        T = dh.dh_transform(th, b, a, al) @ T
    return T


def _two_r_ik_arctan(x, y, l1, l2):
    rows = []
    for t2 in solution("03.elbow_angles")(x, y, l1, l2):
        rows.append([np.arctan2(y, x) - np.arctan(l2 * np.sin(t2) / (l1 + l2 * np.cos(t2))), t2])
    return np.array(rows)


def _status_turn(overhead=True, phi=kuka.PHI_DEG, a5_zero_negative=False, t_zero_negative=False):
    def f(axes):
        s, t = solution("04.status_turn")(axes)
        a = np.asarray(axes, float)
        s = (s & 0b110) | (s & 1 if overhead else 0)
        s = (s & 0b101) | (2 * int(a[2] >= phi))
        if a5_zero_negative:
            s = (s & 0b011) | (4 * int(a[4] <= 0))
        if t_zero_negative:
            t = sum(1 << i for i in range(6) if a[i] <= 0)
        return s, t
    return f


def _closest_by(key):
    def f(solutions, current):
        d = np.asarray(solutions, float) - np.asarray(current, float)
        return np.asarray(solutions, float)[int(np.argmin(key(d)))]
    return f


def _first_violation(vmax_cmp, pick="first"):
    def f(t, qd):
        too_fast = vmax_cmp(np.asarray(qd), kuka.VMAX)
        rows = np.flatnonzero(too_fast.any(axis=1))
        if len(rows) == 0:
            return None
        k = rows[0]
        axis = int(np.argmax(too_fast[k])) if pick == "first" else int(np.argmax(np.abs(qd[k]) - kuka.VMAX))
        return axis, float(t[k])
    return f


def _first_range_violation(inclusive=False, base=1, as_index=False, furthest=False):
    def f(t, axes):
        q = np.asarray(axes, float)
        lo, hi = kuka.LIMITS[:, 0], kuka.LIMITS[:, 1]
        out = ((q <= lo) | (q >= hi)) if inclusive else ((q < lo) | (q > hi))
        rows = np.flatnonzero(out.any(axis=1))
        if len(rows) == 0:
            return None
        k = rows[0]
        axis = int(np.argmax(np.maximum(lo - q[k], q[k] - hi))) if furthest else int(np.argmax(out[k]))
        return (float(k) if as_index else float(t[k])), axis + base
    return f


def _lin_without_ramps(p0, p1, vel, acc, t):
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    L = np.linalg.norm(p1 - p0)
    return p0 + np.minimum(1000 * vel * np.asarray(t) / L, 1.0)[:, None] * (p1 - p0)


def _lin_never_triangular(p0, p1, vel, acc, t):
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    L, v, a = np.linalg.norm(p1 - p0), 1000.0 * vel, 1000.0 * acc
    ramp = v / a
    T = L / v + ramp
    t = np.clip(np.asarray(t, float), 0, T)
    d = np.where(t < ramp, 0.5 * a * t ** 2, np.where(t <= T - ramp, 0.5 * a * ramp ** 2 + v * (t - ramp),
                                                      L - 0.5 * a * (T - t) ** 2))
    return p0 + (d / L)[:, None] * (p1 - p0)


def _circle_arccos(p0, pa, p1):
    c, r, _ = solution("07.circle_through")(p0, pa, p1)
    a, b = np.asarray(p0) - c, np.asarray(p1) - c
    return c, r, float(np.degrees(np.arccos(np.clip(a @ b / (r * r), -1, 1))))


def _percent(rounding=lambda x: math.floor(x + 0.5), floor1=True):
    def f(q0, qf, T, N):
        delta = np.abs(np.asarray(qf, float) - np.asarray(q0, float))
        out = np.zeros((N, 6), dtype=int)
        for i in range(1, N + 1):
            speed = delta * (1 - math.cos(2 * math.pi * (i - 0.5) / N)) / T
            for j in range(6):
                p = int(rounding(100 * speed[j] / kuka.VMAX[j]))
                out[i - 1, j] = max(1, p) if floor1 else p
        return out
    return f


def _fold(rounding):
    """The generator's fold with the speed rounded the student's way, in all three places it stands."""
    def f(k, vel):
        v = rounding(vel)
        lines = solution("08.ptp_fold")(k, vel)
        return [re.sub(r"(Vel=|5:|BAS\(#PTP_PARAMS,)\d+", lambda m: f"{m.group(1)}{v}", line) for line in lines]
    return f


def _e6pos(real=None, swap=False):
    def f(k, axes):
        line = solution("08.e6pos_line")(k, axes)
        if real is not None:
            pose = kuka.forward(np.asarray(axes, float))
            head, rest = line.split("{", 1)
            parts = rest.split(",")
            for i, (n, v) in enumerate(zip("XYZABC", pose)):
                parts[i] = f"{n} {real(v)}"
            line = head + "{" + ",".join(parts)
        if swap:
            s, t = kuka.status_turn(axes)
            line = line.replace(f"S {s},T {t},", f"S {t},T {s},")
        return line
    return f


def _step_count(rounding=lambda x: np.floor(x + 0.5), floor1=True, most=lambda T: math.floor(T / 0.012 + 1e-9)):
    def f(axis, dq, T, bound):
        vmax = kuka.VMAX[axis]
        for N in range(2, int(most(T)) + 1):
            ends = np.abs(dq) / T * (1 - np.cos(2 * np.pi * np.arange(N + 1) / N))
            mid = np.abs(dq) / T * (1 - np.cos(2 * np.pi * (np.arange(1, N + 1) - 0.5) / N))
            pct = np.asarray(rounding(100 * mid / vmax), float)      # whole percents, rounded element by element
            pct = np.maximum(1, pct) if floor1 else pct
            gap = np.maximum(np.abs(pct * vmax / 100 - ends[:-1]), np.abs(pct * vmax / 100 - ends[1:]))
            if 100 * gap.max() / (2 * abs(dq) / T) <= bound:
                return N
        return None
    return f


def _cycloid_error(window=1.5, zero_after=True, peak_factor=2.0):
    def f(t, vel, q0, qf, T, t0):
        s = np.asarray(t) - t0
        inside = (s >= 0) & (s <= T) if zero_after else (s >= 0)
        ideal = np.where(inside, (qf - q0) / T * (1 - np.cos(2 * np.pi * np.clip(s, 0, None) / T)), 0.0)
        w = (s >= 0) & (s <= window * T)
        return 100 * np.sqrt(np.mean((np.asarray(vel)[w] - ideal[w]) ** 2)) / (peak_factor * abs(qf - q0) / T)
    return f


def _seam(variant):
    from kr5lib.krl.program import Program

    def f(targets, start):
        p = Program("SEAM").home(kuka.HOME if variant == "home" else start, vel_pct=50)
        current = np.asarray(start, float)
        order = {"reversed": targets[::-1], "skip_last": targets[:-1]}.get(variant, targets)
        for pose in order:
            current = kuka.closest(kuka.inverse(pose), current)
            p.ptp(current, vel_pct=50, approx=(variant == "approx"))
        return p.go_home(50)
    return f


def _krl_name(max_len=23, keywords=True, case_sensitive=False, digit_first=False):
    def f(name):
        kw = solution("08.krl_name").__globals__["KEYWORDS"]
        first = "[A-Za-z0-9_$]" if digit_first else "[A-Za-z_$]"
        if not re.fullmatch(first + r"[A-Za-z0-9_$]*", name) or len(name) > max_len:
            return False
        return not keywords or (name if case_sensitive else name.upper()) not in kw
    return f


NEAR_MISSES = {
    "01.dh_transform": {"transposed": lambda *a: solution("01.dh_transform")(*a).T,
                        "alpha negated": lambda th, b, a, al: solution("01.dh_transform")(th, b, a, -al),
                        "b and a swapped": lambda th, b, a, al: solution("01.dh_transform")(th, a, b, al)},
    "01.chain_forward": {"multiplied in reverse": _chain_reversed},
    "01.two_r_position": {"theta2 absolute": lambda t1, t2, l1, l2: (l1 * np.cos(t1) + l2 * np.cos(t2),
                                                                     l1 * np.sin(t1) + l2 * np.sin(t2))},
    "02.kuka_to_dh": {"A3 + 90": lambda a: solution("02.kuka_to_dh")(a) + [0, 0, 180, 0, 0, 0],
                      "no signs": lambda a: np.asarray(a, float) - [0, 0, 90, 0, 0, 0]},
    "02.flange_position": {"seed table as printed": lambda a: dh.KR5_ARC_SEED.forward(np.radians(
                               solution("02.kuka_to_dh")(a)))[:3, 3] * 1000,
                           "in metres": lambda a: solution("02.flange_position")(a) / 1000},
    "02.abc_angles": {"A and C swapped": lambda R: solution("02.abc_angles")(R)[::-1],
                      "B from arccos": lambda R: solution("02.abc_angles")(R) * [1, 0, 1] + [0, np.degrees(
                          np.arccos(np.clip(np.hypot(R[0, 0], R[1, 0]), -1, 1))), 0]},
    "03.elbow_angles": {"the same branch twice": lambda *a: np.abs(solution("03.elbow_angles")(*a)),
                        "in degrees": lambda *a: np.degrees(solution("03.elbow_angles")(*a))},
    "03.two_r_ik": {"plain arctan": _two_r_ik_arctan},
    "03.reachable": {"strict rims": lambda x, y, l1, l2: bool(abs(l1 - l2) < np.hypot(x, y) < l1 + l2),
                     "no hole": lambda x, y, l1, l2: bool(np.hypot(x, y) <= l1 + l2),
                     "no abs": lambda x, y, l1, l2: bool(l1 - l2 <= np.hypot(x, y) <= l1 + l2)},
    "04.rotation_abc": {"Rx Ry Rz": lambda a, b, c: _rxyz(a, b, c),
                        "radians": lambda a, b, c: kuka.abc_to_matrix(np.degrees([a, b, c]))},
    "04.wrist_centre": {"along z": lambda p: np.asarray(p[:3]) - 115.0 * kuka.abc_to_matrix(p[3:])[:, 2],
                        "forward instead of back": lambda p: np.asarray(p[:3]) + 115.0 * kuka.abc_to_matrix(p[3:])[:, 0]},
    "04.status_turn": {"no overhead bit": _status_turn(overhead=False), "phi = 11 deg": _status_turn(phi=11.0),
                       "A5 = 0 counted negative": _status_turn(a5_zero_negative=True),
                       "an axis at 0 counted negative": _status_turn(t_zero_negative=True),
                       "swapped": lambda a: solution("04.status_turn")(a)[::-1]},
    "04.closest": {"Euclidean": _closest_by(lambda d: np.sum(d * d, axis=1)),
                   "sum of times": _closest_by(lambda d: np.sum(np.abs(d) / kuka.VMAX, axis=1)),
                   "degrees, not time": _closest_by(lambda d: np.max(np.abs(d), axis=1)),
                   "no tie break": _closest_by(lambda d: np.max(np.abs(d) / kuka.VMAX, axis=1))},
    "06.cycloid": {"velocity without 1/tf": lambda q0, qf, tf, t: (solution("06.cycloid")(q0, qf, tf, t)[0],
                                                                   solution("06.cycloid")(q0, qf, tf, t)[1] * tf),
                   "sine not divided by 2 pi": lambda q0, qf, tf, t: (
                       q0 + (np.asarray(t) / tf - np.sin(2 * np.pi * np.asarray(t) / tf)) * (qf - q0),
                       solution("06.cycloid")(q0, qf, tf, t)[1])},
    "06.trapezoid_timing": {"no abs": lambda d, v, a: solution("06.trapezoid_timing")(d, v, a) if d >= 0
                            else (d / v + v / a, v / a),
                            "never triangular": lambda d, v, a: (abs(d) / v + v / a, v / a)},
    "06.ptp_sync": {"speed percent ignored": lambda q0, q1, vel: solution("06.ptp_sync")(q0, q1, 100.0),
                    "leading axis by degrees": lambda q0, q1, vel: (
                        solution("06.ptp_sync")(q0, q1, vel)[0], int(np.argmax(np.abs(np.subtract(q1, q0)))))},
    "06.first_violation": {"no abs": _first_violation(lambda qd, v: qd > v),
                           "VMAX itself counted": _first_violation(lambda qd, v: np.abs(qd) >= v),
                           "the axis most too fast": _first_violation(lambda qd, v: np.abs(qd) > v, pick="most"),
                           "(time, axis)": lambda t, qd: (lambda r: r if r is None else r[::-1])(
                               solution("06.first_violation")(t, qd))},
    "07.tcp_trace": {"A, B, C": lambda axes: kuka.forward(np.asarray(axes, float))[..., 3:],
                     "offset by a tool": lambda axes: solution("07.tcp_trace")(axes) + [0, 0, 100.0]},
    "07.path_length": {"straight distance": lambda p: float(np.linalg.norm(np.asarray(p)[-1] - np.asarray(p)[0]))},
    "07.first_range_violation": {"the limit itself counted": _first_range_violation(inclusive=True),
                                 "axis from 0": _first_range_violation(base=0),
                                 "the sample's index": _first_range_violation(as_index=True),
                                 "the axis furthest out": _first_range_violation(furthest=True)},
    "07.peak_speed_percent": {"signed maximum": lambda t, q: np.gradient(np.asarray(q), np.asarray(t), axis=0).max(axis=0)
                              / kuka.VMAX * 100,
                              "a fraction": lambda t, q: solution("07.peak_speed_percent")(t, q) / 100},
    "07.lin_position": {"no ramps": _lin_without_ramps,
                        "mm/s taken for m/s": lambda p0, p1, v, a, t: solution("07.lin_position")(p0, p1, v / 1000, a / 1000, t),
                        "never triangular": _lin_never_triangular},
    "07.circle_through": {"arccos angle": _circle_arccos,
                          "radians": lambda *p: solution("07.circle_through")(*p)[:2] + (
                              np.radians(solution("07.circle_through")(*p)[2]),)},
    "08.cycloid_points": {"I / (N - 1)": lambda q0, qf, T, N: np.asarray(q0) + (
                              (np.arange(1, N + 1)[:, None] / (N - 1)) - np.sin(2 * np.pi * np.arange(1, N + 1)[:, None] / N)
                              / (2 * np.pi)) * (np.asarray(qf) - np.asarray(q0)),
                          "the start of each step": lambda q0, qf, T, N: np.vstack(
                              [q0, solution("08.cycloid_points")(q0, qf, T, N)[:-1]])},
    "08.cycloid_percent": {"np.round": _percent(rounding=np.round), "no 1 % floor": _percent(floor1=False),
                           "cut, not rounded": _percent(rounding=int)},
    "08.ptp_fold": {"round()": _fold(round), "int()": _fold(int),
                    "no BAS line": lambda k, vel: [l for l in solution("08.ptp_fold")(k, vel) if "BAS" not in l]},
    "08.krl_name": {"24 characters refused": _krl_name(), "keywords allowed": _krl_name(max_len=24, keywords=False),
                    "keywords only in capitals": _krl_name(max_len=24, case_sensitive=True),
                    "a digit first": _krl_name(max_len=24, digit_first=True)},
    "08.e6pos_line": {"%g numbers": _e6pos(real=lambda x: f"{x:g}"),
                      "-0.0 kept": _e6pos(real=lambda x: f"{x:.6f}".rstrip("0").replace(".", ".", 1) + (
                          "0" if f"{x:.6f}".rstrip("0").endswith(".") else "")),
                      "S and T swapped": _e6pos(swap=True)},
    "09.krl_int": {"round()": lambda x: round(x), "int()": lambda x: int(x),
                   "floor(x + 0.5) for negatives too": lambda x: math.floor(x + 0.5)},
    "09.blend": {"signed miss": lambda vi, vo, a: (solution("09.blend")(vi, vo, a)[0],
                                                   solution("09.blend")(vi, vo, a)[1] * np.sign(np.subtract(vo, vi))),
                 "miss / 4": lambda vi, vo, a: (solution("09.blend")(vi, vo, a)[0], solution("09.blend")(vi, vo, a)[1] * 2)},
    "09.cycloid_error": {"window t0 .. t0 + T": _cycloid_error(window=1.0),
                         "eq. 4.6 after the end": _cycloid_error(zero_after=False),
                         "peak |dq| / T": _cycloid_error(peak_factor=1.0)},
    "09.read_log": {"the pose columns": lambda text: (solution("09.read_log")(text)[0],
                                                      np.array([r.split(",") for r in text.strip().splitlines()
                                                                         if r[:1].isdigit() or r[:1] == "-"],
                                                               float)[:, 7:13])},
    "09.step_count": {"unrounded speeds": _step_count(rounding=lambda x: x),
                      "no 1 % floor": _step_count(floor1=False),
                      "steps shorter than 12 ms": _step_count(most=lambda T: 2000),
                      "N < T / 0.012": _step_count(most=lambda T: math.ceil(T / 0.012) - 1)},
    "11.approach_pose": {"along z": lambda p, d: np.r_[np.asarray(p[:3]) - d * kuka.abc_to_matrix(p[3:])[:, 2], p[3:]],
                         "forward, not back": lambda p, d: np.r_[np.asarray(p[:3]) + d * kuka.abc_to_matrix(p[3:])[:, 0],
                                                                 p[3:]]},
    "11.seam_program": {"C_PTP through the targets": _seam("approx"), "in reverse": _seam("reversed"),
                        "the last target left out": _seam("skip_last"), "starts at HOME": _seam("home"),
                        "not a program": lambda targets, start: [list(t) for t in targets]},
}

# The near misses of the step-by-step 6R tasks and of chapters 05 and 10 are written beside the tests
# that explain them; every one of them is also held here, in the self-check and graded.
from test_checkers_05_10 import NEAR_MISSES as NEAR_MISSES_05_10  # noqa: E402
from test_ik_teaching import student_arm, student_wrist  # noqa: E402

NEAR_MISSES.update({
    "04.arm_angles": {"120 mm forgotten": student_arm(a3=0.0), "180 mm forgotten": student_arm(a1=0.0),
                      "from the floor": student_arm(b1=0.0), "elbow sign swapped": student_arm(swap_elbow=True),
                      "theta3 = delta - 90 + q2": student_arm(theta3_sign=+1),
                      "theta1 + 180 with r unturned": student_arm(turn_r=False)},
    "04.wrist_angles": {"theta4 sign": student_wrist(sign4=-1), "theta6 sign": student_wrist(sign6=-1),
                        "flip ignored": student_wrist(use_flip=False),
                        "singular below 1e-3": student_wrist(singular_below=1e-3),
                        "singularity not handled": student_wrist(singular_below=-1.0)},
})
NEAR_MISSES.update(NEAR_MISSES_05_10)


# The calibration tasks of chapter 07: the 4-point TCP's stacked system solved with a slip, and the
# 3-point base with its axes mixed up or not orthogonalised (with the textbook A, B, C of an orthonormal R).
def _tcp_solve(rotation=lambda R: R, first=None, unknowns=slice(0, 3)):
    def f(flange_poses):
        P = np.asarray(flange_poses, dtype=float)[:first]
        n = len(P)
        R = rotation(kuka.abc_to_matrix(P[:, 3:]))
        A = np.hstack([R.reshape(3 * n, 3), -np.tile(np.eye(3), (n, 1))])
        return np.linalg.lstsq(A, -P[:, :3].reshape(3 * n), rcond=None)[0][unknowns]
    return f


def _tcp_three_differences(flange_poses):
    P = np.asarray(flange_poses, dtype=float)[:3]
    R = kuka.abc_to_matrix(P[:, 3:])
    A = np.vstack([R[i] - R[0] for i in (1, 2)])
    return np.linalg.lstsq(A, np.concatenate([P[0, :3] - P[i, :3] for i in (1, 2)]), rcond=None)[0]


def _base_y_taken_as_is(origin, x_point, xy_point):
    p1, p2, p3 = (np.asarray(p, dtype=float) for p in (origin, x_point, xy_point))
    x, y = (p2 - p1) / np.linalg.norm(p2 - p1), (p3 - p1) / np.linalg.norm(p3 - p1)
    R = np.column_stack([x, y, np.cross(x, y)])
    return np.r_[p1, np.degrees([np.arctan2(R[1, 0], R[0, 0]), np.arctan2(-R[2, 0], np.hypot(R[0, 0], R[1, 0])),
                                 np.arctan2(R[2, 1], R[2, 2])])]


NEAR_MISSES.update({
    "07.tcp_4point": {"the tip in the world": _tcp_solve(unknowns=slice(3, 6)),
                      "only 3 poses' differences": _tcp_three_differences,
                      "R transposed": _tcp_solve(rotation=lambda R: np.swapaxes(R, -1, -2)),
                      "B negated": lambda p: solution("07.tcp_4point")(np.asarray(p, float) * [1, 1, 1, 1, -1, 1]),
                      "the first 4 poses only": _tcp_solve(first=4)},
    "07.base_3point": {"X and Y swapped": lambda o, x, xy: solution("07.base_3point")(o, xy, x),
                       "the third point as +Y exactly": _base_y_taken_as_is,
                       "(P3 - P1) x x for z": lambda o, x, xy: solution("07.base_3point")(
                           o, x, 2 * np.asarray(o, float) - np.asarray(xy, float)),      # z and y flip
                       "A, B, C in radians": lambda *p: np.r_[solution("07.base_3point")(*p)[:3],
                                                              np.radians(solution("07.base_3point")(*p)[3:])]},
})


def _rxyz(a, b, c):
    a, b, c = np.radians([a, b, c])
    Rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    Ry = np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
    Rx = np.array([[1, 0, 0], [0, np.cos(c), -np.sin(c)], [0, np.sin(c), np.cos(c)]])
    return Rx @ Ry @ Rz


@pytest.mark.parametrize("task_id, kind", [(t, k) for t in sorted(NEAR_MISSES) for k in NEAR_MISSES[t]])
def test_a_near_miss_is_rejected(task_id, kind, secret):
    _rejects(task_id, NEAR_MISSES[task_id][kind])


# --- what the messages say -------------------------------------------------------------------------------

def test_a_graded_text_task_says_which_part_differs_not_what_it_should_be(monkeypatch):
    monkeypatch.setattr(core, "_SECRET", 7)
    msg = _rejects("08.ptp_fold", NEAR_MISSES["08.ptp_fold"]["round()"])
    assert "Vel=12" in msg and "part" in msg and "Vel=13" not in msg and "should be" not in msg
    monkeypatch.setattr(core, "_SECRET", None)
    assert "Vel=13" in _rejects("08.ptp_fold", NEAR_MISSES["08.ptp_fold"]["round()"])


@pytest.mark.parametrize("task_id, kind, expected", [
    ("04.status_turn", "no overhead bit", "(3, 2)"), ("09.krl_int", "round()", "INT 3"),
    ("06.first_violation", "the axis most too fast", "it should be (0"), ("09.step_count", "no 1 % floor", "should be")])
def test_a_graded_message_hides_the_expected_answer(task_id, kind, expected, monkeypatch):
    assert expected in _rejects(task_id, NEAR_MISSES[task_id][kind])
    monkeypatch.setattr(core, "_SECRET", 11)
    msg = _rejects(task_id, NEAR_MISSES[task_id][kind])
    assert expected not in msg and "wrong" in msg


def test_status_turn_names_the_wrong_bit():
    assert "overhead bit" in _rejects("04.status_turn", NEAR_MISSES["04.status_turn"]["no overhead bit"])
    assert "elbow bit" in _rejects("04.status_turn", NEAR_MISSES["04.status_turn"]["phi = 11 deg"])


def test_a_seam_program_that_misses_a_target_names_it_and_how_far():
    msg = _rejects("11.seam_program", NEAR_MISSES["11.seam_program"]["the last target left out"])
    assert "target 3" in msg and "mm" in msg


def test_a_seam_program_may_be_a_program_or_its_krl_texts_and_input_errors_name_the_line():
    from kr5lib.krl import emit
    core.lookup("11.seam_program").checker(_seam("as taught"))
    core.lookup("11.seam_program").checker(lambda targets, start: emit.emit(_seam("as taught")(targets, start)))
    msg = _rejects("11.seam_program", lambda t, s: "HOME AXIS 0 -90 90 0 0 0\nTRAP AXIS 0 -90 90 0 0\n")
    assert "your input text:2" in msg


def test_the_graded_cases_differ_from_the_self_check_cases(monkeypatch):
    from kr5lib.grading import ch04
    seen = []
    for secret in (None, 1, 2):
        monkeypatch.setattr(core, "_SECRET", secret)
        seen.append(ch04._poses(2, 402)[1])
    assert seen[0] != seen[1] != seen[2]


# --- hints that name the slip ----------------------------------------------------------------------------
from kr5lib.grading import hints  # noqa: E402


def _scaled(task_id, factor, index=None):
    """The solution's answer with a unit slip: every number (or item `index` of a tuple) times factor."""
    def f(*a):
        out = solution(task_id)(*a)
        if index is None:
            return np.asarray(out, float) * factor
        return tuple(np.asarray(v, float) * factor if i == index else v for i, v in enumerate(out))
    return f


DEG = np.pi / 180.0
HINTS = [
    ("02.kuka_to_dh", "radians", _scaled("02.kuka_to_dh", DEG), "are in radians; the task asks for degrees"),
    ("02.flange_position", "metres", _scaled("02.flange_position", 1e-3), "are in m; the task asks for mm"),
    ("02.abc_angles", "radians", _scaled("02.abc_angles", DEG), "are in radians; the task asks for degrees"),
    ("03.elbow_angles", "degrees", _scaled("03.elbow_angles", 1 / DEG), "are in degrees; the task asks for radians"),
    ("03.two_r_ik", "degrees", _scaled("03.two_r_ik", 1 / DEG), "are in degrees; the task asks for radians"),
    ("04.rotation_abc", "degrees fed to cos", NEAR_MISSES["04.rotation_abc"]["radians"],
     "went into cos and sin in degrees"),
    ("04.arm_angles", "radians", _scaled("04.arm_angles", DEG), "theta1, theta2 and theta3 are in radians"),
    ("06.cycloid", "the angle in radians", _scaled("06.cycloid", DEG, index=0), "are in radians"),
    ("06.cycloid", "rad/s where deg/s", _scaled("06.cycloid", DEG, index=1), "are in rad/s; the task asks for deg/s"),
    ("07.tcp_trace", "metres", _scaled("07.tcp_trace", 1e-3), "are in m; the task asks for mm"),
    ("07.peak_speed_percent", "a fraction", NEAR_MISSES["07.peak_speed_percent"]["a fraction"], "fractions"),
    ("07.peak_speed_percent", "rad/s over VMAX", _scaled("07.peak_speed_percent", DEG), "rad/s"),
    ("07.lin_position", "mm/s taken for m/s", NEAR_MISSES["07.lin_position"]["mm/s taken for m/s"],
     "went in as mm/s and mm/s^2"),
    ("07.lin_position", "m/s scaled twice", lambda p0, p1, v, a, t: solution("07.lin_position")(p0, p1, v * 1000,
                                                                                                 a * 1000, t),
     "scaled by 1000 too many"),
    ("07.lin_position", "metres", _scaled("07.lin_position", 1e-3), "are in m; the task asks for mm"),
    ("07.circle_through", "radians", NEAR_MISSES["07.circle_through"]["radians"], "is in radians"),
    ("07.base_3point", "A, B, C in radians", NEAR_MISSES["07.base_3point"]["A, B, C in radians"], "are in radians"),
]


@pytest.mark.parametrize("task_id, kind, answer, words", HINTS, ids=[f"{h[0]}-{h[1]}" for h in HINTS])
def test_a_unit_slip_is_named(task_id, kind, answer, words, secret):
    msg = _rejects(task_id, answer)
    assert words in msg, msg
    assert not msg.endswith("..."), f"the message is cut: {msg}"


def test_a_jacobian_column_built_from_the_next_frame_is_named():
    """Chapter 05's slip on arrays: column i of the Jacobian takes z_i and o_i (frame i, before joint
    i + 1 turns); built from frame i + 1 (or i - 1) it is named, the right one is not."""
    theta = np.radians([10.0, -80.0, 100.0, 20.0, 40.0, 30.0])
    frames = [np.eye(4)]
    for k in range(6):
        frames.append(frames[-1] @ dh.dh_transform(theta[k], dh.KR5_ARC.b[k], dh.KR5_ARC.a[k], dh.KR5_ARC.alpha[k]))
    p = frames[-1][:3, 3]

    def column(j):
        z, o = frames[j][:3, 2], frames[j][:3, 3]
        return np.r_[np.cross(z, p - o), z]

    for i in range(1, 5):
        slips = hints.frame_slips({j: column(j) for j in (i - 1, i, i + 1)}, right=i)
        assert hints.name_slip(column(i), slips, 1e-9) is None
        said = hints.name_slip(column(i + 1), slips, 1e-9)
        assert said and f"built from frame {i + 1}" in said and f"frame {i}" in said, said
        assert f"built from frame {i - 1}" in hints.name_slip(column(i - 1), slips, 1e-9)


# --- no graded message gives the expected value away ------------------------------------------------------
# Each near miss of chapters 01-04, 06-09 and 11 is graded; the case it failed on is the last call the
# checker made, and the right answer to that call (the solution's) must not be readable in the message in
# any of the ways a number or a line is printed, unless the wrong answer returned that very value too.

LEAK_CHAPTERS = ("01", "02", "03", "04", "06", "07", "08", "09", "11")


def _numbers(value):
    if isinstance(value, str):
        return []
    if isinstance(value, dict):
        return [x for v in value.values() for x in _numbers(v)]
    if isinstance(value, (list, tuple)) and value and any(isinstance(v, (str, list, tuple, np.ndarray, dict)) for v in value):
        return [x for v in value for x in _numbers(v)]
    try:
        return [float(x) for x in np.ravel(np.asarray(value, dtype=float))]
    except (TypeError, ValueError):
        return []


def _lines(value):
    if isinstance(value, str):
        return value.splitlines()
    if isinstance(value, (list, tuple)):
        return [line for v in value for line in _lines(v)]
    return []


def _printed(x):
    """The ways a number is printed in a message: fixed to 2-6 places, 4-6 significant digits, numpy's."""
    forms = {f"{x:.{n}f}" for n in (2, 3, 4, 5, 6)} | {f"{x:.{n}g}" for n in (4, 5, 6)}
    forms |= {f.rstrip("0") for f in forms if "." in f}
    return {f for f in forms if sum(ch.isdigit() for ch in f) >= 4 and f.strip("-0.")}


def leaked(message, args, got, expected):
    """The printed forms of the expected value found in the message (none of them the answer's own, or the input's)."""
    mine = _numbers(got) + _numbers(args)
    printed_mine = set().union(*(_printed(abs(y)) for y in mine)) if mine else set()
    tokens = {t.lstrip("-") for t in re.findall(r"-?\d+(?:\.\d*)?(?:e[-+]?\d+)?", message)}
    tokens |= {t.rstrip("0") for t in tokens if "." in t}
    shown = set()
    exp, own = _numbers(expected), _numbers(got)
    # the expected values, and how far off the answer is (with the answer, the offset gives them back)
    offsets = [abs(y - x) for x, y in zip(exp, own)] if len(exp) == len(own) else []
    for x in exp + offsets:
        if any(abs(x - y) <= 1e-9 * max(1.0, abs(x)) for y in mine):
            continue
        shown |= {f for f in _printed(abs(x)) - printed_mine if f in tokens}
    mine_lines = set(_lines(got)) | set(_lines(args))
    shown |= {line for line in _lines(expected) if line.strip() and line not in mine_lines and line in message}
    return sorted(shown)


def test_the_leak_finder_finds_an_expected_value_and_an_offset():
    expected, got = np.array([2.4577, -0.5659]), np.array([2.0, -0.5659])
    assert leaked("f(1) should be [ 2.4577 -0.5659], got [ 2. -0.5659]", (1,), got, expected) == ["2.4577"]
    assert leaked("f(1) is off by 0.4577 at index [0]; got [ 2. -0.5659]", (1,), got, expected) == ["0.4577"]
    assert leaked("f(1) is wrong at index [0]; got [ 2. -0.5659]", (1,), got, expected) == []


def _last_call(answer):
    import copy

    seen = {}

    def recorder(*args):
        seen["args"] = copy.deepcopy(args)
        return answer(*args)
    return recorder, seen


LEAK_CASES = [(t, k) for t in sorted(NEAR_MISSES) if t[:2] in LEAK_CHAPTERS for k in NEAR_MISSES[t]] + \
             [(h[0], "hint: " + h[1]) for h in HINTS]


def _wrong(task_id, kind):
    return dict((f"hint: {h[1]}", h[2]) for h in HINTS if h[0] == task_id).get(kind) or NEAR_MISSES[task_id][kind]


@pytest.mark.parametrize("task_id, kind", LEAK_CASES)
def test_a_graded_message_does_not_show_the_expected_value(task_id, kind, monkeypatch):
    import copy

    monkeypatch.setattr(core, "_SECRET", 424242)
    answer, seen = _last_call(_wrong(task_id, kind))
    message = _rejects(task_id, answer)
    args = seen["args"]
    got = _wrong(task_id, kind)(*copy.deepcopy(args))
    expected = solution(task_id)(*copy.deepcopy(args))
    found = leaked(message, args, got, expected)
    assert found == [], f"the graded message shows {found} of the expected answer: {message}"
    if task_id[:2] in MY_MESSAGES:
        assert not message.endswith("..."), f"the message is cut: {message}"


MY_MESSAGES = ("01", "02", "03", "04", "06", "07")


@pytest.mark.parametrize("task_id, kind", [c for c in LEAK_CASES if c[0][:2] in MY_MESSAGES])
def test_a_self_check_message_is_not_cut_in_the_middle(task_id, kind):
    message = _rejects(task_id, _wrong(task_id, kind))
    assert not message.endswith("..."), f"the message is cut: {message}"

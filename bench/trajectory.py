"""Benchmark: a 10,000-sample LIN path turned into axes on one branch (target: under 50 ms).

Prints the best of several runs for each stage and for the whole path_axes call.
Run:  .venv/bin/python bench/trajectory.py
"""
import time

import numpy as np

from kr5lib import kuka
from kr5lib import trajectory as tr

N = 10_000
REPEAT = 7


def best_ms(fn):
    """Best wall time of REPEAT calls, in milliseconds."""
    times = []
    for _ in range(REPEAT):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1000.0 * min(times)


def main():
    start = np.array([-30.0, -100, 100, 20, 50, -40])
    P0 = kuka.forward(start)
    P1 = P0 + [150.0, 500.0, -250.0, 30.0, -20.0, 40.0]
    t = np.linspace(0.0, 2.0, N)
    s = tr.trapezoid(0.0, 1.0, 2.0, t).q
    F = tr.lin(P0, P1, s)
    poses = kuka.matrix_to_pose(F)
    path = tr.path_axes(F, start, t=t)
    assert path.ok, [v.message for v in path.problems]
    steps = np.max(np.abs(np.diff(path.axes, axis=0)))

    print(f"LIN path, {N} samples, {np.linalg.norm(P1[:3] - P0[:3]):.0f} mm in 2 s, best of {REPEAT}:")
    print(f"  lin() frames with slerp            {best_ms(lambda: tr.lin(P0, P1, s)):7.2f} ms")
    print(f"  kuka.inverse_batch (all 8 branches) {best_ms(lambda: kuka.inverse_batch(poses)):7.2f} ms")
    total = best_ms(lambda: tr.path_axes(F, start, t=t))
    print(f"  path_axes (branch, unwrap, checks)  {total:7.2f} ms   target < 50 ms: "
          f"{'met' if total < 50 else 'NOT met'}")
    print(f"  lin() + path_axes                   {best_ms(lambda: tr.path_axes(tr.lin(P0, P1, s), start, t=t)):7.2f} ms")
    print(f"  status S {path.status} all the way, largest axis step {steps:.4f} deg, "
          f"problems: {len(path.problems)}")


if __name__ == "__main__":
    main()

"""Tool and base compose in one place: kr5lib.kuka (flange_to_tcp, tcp_to_flange, and forward and
inverse with tool= and base=). No other module writes $BASE^-1 T $TOOL, or half of it, by hand.

The search reads every line of kr5lib's source for the three shapes such a composition takes:
an inverted matrix in a product, a product with a tool or a base operand, and the inverse of a
rigid transform written out (R^T (p - t)). Only the modules in ALLOWED may hold them.
"""
import re
from pathlib import Path

import numpy as np

from kr5lib import kuka

LIB = Path(__file__).resolve().parents[1] / "kr5lib"
#: the one module that composes frames
ALLOWED = {"kuka.py"}
#: lines elsewhere that match a shape but compose no tool or base, each with its reason
NOT_FRAMES = {
    ("velocity.py", "adjoint(np.linalg.inv(T)) @ space_jacobian"):
        "Modern Robotics' body Jacobian J_b = [Ad_{T^-1}] J_s, the textbook formula the chapter teaches",
}

PATTERNS = {
    "an inverted matrix in a product": re.compile(r"linalg\.inv\([^\n]*@|@[^\n]*linalg\.inv\("),
    "a product with a tool or a base": re.compile(
        r"(?i)\b[\w.]*(?:base|tool)[\w.]*(?:\([^()\n]*\))?(?:\[[^\]\n]*\])?\s*@(?![\w=])"
        r"|(?<![\w@])@\s*[\w.]*(?:base|tool)[\w.]*"),
    "a rigid inverse written out": re.compile(r"\[:3,\s*:3\]\.T\s*@\s*\([^\n]*-[^\n]*\[:3,\s*3\]"),
}


def hand_compositions(text):
    """[(line number, what, line)] of the lines of a source that compose frames by hand."""
    out = []
    for n, line in enumerate(text.splitlines(), 1):
        if line.lstrip().startswith("@"):
            continue                                   # a decorator (@functools...), no product
        for what, pattern in PATTERNS.items():
            if pattern.search(line):
                out.append((n, what, line.strip()))
                break
    return out


def test_the_search_finds_each_shape_and_passes_kuka_calls():
    found = hand_compositions("\n".join([
        "T = np.linalg.inv(self._frame('$BASE')) @ kuka.forward_matrix(q) @ self._frame('$TOOL')",
        "flange = base @ kuka.pose_to_matrix(pose) @ np.linalg.inv(tool)",
        "T0 = inv_base @ kuka.forward_matrix(q) @ tool",
        "return self.base @ F",
        "path = trajectory.path_axes(F @ self.inv_tool, start)",
        "p = base_T[:3, :3].T @ (p - base_T[:3, 3])",
        "T = kuka.flange_to_tcp(kuka.forward_matrix(q), tool=tool, base=base)",
        "flange = kuka.tcp_to_flange(T, tool, base)",
        "frames = self._robots[name] @ model.link_frames(q)",
        "R = T0[:3, :3].T @ T1[:3, :3]",
        "x @= tool_speed",
        "@functools.lru_cache(maxsize=None)",
    ]))
    assert [n for n, _, _ in found] == [1, 2, 3, 4, 5, 6]


def test_only_kuka_composes_tool_and_base():
    found = []
    for path in sorted(LIB.rglob("*.py")):
        if str(path.relative_to(LIB)) in ALLOWED:
            continue
        for n, what, line in hand_compositions(path.read_text(encoding="utf-8")):
            if any(path.name == f and text in line for f, text in NOT_FRAMES):
                continue
            found.append(f"{path.relative_to(LIB.parent)}:{n}: {what}: {line}")
    assert not found, "compose through kr5lib.kuka instead:\n" + "\n".join(found)


def test_kuka_composes_batches_of_frames_with_a_tool_and_a_base():
    # what a module needs instead of writing the products: the TCP in the base from the flange
    # in $ROBROOT and back, for one frame or a batch, with either frame or both (or neither)
    rng = np.random.default_rng(4)
    axes = rng.uniform(kuka.LIMITS[:, 0], kuka.LIMITS[:, 1], (50, 6))
    tool, base = [120.0, -5.0, 310.0, 10.0, 40.0, -3.0], [900.0, 250.0, -100.0, -30.0, 2.0, 5.0]
    F = kuka.forward_matrix(axes)
    Tt, Tb = kuka.pose_to_matrix(tool), kuka.pose_to_matrix(base)
    for t, b, want in ((tool, base, np.linalg.inv(Tb) @ F @ Tt), (tool, None, F @ Tt),
                       (None, base, np.linalg.inv(Tb) @ F), (None, None, F)):
        tcp = kuka.flange_to_tcp(F, tool=t, base=b)
        assert tcp.shape == (50, 4, 4)
        assert np.abs(tcp - want).max() < 1e-9
        assert np.abs(kuka.tcp_to_flange(tcp, tool=t, base=b) - F).max() < 1e-9
        assert np.abs(kuka.forward(axes, tool=t, base=b) - kuka.matrix_to_pose(want)).max() < 1e-9
        one = kuka.flange_to_tcp(F[7], tool=t, base=b)
        assert one.shape == (4, 4) and np.array_equal(one, tcp[7])

"""The KR 5 arc as a kinematic tree: the reference chain, its URDF, and pinocchio.

The robot is described once, in `CHAIN`: six revolute joints A1..A6 whose
values are the controller's axis angles (KUKA signs, radians inside), each
placed on its parent link by a URDF origin (xyz in metres, rpy in radians),
and a fixed frame `flange` that is KUKA's flange coordinate system (its x
axis points out of the flange). The same table

* gives every link frame with plain numpy (`link_frames`, used by kr5lib.viz
  so that drawing the robot needs no pinocchio),
* is written out as meshes/kr5_arc.urdf (`urdf_text`, `write_urdf`, with the inertials that
  kr5lib.meshes computes from the link meshes: meshes builds on this module, not the reverse),
* and is loaded back into pinocchio (`load`, `forward_matrix`), which is how
  the course cross-checks kuka.forward against an independent library.

Only this module imports pinocchio, and only inside `load`, so that
`import kr5lib.model` stays fast.

Example:
    >>> from kr5lib import model
    >>> T = model.link_frames([0, -90, 90, 0, 0, 0])   # (8, 4, 4), metres
    >>> ((T[-1][:3, 3] * 1000).round(1) + 0.0).tolist()        # the flange at HOME, mm
    [915.0, 0.0, 1120.0]
"""
from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from kr5lib.kuka import LIMITS, VMAX, VMAX_RATED

__all__ = [
    "CHAIN", "FLANGE_ORIGIN", "LINK_NAMES", "JOINT_NAMES", "LIMITS_DEG", "VMAX_DEG_S",
    "VMAX_RATED_DEG_S", "URDF_PATH", "MESH_DIR", "origin_matrix", "link_frames",
    "flange_matrix", "urdf_text", "write_urdf", "load", "forward_matrix",
    "MASS_KG",
]

# Repository's meshes/ folder (kr5lib is installed in editable mode from the repository).
MESH_DIR = Path(__file__).resolve().parent.parent / "meshes"
URDF_PATH = MESH_DIR / "kr5_arc.urdf"

PI = math.pi

# Link names, KUKA's own words for the parts: base frame, rotating column, link arm,
# arm, and the in-line wrist (forearm roll, wrist, mounting flange).
LINK_NAMES = ("base", "column", "link_arm", "arm", "forearm", "wrist", "mounting_flange")
JOINT_NAMES = ("A1", "A2", "A3", "A4", "A5", "A6")

# The reference chain (reference/kr5-arc.md): joint i sits on link i-1 at this origin,
# T_i = T_{i-1} Trans(xyz) Rz(yaw) Ry(pitch) Rx(roll) Rz(A_i).
CHAIN = (
    # joint, parent, child, xyz (m), rpy (rad)
    ("A1", "base", "column", (0.0, 0.0, 0.400), (PI, 0.0, 0.0)),
    ("A2", "column", "link_arm", (0.180, 0.0, 0.0), (PI / 2, 0.0, 0.0)),
    ("A3", "link_arm", "arm", (0.600, 0.0, 0.0), (0.0, 0.0, 0.0)),
    ("A4", "arm", "forearm", (0.0, -0.120, 0.0), (0.0, -PI / 2, 0.0)),
    ("A5", "forearm", "wrist", (0.0, 0.0, -0.620), (0.0, PI / 2, 0.0)),
    ("A6", "wrist", "mounting_flange", (0.0, 0.0, 0.0), (0.0, -PI / 2, 0.0)),
)
# The fixed KUKA flange frame on the A6 link.
FLANGE_ORIGIN = ((0.0, 0.0, -0.115), (0.0, PI / 2, -PI / 2))

# Seed Table 4.1 (deg, deg/s), defined once in kr5lib.kuka: the axis ranges, the lab's speeds
# (what $VEL_AXIS percents refer to) and the rated-payload speeds of the data sheet.
LIMITS_DEG, VMAX_DEG_S, VMAX_RATED_DEG_S = LIMITS, VMAX, VMAX_RATED

#: The manipulator's mass, "approx. 127 kg", from KUKA's KR 5 arc specification (basic
#: data), the figure the seed quotes in its chapter 1. KUKA publishes no masses or inertias
#: of the single links, so `kr5lib.meshes.link_inertials` computes them from the link meshes.
MASS_KG = 127.0


def _rot_x(a):
    c, s = np.cos(a), np.sin(a)
    one, zero = np.ones_like(c), np.zeros_like(c)
    return np.stack([np.stack([one, zero, zero], -1),
                     np.stack([zero, c, -s], -1),
                     np.stack([zero, s, c], -1)], -2)


def _rot_y(a):
    c, s = np.cos(a), np.sin(a)
    one, zero = np.ones_like(c), np.zeros_like(c)
    return np.stack([np.stack([c, zero, s], -1),
                     np.stack([zero, one, zero], -1),
                     np.stack([-s, zero, c], -1)], -2)


def _rot_z(a):
    c, s = np.cos(a), np.sin(a)
    one, zero = np.ones_like(c), np.zeros_like(c)
    return np.stack([np.stack([c, -s, zero], -1),
                     np.stack([s, c, zero], -1),
                     np.stack([zero, zero, one], -1)], -2)


def origin_matrix(xyz, rpy):
    """The 4x4 placement of a URDF origin: Trans(xyz) Rz(yaw) Ry(pitch) Rx(roll).

    Example:
        >>> origin_matrix((0, 0, 0.4), (0, 0, 0))[:3, 3].tolist()
        [0.0, 0.0, 0.4]
    """
    roll, pitch, yaw = (float(v) for v in rpy)
    T = np.eye(4)
    T[:3, :3] = _rot_z(np.float64(yaw)) @ _rot_y(np.float64(pitch)) @ _rot_x(np.float64(roll))
    T[:3, 3] = xyz
    return T


_ORIGINS = np.stack([origin_matrix(xyz, rpy) for _, _, _, xyz, rpy in CHAIN])
_FLANGE = origin_matrix(*FLANGE_ORIGIN)


def _as_axes_deg(axes_deg):
    axes = np.asarray(axes_deg, dtype=float)
    if axes.ndim == 0 or axes.shape[-1] != 6:
        raise ValueError(f"axes must have 6 values A1..A6 in the last dimension, got shape {axes.shape}")
    if not np.all(np.isfinite(axes)):
        raise ValueError(f"axes must be finite numbers, got {axes}")
    return axes


def link_frames(axes_deg):
    """Every link frame in the base frame: (..., 6) axes in deg -> (..., 8, 4, 4), metres.

    Rows 0..6 are the links of LINK_NAMES (base, column, ..., mounting_flange),
    row 7 is KUKA's flange frame. This is the reference chain evaluated with
    numpy, the product of one URDF origin and one Rz(A_i) per joint (the same
    homogeneous product as seed eq. 2.1, with the URDF's placements instead
    of DH rows).

    Example:
        >>> T = link_frames([0, 0, 0, 0, 0, 0])
        >>> ((T[7, :3, 3] * 1000).round(3) + 0.0).tolist()
        [1515.0, 0.0, 520.0]
    """
    axes = np.deg2rad(_as_axes_deg(axes_deg))
    batch = axes.shape[:-1]
    out = np.empty(batch + (8, 4, 4))
    T = np.broadcast_to(np.eye(4), batch + (4, 4)).copy()
    out[..., 0, :, :] = T
    for i in range(6):
        Rz = np.zeros(batch + (4, 4))
        Rz[..., :3, :3] = _rot_z(axes[..., i])
        Rz[..., 3, 3] = 1.0
        T = T @ _ORIGINS[i] @ Rz
        out[..., i + 1, :, :] = T
    out[..., 7, :, :] = T @ _FLANGE
    return out


def flange_matrix(axes_deg):
    """KUKA's flange frame in the base frame, (..., 6) deg -> (..., 4, 4) with mm.

    The same units as kuka.forward_matrix, so the two can be compared directly.

    Example:
        >>> (flange_matrix([0, -90, 90, 0, 0, 0])[:3, 3].round(6) + 0.0).tolist()
        [915.0, 0.0, 1120.0]
    """
    T = link_frames(axes_deg)[..., 7, :, :].copy()
    T[..., :3, 3] *= 1000.0
    return T


def _fmt(x):
    """A number as the URDF writes it: the shortest repr that reads back exactly, no -0."""
    text = repr(float(x) + 0.0)
    return text[:-2] if text.endswith(".0") else text


def _triple(v):
    return " ".join(_fmt(x) for x in v)


_COLORS = {
    "base": ("kuka_grey", (0.30, 0.31, 0.33, 1.0)),
    "mounting_flange": ("flange_steel", (0.72, 0.73, 0.75, 1.0)),
}
_ORANGE = ("kuka_orange", (1.0, 0.40, 0.0, 1.0))


def link_color(link):
    """The RGBA colour of a link (KUKA orange, a grey base, a steel flange)."""
    return _COLORS.get(link, _ORANGE)[1]


def urdf_text(inertials, mesh_prefix=""):
    """The URDF of the KR 5 arc as a string (deterministic, so it can be regenerated and compared).

    Joints A1..A6 are revolute about their z axes with the ranges and speeds of
    seed Table 4.1 in rad and rad/s (velocity = the lab's speed column, the one
    $VEL_AXIS percents refer to); each link has its STL mesh as visual; the
    fixed joint `flange_joint` carries the frame `flange`; each link's inertial is
    ``inertials[link]``, as :func:`kr5lib.meshes.link_inertials` computes them (masses from the
    meshes, 127 kg in all; meshes/kr5_arc.urdf is written by :func:`kr5lib.meshes.write_meshes`).

    Example:
        >>> zero = (1.0, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 1.0, 0.0, 1.0))
        >>> '<joint name="A1" type="revolute">' in urdf_text(dict.fromkeys(LINK_NAMES, zero))
        True
    """
    lines = ['<?xml version="1.0"?>',
             "<!-- KUKA KR 5 arc, generated by kr5lib.model.urdf_text(): do not edit by hand,",
             "     run `python -m kr5lib.meshes meshes` to regenerate. Joint values are the",
             "     controller's axis angles A1..A6 (KUKA signs) in radians; the frame `flange`",
             "     is KUKA's flange coordinate system. Limits and speeds: seed Table 4.1",
             "     (speeds: the lab's column; rated-payload speeds in each joint's comment).",
             "     Inertials: the link meshes as solids of one density, 127 kg in all (KUKA's",
             "     KR 5 arc specification gives approx. 127 kg); see meshes.link_inertials. -->",
             '<robot name="kr5_arc">']
    seen = set()
    for link in LINK_NAMES:
        name, rgba = _COLORS.get(link, _ORANGE)
        if name not in seen:
            seen.add(name)
            lines.append(f'  <material name="{name}"><color rgba="{_triple(rgba)}"/></material>')
    for link in LINK_NAMES:
        name, _ = _COLORS.get(link, _ORANGE)
        mass, com, (ixx, ixy, ixz, iyy, iyz, izz) = inertials[link]
        lines += [f'  <link name="{link}">',
                  "    <inertial>",
                  f'      <origin xyz="{_triple(com)}" rpy="0 0 0"/>',
                  f'      <mass value="{_fmt(mass)}"/>',
                  f'      <inertia ixx="{_fmt(ixx)}" ixy="{_fmt(ixy)}" ixz="{_fmt(ixz)}" '
                  f'iyy="{_fmt(iyy)}" iyz="{_fmt(iyz)}" izz="{_fmt(izz)}"/>',
                  "    </inertial>",
                  "    <visual>",
                  '      <origin xyz="0 0 0" rpy="0 0 0"/>',
                  f'      <geometry><mesh filename="{mesh_prefix}{link}.stl"/></geometry>',
                  f'      <material name="{name}"/>',
                  "    </visual>",
                  "  </link>"]
    lines.append('  <link name="flange"/>')
    for i, (joint, parent, child, xyz, rpy) in enumerate(CHAIN):
        lo, hi = np.deg2rad(LIMITS_DEG[i])
        v = math.radians(VMAX_DEG_S[i])
        lines += [f'  <joint name="{joint}" type="revolute">',
                  f"    <!-- range {LIMITS_DEG[i, 0]:g} .. {LIMITS_DEG[i, 1]:g} deg, "
                  f"{VMAX_DEG_S[i]:g} deg/s (rated payload {VMAX_RATED_DEG_S[i]:g} deg/s) -->",
                  f'    <parent link="{parent}"/>',
                  f'    <child link="{child}"/>',
                  f'    <origin xyz="{_triple(xyz)}" rpy="{_triple(rpy)}"/>',
                  '    <axis xyz="0 0 1"/>',
                  f'    <limit lower="{_fmt(lo)}" upper="{_fmt(hi)}" velocity="{_fmt(v)}" effort="0"/>',
                  "  </joint>"]
    xyz, rpy = FLANGE_ORIGIN
    lines += ['  <joint name="flange_joint" type="fixed">',
              '    <parent link="mounting_flange"/>',
              '    <child link="flange"/>',
              f'    <origin xyz="{_triple(xyz)}" rpy="{_triple(rpy)}"/>',
              "  </joint>",
              "</robot>", ""]
    return "\n".join(lines)


def write_urdf(inertials, path=URDF_PATH):
    """Write `urdf_text(inertials)` to path (default meshes/kr5_arc.urdf); returns the path."""
    path = Path(path)
    path.write_text(urdf_text(inertials), encoding="utf-8")
    return path


_LOADED = {}


def load(urdf_path=URDF_PATH):
    """The pinocchio model of the URDF and its data: (model, data), cached per path.

    Joint i of the model is A_i (pinocchio's joint 0 is the universe), the
    configuration q is the six axis angles in radians, and the frame
    `flange` is KUKA's flange.

    Example:
        >>> m, d = load()
        >>> [m.names[i] for i in range(1, 7)]
        ['A1', 'A2', 'A3', 'A4', 'A5', 'A6']
    """
    given = os.fspath(urdf_path)
    if given in _LOADED and os.path.isabs(given):      # an absolute path met before: no lookup of it again
        return _LOADED[given]
    key = os.fspath(Path(urdf_path).resolve())
    if key not in _LOADED:
        import pinocchio as pin  # only here: kinematics and KRL start without it

        if not Path(key).is_file():
            raise FileNotFoundError(f"{key}: no URDF here; run `python -m kr5lib.meshes meshes`")
        m = pin.buildModelFromUrdf(key)
        _LOADED[key] = (m, m.createData())
    if os.path.isabs(given):
        _LOADED[given] = _LOADED[key]
    return _LOADED[key]


def forward_matrix(axes_deg, frame="flange", urdf_path=URDF_PATH):
    """Pinocchio's placement of a frame at the given axes: (..., 6) deg -> (..., 4, 4), mm.

    An independent check of kuka.forward_matrix (which goes through the DH
    table of seed Table 2.1 and the angle map of Table 4.2).

    Example:
        >>> (forward_matrix([0, 0, 0, 0, 0, 0])[:3, 3].round(6) + 0.0).tolist()
        [1515.0, 0.0, 520.0]
    """
    import pinocchio as pin

    m, d = load(urdf_path)
    if not m.existFrame(frame):
        raise ValueError(f"no frame named {frame!r} in {urdf_path}")
    fid = m.getFrameId(frame)
    axes = np.deg2rad(_as_axes_deg(axes_deg))
    flat = axes.reshape(-1, 6)
    out = np.empty((flat.shape[0], 4, 4))
    for k, q in enumerate(flat):
        pin.framesForwardKinematics(m, d, q)
        out[k] = d.oMf[fid].homogeneous
    out[:, :3, 3] *= 1000.0
    return out.reshape(axes.shape[:-1] + (4, 4))

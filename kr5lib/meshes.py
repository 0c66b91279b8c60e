"""Link meshes of the KR 5 arc, built from the robot's dimensions with numpy.

The seed imported STL parts from RoboAnalyzer into SimMechanics (section
4.2.1); here every part is generated from a handful of primitives (cylinders,
cones, boxes, spheres and rounded plates), laid out with the dimensions of the
reference chain: A2 400 mm above the floor and 180 mm in front of A1, a
600 mm link arm, the forearm 120 mm above the A3 axis, 620 mm to the round
in-line wrist and 115 mm more to the flange.

Each link is designed in the base frame with all axes at 0 (the arm stretched
out forward, the pose of the chain's origins) and then moved into its own link
frame, which is what the URDF and kr5lib.viz expect. The files are binary
STL with deterministic bytes, so a test can regenerate them and compare.

Command line (regenerates meshes/*.stl and meshes/kr5_arc.urdf):

    python -m kr5lib.meshes meshes

Example:
    >>> from kr5lib import meshes
    >>> tri = meshes.link_triangles("wrist")      # (n, 3, 3) float, metres, wrist frame
    >>> tri.shape[1:]
    (3, 3)
"""
from __future__ import annotations

import struct
import sys
from pathlib import Path

import numpy as np

from kr5lib import model

__all__ = ["LINKS", "link_triangles", "link_triangles_at_zero", "stl_bytes", "read_stl",
           "write_meshes", "cylinder", "box", "sphere", "rounded_plate", "mass_properties",
           "link_volumes", "link_inertials"]

LINKS = model.LINK_NAMES


# --- primitives: each returns (n, 3, 3) triangles, counter-clockwise seen from outside ---

def _frame(axis):
    """Two unit vectors u, v with (u, v, axis) right-handed."""
    w = np.asarray(axis, float)
    w = w / np.linalg.norm(w)
    other = np.array([1.0, 0, 0]) if abs(w[0]) < 0.9 else np.array([0, 1.0, 0])
    u = np.cross(other, w)
    u /= np.linalg.norm(u)
    return u, np.cross(w, u), w


def cylinder(p0, p1, r0, r1=None, segments=32):
    """A closed cylinder (or cone frustum, r1 != r0) from point p0 to p1.

    Example:
        >>> cylinder((0, 0, 0), (0, 0, 1), 0.1, segments=8).shape
        (32, 3, 3)
    """
    r1 = r0 if r1 is None else r1
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    u, v, _ = _frame(p1 - p0)
    phi = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    ring = np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * v
    a, b = p0 + r0 * ring, p1 + r1 * ring
    a2, b2 = np.roll(a, -1, 0), np.roll(b, -1, 0)
    side = np.concatenate([np.stack([a, a2, b2], 1), np.stack([a, b2, b], 1)])
    c0 = np.broadcast_to(p0, a.shape)
    c1 = np.broadcast_to(p1, b.shape)
    caps = []
    if r0 > 0:
        caps.append(np.stack([c0, a2, a], 1))
    if r1 > 0:
        caps.append(np.stack([c1, b, b2], 1))
    return np.concatenate([side] + caps)


def box(lo, hi):
    """An axis-aligned box between corners lo and hi.

    Example:
        >>> box((0, 0, 0), (1, 2, 3)).shape
        (12, 3, 3)
    """
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    c = np.array([[lo[0] if i & 1 == 0 else hi[0],
                   lo[1] if i & 2 == 0 else hi[1],
                   lo[2] if i & 4 == 0 else hi[2]] for i in range(8)])
    quads = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    tris = []
    for a, b, cc, d in quads:
        tris += [(a, b, cc), (a, cc, d)]
    return c[np.array(tris)]


def sphere(center, r, segments=24, rings=12):
    """A UV sphere.

    Example:
        >>> sphere((0, 0, 0), 1.0, segments=8, rings=4).shape
        (48, 3, 3)
    """
    center = np.asarray(center, float)
    theta = np.linspace(0, np.pi, rings + 1)
    phi = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    st, ct = np.sin(theta), np.cos(theta)
    pts = center + r * np.stack([st[:, None] * np.cos(phi), st[:, None] * np.sin(phi),
                                 np.broadcast_to(ct[:, None], (rings + 1, segments))], -1)
    tris = []
    for i in range(rings):
        for j in range(segments):
            j2 = (j + 1) % segments
            p, q, s, t = pts[i, j], pts[i, j2], pts[i + 1, j], pts[i + 1, j2]
            if i > 0:
                tris.append((p, s, q))
            if i < rings - 1:
                tris.append((q, s, t))
    return np.array(tris)


def _hull(points):
    """Convex hull of 2D points, counter-clockwise (Andrew's monotone chain)."""
    pts = sorted(set(map(tuple, np.round(points, 12))))

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def rounded_plate(circles, plane_u, plane_v, offset0, offset1, segments=32):
    """A plate whose outline is the convex hull of circles, extruded along u x v.

    circles: [(cx, cy, r), ...] in the plane spanned by plane_u, plane_v (base
    coordinates are cx*u + cy*v); the plate spans offset0..offset1 along
    w = u x v. Two circles of different radii make the tapered, round-ended
    outline of a robot link.

    Example:
        >>> rounded_plate([(0, 0, 0.1), (0.5, 0, 0.05)], (1, 0, 0), (0, 0, 1), -0.05, 0.05).shape[1:]
        (3, 3)
    """
    u, v = np.asarray(plane_u, float), np.asarray(plane_v, float)
    w = np.cross(u, v)
    phi = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    pts = np.concatenate([np.stack([cx + r * np.cos(phi), cy + r * np.sin(phi)], -1)
                          for cx, cy, r in circles])
    outline = _hull(pts)
    ring = outline[:, 0:1] * u + outline[:, 1:2] * v
    a, b = ring + offset0 * w, ring + offset1 * w
    a2, b2 = np.roll(a, -1, 0), np.roll(b, -1, 0)
    side = np.concatenate([np.stack([a, a2, b2], 1), np.stack([a, b2, b], 1)])
    fan = [np.stack([np.broadcast_to(a[0], a[1:-1].shape), a[2:], a[1:-1]], 1),
           np.stack([np.broadcast_to(b[0], b[1:-1].shape), b[1:-1], b[2:]], 1)]
    return np.concatenate([side] + fan)


# --- the links, in the base frame with all axes at 0 (metres) ---
# Landmarks of the chain at zero: A2 at (0.18, 0, 0.40), A3 at (0.78, 0, 0.40), the A4 axis
# along x at z = 0.52, A5 at (1.40, 0, 0.52), the flange face at x = 1.515.

Y = (0.0, 1.0, 0.0)
X = (1.0, 0.0, 0.0)
Z = (0.0, 0.0, 1.0)


def _xz_plate(circles, y0, y1, segments=36):
    """A rounded plate in the x-z plane (circles (x, z, r)) between y0 and y1."""
    return rounded_plate(circles, X, Z, -y1, -y0, segments)


def _base():
    return np.concatenate([
        box((-0.17, -0.165, 0.0), (0.15, 0.165, 0.03)),            # foot plate
        cylinder((0, 0, 0.03), (0, 0, 0.19), 0.15, 0.135, 40),     # the base frame's round housing
        box((-0.21, -0.07, 0.03), (-0.12, 0.07, 0.13)),            # cable connection box at the back
    ])


def _column():
    return np.concatenate([
        cylinder((0, 0, 0.19), (0, 0, 0.25), 0.155, 0.155, 40),    # turntable
        _xz_plate([(0.0, 0.25, 0.13), (0.18, 0.40, 0.12)], -0.12, 0.10, 40),   # rotating column
        cylinder((0.18, 0.10, 0.40), (0.18, 0.15, 0.40), 0.10, 0.09, 36),     # A2 gear housing
        cylinder((-0.08, 0.05, 0.26), (-0.08, 0.05, 0.45), 0.055, 0.055, 24),  # A1 motor
        cylinder((0.04, 0.10, 0.43), (0.04, 0.21, 0.43), 0.055, 0.055, 24),   # A2 motor
    ])


def _link_arm():
    # The link arm hangs on the side of the column, as on the KR 5 arc.
    return np.concatenate([
        _xz_plate([(0.18, 0.40, 0.105), (0.78, 0.40, 0.085)], -0.20, -0.12, 40),
        cylinder((0.18, -0.205, 0.40), (0.18, -0.115, 0.40), 0.07, 0.07, 32),  # hub covers
        cylinder((0.78, -0.205, 0.40), (0.78, -0.115, 0.40), 0.06, 0.06, 32),
    ])


def _arm():
    return np.concatenate([
        cylinder((0.78, -0.12, 0.40), (0.78, 0.10, 0.40), 0.09, 0.09, 36),   # A3 housing
        _xz_plate([(0.70, 0.52, 0.085), (0.90, 0.52, 0.08), (0.78, 0.40, 0.09)], -0.10, 0.10),
        cylinder((0.50, 0.0, 0.52), (0.70, 0.0, 0.52), 0.07, 0.08, 32),     # A4..A6 motors at the back
        cylinder((0.47, 0.0, 0.52), (0.50, 0.0, 0.52), 0.05, 0.07, 32),
        cylinder((0.88, 0.0, 0.52), (1.02, 0.0, 0.52), 0.075, 0.068, 32),   # fixed part of the forearm
    ])


def _forearm():
    return np.concatenate([
        cylinder((1.02, 0.0, 0.52), (1.30, 0.0, 0.52), 0.066, 0.058, 32),   # the rolling forearm tube
        _xz_plate([(1.27, 0.52, 0.062), (1.40, 0.52, 0.058)], 0.047, 0.070, 32),   # wrist fork
        _xz_plate([(1.27, 0.52, 0.062), (1.40, 0.52, 0.058)], -0.070, -0.047, 32),
    ])


def _wrist():
    return np.concatenate([
        sphere((1.40, 0.0, 0.52), 0.056, 28, 14),                          # the round wrist
        cylinder((1.40, -0.047, 0.52), (1.40, 0.047, 0.52), 0.056, 0.056, 28),
        cylinder((1.43, 0.0, 0.52), (1.50, 0.0, 0.52), 0.05, 0.042, 28),   # A6 housing
    ])


def _mounting_flange():
    return np.concatenate([
        cylinder((1.50, 0.0, 0.52), (1.515, 0.0, 0.52), 0.0315, 0.0315, 32),  # ISO 9409 flange disk
        cylinder((1.508, 0.02, 0.52), (1.519, 0.02, 0.52), 0.004, 0.004, 8),  # locating pin (+y)
    ])


_BUILDERS = {"base": _base, "column": _column, "link_arm": _link_arm, "arm": _arm,
             "forearm": _forearm, "wrist": _wrist, "mounting_flange": _mounting_flange}


def link_triangles_at_zero(link):
    """The triangles of one link in the base frame with all axes at 0, (n, 3, 3) metres."""
    if link not in _BUILDERS:
        raise ValueError(f"unknown link {link!r}; the links are {', '.join(LINKS)}")
    return _BUILDERS[link]()


def link_triangles(link):
    """The triangles of one link in its own link frame, (n, 3, 3) metres.

    The link frame at zero axes is a pure axis permutation of the base frame
    (every chain angle is a multiple of 90 deg), so the rotation is rounded to
    its exact 0/+-1 entries and the coordinates to 0.1 um: the bytes do not
    depend on the last digit of a cosine.

    Example:
        >>> link_triangles("base").shape
        (184, 3, 3)
    """
    T = model.link_frames(np.zeros(6))[LINKS.index(link) if link in LINKS else 0]
    R, t = np.round(T[:3, :3]), np.round(T[:3, 3], 9)
    local = (link_triangles_at_zero(link) - t) @ R
    return np.round(local, 7) + 0.0


def mass_properties(triangles, density=1.0):
    """Mass (kg), centre of mass (m) and inertia about it (kg m^2) of a solid of uniform density.

    The surface, closed and oriented outwards, is split into tetrahedra with the origin; each
    adds its signed volume det / 6, first moment det / 24 (a + b + c) and second moment
    det / 120 (a a^T + b b^T + c c^T + s s^T), s = a + b + c, so that points outside the solid
    cancel out (the divergence theorem). A mesh made of overlapping closed parts counts the
    overlap once per part, as if those places were denser.

    Example:
        >>> m, c, I = mass_properties(box((0, 0, 0), (0.2, 0.1, 0.4)), density=1000.0)
        >>> round(m, 9), c.round(9).tolist()
        (8.0, [0.1, 0.05, 0.2])
        >>> (np.diag(I) * 12 / 8).round(9).tolist()     # m (b^2 + c^2) / 12 of a box
        [0.17, 0.2, 0.05]
    """
    tri = np.asarray(triangles, dtype=float)
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    det = np.einsum("ij,ij->i", a, np.cross(b, c))
    volume = det.sum() / 6.0
    if not volume > 0:
        raise ValueError(f"mass_properties: the surface encloses a volume of {volume} m^3; "
                         "it must be closed and face outwards")
    s = a + b + c
    centre = (det[:, None] * s).sum(axis=0) / 24.0 / volume
    second = (np.einsum("n,ni,nj->ij", det, a, a) + np.einsum("n,ni,nj->ij", det, b, b)
              + np.einsum("n,ni,nj->ij", det, c, c) + np.einsum("n,ni,nj->ij", det, s, s)) / 120.0
    mass = density * volume
    second = density * second - mass * np.outer(centre, centre)      # about the centre
    inertia = np.trace(second) * np.eye(3) - second
    return float(mass), centre, inertia


def link_volumes():
    """The volume (m^3) enclosed by each link's mesh, in the order of LINKS."""
    return np.array([mass_properties(link_triangles(link))[0] for link in LINKS])


def _sig(x, digits=6):
    """x rounded to `digits` significant figures (what the URDF keeps of a mass property)."""
    return float(f"{float(x):.{digits}g}") + 0.0


def link_inertials():
    """Mass (kg), centre of mass (m, link frame) and inertia about it (kg m^2, link axes) per link.

    Every link mesh is taken as a solid of one density, chosen so that the
    seven parts together weigh model.MASS_KG (the published 127 kg): about 1340 kg/m^3, well below
    cast aluminium's 2700 because the real housings are hollow. This spreads the mass as the
    outer shape does, not as motors and gears do; the numbers are a model for teaching, not
    KUKA's. Rounded to 0.1 um and 1e-9 kg m^2, then to 6 significant figures, as the URDF
    stores them.

    Example:
        >>> inertials = link_inertials()
        >>> round(sum(m for m, _, _ in inertials.values()), 3)
        127.0
        >>> round(inertials["arm"][0], 1)                # the arm with the A4..A6 motors, kg
        36.5
    """
    volumes = link_volumes()
    density = model.MASS_KG / volumes.sum()
    out = {}
    for link in LINKS:
        m, c, inertia = mass_properties(link_triangles(link), density)
        # rounded to 0.1 um and 1e-9 kg m^2 first: what is zero by symmetry is written 0,
        # not the last bits of a sum
        out[link] = (_sig(m), tuple(_sig(round(v, 7)) for v in c),
                     tuple(_sig(round(inertia[i, j], 9)) for i, j in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))))
    return out


def stl_bytes(triangles, name):
    """Binary STL of (n, 3, 3) triangles: 80-byte header, count, 50 bytes per facet.

    Example:
        >>> len(stl_bytes(box((0, 0, 0), (1, 1, 1)), "cube"))
        684
    """
    tri = np.asarray(triangles, dtype=np.float64)
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.where(length > 0, n / np.where(length > 0, length, 1), 0.0)
    rec = np.zeros(len(tri), dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")]))
    rec["n"] = np.round(n, 6) + 0.0
    rec["v"] = tri
    header = f"kr5lib.meshes KUKA KR 5 arc: {name}".encode("ascii")[:80].ljust(80, b" ")
    return header + struct.pack("<I", len(tri)) + rec.tobytes()


def read_stl(path):
    """Read a binary STL back: (n, 3, 3) float32 triangles (checks the size it declares)."""
    data = Path(path).read_bytes()
    if len(data) < 84:
        raise ValueError(f"{path}: {len(data)} bytes is too short for a binary STL")
    (count,) = struct.unpack("<I", data[80:84])
    if len(data) != 84 + 50 * count:
        raise ValueError(f"{path}: declares {count} triangles ({84 + 50 * count} bytes), has {len(data)} bytes")
    rec = np.frombuffer(data, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")]),
                        count=count, offset=84)
    return rec["v"].copy()


def write_meshes(folder):
    """Write one STL per link and the URDF into folder; returns the written paths.

    Example:
        >>> import tempfile
        >>> paths = write_meshes(tempfile.mkdtemp())
        >>> sorted(p.name for p in paths)[:2]
        ['arm.stl', 'base.stl']
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for link in LINKS:
        p = folder / f"{link}.stl"
        p.write_bytes(stl_bytes(link_triangles(link), link))
        paths.append(p)
    paths.append(model.write_urdf(link_inertials(), folder / "kr5_arc.urdf"))
    return paths


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: python -m kr5lib.meshes FOLDER   (the course keeps them in meshes/)", file=sys.stderr)
        return 2
    paths = write_meshes(argv[0])
    total = sum(p.stat().st_size for p in paths)
    for p in paths:
        print(f"{p}  {p.stat().st_size / 1024:.1f} KiB")
    print(f"{len(paths)} files, {total / 1024:.1f} KiB")
    return 0


if __name__ == "__main__":
    sys.exit(main())

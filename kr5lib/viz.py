"""3D views of the KR 5 arc in meshcat, live in JupyterLab and intact in a static export.

The seed watched its programs run on a SimMechanics model (section 4.2.1, Fig. 4.8); the
course does it in meshcat. A `View` is a recorded meshcat scene: every call (the robot at
some axes, a frame, a trace, an animation) becomes a meshcat command kept in the view.
Displaying the view (the last expression of a cell, or `view.show()`) writes the whole
scene into the notebook as HTML that draws itself with meshcat's own viewer script, with
no server behind it, so it looks the same in a running JupyterLab, in a saved notebook and
in its HTML export (nbconvert).

Live: `jog()` shows a view with six sliders; each move runs `set_axes` in the kernel, which
sends the seven new link transforms (and the readout) to the page through a small ipywidgets
channel, a hidden Output (median under 0.1 s from slider to redraw in bench/viz.py). The channel
carries nothing unless it is on the page: every widget box made for a view comes from `live()`,
which puts the channel inside it (jog's sliders, the pendant's buttons), so it cannot be left
out. Other changes to a view after it was shown appear live while such a box is on the page,
otherwise when the view is shown again (`view.show()`, or `view` as the last line of a cell).

Pictures: text labels are drawn by the page at a fixed size in pixels (15 px) on a light box,
whatever the distance; labels of frames at one point stand one above the other. meshcat's control
panel stays folded into its "Open Controls" bar unless asked for (View(controls=True), or
animate(controls=True)); the view never gets wider than its cell.

Size: meshcat's viewer script is 0.85 MB; it goes into the page once per kernel (each restart),
with the first view shown, and again when the cell whose output carries it runs again or is
deleted (JupyterLab names the cell of each request). A view then carries only its scene
(bench/viz.py): one robot
80 kB (the meshes as indexed float32 geometry, base64), eight robots 186 kB (every robot
in a page is a copy of one hidden set of meshes), a 10 s animation at 25 frames/s about
175 kB more (float32 keyframes); the robot with the torch in the welding cell 127 kB, a 10 s
animation there 308 kB. `View.save(path)` writes a standalone page (+0.85 MB).

The work cell (kr5lib.cell): `cell()` draws its bodies from their URDF's meshes where the cell
has them, `robot(torch=True)` hangs the torch on the flange frame (link_frames row 7) so that it
follows set_axes and animate, and `contacts()` turns the two bodies of each hit red. meshcat's
animations move objects and show or hide them but do not change colours, so in an animation a
hit is a red copy of each of its bodies, shown from the hit's first sample through its last.

How a view reaches the page (the viewer script once per kernel, one pane and viewer per display,
the live channel, an optional meshcat server for a separate tab that dies with its kernel) is
kr5lib.page's concern; how each object is written for meshcat's viewer (ids, geometry, materials)
kr5lib.scene's; where the robots of a several-robot view stand, for every width of a notebook,
kr5lib.layout's. This module decides what a view draws: the samples and poses it is given.

API (lengths in mm and angles in deg at this boundary, like kr5lib.kuka):

    view = View(height=420, controls=False) # floor grid, lights, camera; nothing else yet
    view.robot(axes_deg, name="kr5", color=None, opacity=1.0, offset_mm=(0, 0, 0), limits=True)
    view.set_axes(axes_deg, name="kr5")     # move a robot; joints outside Table 4.1 glow red
    view.readout(name="kr5")                # X, Y, Z, A, B, C and S, T ('B010') in the view's corner
    view.follow_frames(name="kr5"); view.show_frames(False)   # DH frames that move with the robot
    view.base_axes(length_mm=1200)          # X, Y, Z rulers from the foot of A1, numbered every 500 mm
    view.frames(T_mm, labels, name="frames", scale_mm=100)   # labelled triads, T (k, 4, 4) in mm
    view.dh_frames(axes_deg)                # DH frames 0..6 of the KR 5 arc on the robot (ch. 01)
    view.dh_chain(chain, theta_rad)         # any kr5lib.dh chain (the 2R arm): triads and sticks
    view.target(pose_mm, name="target")     # a target frame: X,Y,Z,A,B,C or a 4x4 (mm)
    view.trace(points_mm, name="trace")     # a polyline, e.g. the TCP path (N, 3)
    view.points(points_mm, colors=None, name="points", size_mm=25)   # workspace points
    view.animate(times_s, axes_deg, name="kr5", trace=True, controls=None)   # plays once when in sight;
                                            # e.g. the samples of krl.program.Program(...).plan()
    view.camera(position_mm, target_mm, fov_deg=45)
    view.robot(axes_deg, torch=True, tcp=True)   # with kr5lib.cell's welding torch on the flange
    view.tool(tool_urdf, name="kr5", tcp=False)  # any tool URDF on a robot's flange
    view.cell(cell=None, name="cell")       # the work cell's bodies and its seams (kr5lib.cell)
    view.contacts(hits or touching_set)     # the bodies in contact red (in time, in an animation)
    view.reach(reach_result)                # kr5lib.cell.reach on the table, coloured by S, a legend
    view.delete("/trace"); view.show(); view.html(standalone=False); view.save("view.html")
    view.size_bytes(); view.serve()
    show(axes_deg)                          # one robot, shown; returns the View
    solutions(axes_deg_list, target_pose_mm=None)  # robots in a grid, a label at each (the 8 IK branches)
    jog(axes_deg, frames=False)             # sliders A1..A6 moving a shown view, its readout: (view, box)
    jog(axes_deg, cell=True)                # the same in the welding cell with the torch, the TCP read out
    live(*widgets)                          # a VBox of widgets with the page channel inside

Example:
    >>> from kr5lib import viz
    >>> view = viz.View().robot([0, -90, 90, 0, 0, 0])
    >>> view.size_bytes() < 400_000          # the scene without the viewer script
    True
"""
from __future__ import annotations

import base64
import contextlib
import html as html_lib
import json
import secrets
from pathlib import Path

import numpy as np
import umsgpack

from kr5lib import model
from kr5lib.layout import solutions_layout
from kr5lib.scene import (f32 as _f32, link_geometry as _link_geometry, mesh_geometry as _mesh_geometry,
                          object_json as _object, phong as _phong, quaternions as _quaternions,
                          rgb_int as _rgb_int, stick_matrix as _stick_matrix, tube as _tube, uuid as _uuid)
from kr5lib.page import (BOOT_JS, PENDING_JS, PUSH_JS as _PUSH_JS, Server, reset_page, script_needed,
                         script_sent, viewer_script)
from kr5lib.page import cell_of_request as _cell_of_request, execution_count as _execution_count
from kr5lib.page import in_kernel as _in_kernel, page_channel as _page_channel

__all__ = ["View", "show", "solutions", "jog", "live", "viewer_script", "reset_page", "reach_view", "HOME_DEG", "REACH_COLORS", "REACH_NONE"]

from kr5lib.kuka import HOME as HOME_DEG  # noqa: E402  (KUKA's home position, defined once in kuka)
_ROOT = "/meshcat"
_LIBRARY = "kr5lib_meshes"     # the hidden meshes every robot in a page is copied from


_BUILTIN = ("Background", "Cameras", "Grid", "Axes", "Lights")


def _abs(path):
    """meshcat's path of a scene object: ours live under /meshcat, its own elements at the top."""
    head = path.strip("/").split("/")[0]
    return path if head in _BUILTIN else _ROOT + path


def _matrix_m(T_mm):
    T = np.array(T_mm, dtype=float)
    T[..., :3, 3] /= 1000.0
    return T


def _pose_matrix_mm(pose_mm):
    """X,Y,Z (mm), A,B,C (deg) -> 4x4 (kr5lib.kuka.pose_to_matrix, seed eq. 4.7), or a 4x4 as it is."""
    p = np.asarray(pose_mm, dtype=float)
    if p.shape == (4, 4):
        return p
    if p.shape != (6,):
        raise ValueError(f"a pose is X,Y,Z,A,B,C (6 numbers) or a 4x4 matrix, got shape {p.shape}")
    from kr5lib import kuka

    return kuka.pose_to_matrix(p)


class View:
    """A meshcat scene of the robot that can be shown live and survives a static export."""

    def __init__(self, height=420, grid=True, background=((250, 250, 252), (196, 202, 214)),
                 controls=False):
        self.height = int(height)
        self.controls = bool(controls)   # meshcat's control panel open (else folded to one bar)
        self.id = "kr5v-" + secrets.token_hex(5)
        self._cmds = {}          # key -> packed meshcat command, in scene order
        self._clones = {}        # key -> the same object as a copy of a shared mesh (static HTML)
        self._robots = {}        # name -> offset matrix (m)
        self._axes = {}          # name -> its axes now (deg), for the readout
        self._paint = {}         # name -> (color or None, opacity) it was drawn with
        self._labels = {}        # key -> how the page restyles a text label (size in px, anchor)
        self._readout = None     # name of the robot whose pose the overlay reads out
        self._readout_frames = (None, None)   # its $TOOL and $BASE (None: flange, world)
        self._follow = {}        # name -> DH frames that move with that robot (jog(frames=True))
        self._sinks = []         # live receivers: the page channel, a meshcat server
        self._shown = False
        self._panes = 0          # displays so far: each has a pane (and a viewer) of its own
        self._batch = None
        self._version = 0        # counts recorded commands, to tell a changed scene
        self._displayed = None   # (cell execution count, version) of the last display
        self._tools = {}         # robot name -> {"parts": [(body, path, T in the flange frame, mesh)], "tcp": ...}
        self._cells = {}         # cell name -> {body: (path, rgb, mesh path)}
        self._red = {}           # scene path -> (rgb, opacity) it had before contacts() turned it red
        self._anim = None        # the animation's clips and options (contacts() adds to them)
        self._hit_clips = []     # the clips of contacts() in an animation
        self._cameras = []       # [[pane width px, eye m, target m], ...]: the page takes the one for its width
        top, bottom = background     # 0..255 per channel; meshcat's viewer wants 0..1
        self._set_property("/Background", "top_color", [c / 255.0 for c in top])
        self._set_property("/Background", "bottom_color", [c / 255.0 for c in bottom])
        # meshcat's own grid is 20 m wide; a 4 m floor at 0.2 m spacing suits a 1.4 m robot.
        self._set_property("/Grid", "visible", False)
        if grid:
            self.floor()
        self._set_property("/Axes", "visible", False)
        self.camera()

    # --- the command record ---------------------------------------------------------------
    def _put(self, key, cmd, single=False):
        # single: floats as float32, for the thousands of keyframes of an animation (a few um)
        packed = umsgpack.packb(cmd, force_float_precision="single") if single else umsgpack.packb(cmd)
        self._version += 1
        if key[0] == "d":
            self._cmds.pop(key, None)      # a delete goes after what it deletes
        self._cmds[key] = packed
        if self._batch is not None:
            self._batch.append((cmd, packed))
        else:
            for sink in list(self._sinks):
                sink([(cmd, packed)])

    @contextlib.contextmanager
    def _batched(self):
        """Send the commands of one update to live receivers as one message."""
        outer = self._batch is not None
        if not outer:
            self._batch = []
        try:
            yield
        finally:
            if not outer:
                batch, self._batch = self._batch, None
                if batch:
                    for sink in list(self._sinks):
                        sink(batch)

    def _set_object(self, path, obj):
        self._put(("o", path), {"type": "set_object", "path": _abs(path), "object": obj})

    def _set_transform(self, path, T_m):
        T = np.asarray(T_m, dtype=float)
        self._put(("t", path), {"type": "set_transform", "path": _abs(path),
                                "matrix": [float(x) for x in T.T.flatten()]})

    def _set_property(self, path, key, value):
        self._put(("p", path, key), {"type": "set_property", "path": _abs(path),
                                     "property": key, "value": value})

    def delete(self, path):
        """Remove everything under a path of the scene, e.g. view.delete("/trace")."""
        path = "/" + path.strip("/")
        for key in [k for k in self._cmds if k[1] == path or k[1].startswith(path + "/")]:
            del self._cmds[key]
            self._clones.pop(key, None)
            self._labels.pop(key, None)
        for name in [n for n in self._robots if ("/" + n) == path or ("/" + n).startswith(path + "/")]:
            del self._robots[name]
            self._tools.pop(name, None)
        for name in [n for n in self._cells if ("/" + n) == path or ("/" + n).startswith(path + "/")]:
            del self._cells[name]
        for p in [p for p in self._red if p == path or p.startswith(path + "/")]:
            del self._red[p]
        self._put(("d", path), {"type": "delete", "path": _abs(path)})
        return self

    def floor(self, size_mm=4000.0, step_mm=200.0, name="floor"):
        """A square grid on the floor (z = 0), size_mm wide, lines every step_mm."""
        h, n = size_mm / 2000.0, int(round(size_mm / step_mm))
        ticks = np.linspace(-h, h, n + 1)
        seg = []
        for v in ticks:
            seg += [[-h, v, 0], [h, v, 0], [v, -h, 0], [v, h, 0]]
        P = np.array(seg, dtype=float)
        geometry = {"type": "BufferGeometry", "data": {"attributes": {"position": _f32(P.T)}}}
        material = {"type": "LineBasicMaterial", "color": 0x9aa0aa, "linewidth": 1, "vertexColors": 0}
        self._set_object("/" + name, _object(name, geometry, material, kind="LineSegments"))
        return self

    # --- camera -------------------------------------------------------------------------------
    def camera(self, position_mm=(2300, -1900, 1450), target_mm=(450, 0, 560), fov_deg=45.0):
        """Look from position_mm at target_mm (base frame, mm) with a vertical field of view of
        fov_deg; the mouse orbits about the target.

        Example:
            >>> View().camera((3000, 0, 1000), (0, 0, 600)).id.startswith("kr5v-")
            True
        """
        p = np.asarray(position_mm, float) / 1000.0
        self._camera_target = [float(v) for v in np.asarray(target_mm, float) / 1000.0]
        # The camera lives in meshcat's y-up frame: world (x, y, z) is (x, z, -y) there.
        self._set_property("/Cameras/default/rotated/<object>", "position",
                           [float(p[0]), float(p[2]), float(-p[1])])
        self._set_property("/Cameras/default/rotated/<object>", "fov", float(fov_deg))
        return self

    # --- the robot ----------------------------------------------------------------------------
    def robot(self, axes_deg=HOME_DEG, name="kr5", color=None, opacity=1.0, offset_mm=(0, 0, 0),
              limits=True, tool_urdf=None, torch=False, tcp=False):
        """Add the KR 5 arc at axes_deg (A1..A6, controller signs); returns the view.

        color (r, g, b in 0..1) paints every link (e.g. for one of several
        solutions), opacity < 1 makes a ghost, offset_mm moves its base.
        With limits=True a joint outside Table 4.1 shows a red ring. tool_urdf (a URDF whose root
        is the flange frame) or torch=True (kr5lib.cell's welding torch) puts that tool on the
        flange, moving with the robot (see tool()); tcp=True also draws its TCP frame.

        Example:
            >>> View().robot([0, -90, 90, 0, 0, 0], name="home")._robots["home"].shape
            (4, 4)
        """
        name = name.strip("/")
        offset = np.eye(4)
        offset[:3, 3] = np.asarray(offset_mm, float) / 1000.0
        self._robots[name] = offset
        self._axes[name] = np.asarray(axes_deg, float).reshape(6).copy()
        self._paint[name] = (color, float(opacity))
        if ("o", f"/{_LIBRARY}/base") not in self._cmds:
            # Each mesh goes into the page once, hidden; every robot's links are copies of it
            # that share its geometry (8 robots cost little more than one).
            for link in model.LINK_NAMES:
                self._set_object(f"/{_LIBRARY}/{link}", self._link_object(_LIBRARY, link, None, 1.0))
            self._set_property(f"/{_LIBRARY}", "visible", False)
        for link in model.LINK_NAMES:
            rgba = model.link_color(link) if color is None or link == "mounting_flange" else color
            path = f"/{name}/{link}"
            self._clones[("o", path)] = {"op": "clone", "src": f"{_ROOT}/{_LIBRARY}/{link}",
                                         "path": _ROOT + path, "color": _rgb_int(rgba),
                                         "opacity": float(opacity)}
            self._set_object(path, self._link_object(name, link, color, opacity))
        if limits:
            for i in range(6):
                ring = {"type": "CylinderGeometry", "radiusTop": 0.115, "radiusBottom": 0.115,
                        "height": 0.05, "radialSegments": 32}
                # meshcat cylinders stand along y; the joint axis is the link frame's z.
                R = np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1.0]])
                self._set_object(f"/{name}/{model.LINK_NAMES[i + 1]}/limit",
                                 _object(f"{name}/A{i + 1}/limit", ring,
                                         _phong((0.9, 0.05, 0.05), 0.55), matrix=R))
        if torch or tool_urdf is not None:
            from kr5lib import cell as cell_mod

            self.tool(cell_mod.TORCH_URDF if tool_urdf is None else tool_urdf, name=name, tcp=tcp,
                      _move=False)
        self.set_axes(axes_deg, name)
        return self

    @staticmethod
    def _link_object(name, link, color, opacity):
        rgba = model.link_color(link) if color is None or link == "mounting_flange" else color
        return _object(f"{name}/{link}", _link_geometry(link), _phong(rgba, opacity, flatShading=True))

    def set_axes(self, axes_deg, name="kr5"):
        """Move robot `name` to axes_deg (deg); shown views follow while the kernel runs.

        Example:
            >>> v = View().robot()
            >>> v.set_axes([10, -80, 100, 0, 30, 0]) is v
            True
        """
        name = name.strip("/")
        if name not in self._robots:
            raise KeyError(f"no robot named {name!r} in this view (robots: {', '.join(self._robots) or 'none'})")
        axes = np.asarray(axes_deg, dtype=float)
        if axes.shape != (6,):
            raise ValueError(f"set_axes takes the 6 axes A1..A6 in deg, got shape {axes.shape}")
        frames = self._robots[name] @ model.link_frames(axes)
        lo, hi = model.LIMITS_DEG.T
        bad = (axes < lo) | (axes > hi)
        self._axes[name] = axes.copy()
        with self._batched():
            for k, link in enumerate(model.LINK_NAMES):
                self._set_transform(f"/{name}/{link}", frames[k])
            for i in range(6):
                ring = f"/{name}/{model.LINK_NAMES[i + 1]}/limit"
                if ("o", ring) in self._cmds:
                    self._set_property(ring, "visible", bool(bad[i]))
            if name in self._follow:
                self._move_dh_frames(name)
            for path, T in self._tool_parts(name):
                self._set_transform(path, frames[7] @ T)
        return self

    # --- what a jog view shows beside the robot -------------------------------------------------
    def readout(self, name="kr5", tool=None, base=None):
        """Show the flange pose of robot `name` in the view's corner: X, Y, Z (mm), A, B, C (deg),
        and S and T as KRL writes them ('B010', 'B000010'); it follows every set_axes. With
        tool ($TOOL) and/or base ($BASE), X, Y, Z, A, B, C (mm, deg), it reads out the TCP in
        the base frame (kr5lib.kuka.forward with tool= and base=).

        Example:
            >>> v = View().robot([0, -90, 90, 0, 0, 0]).readout()
            >>> print(v.readout_text())
            X  915.0  Y    0.0  Z 1120.0 mm
            A    0.0  B    0.0  C    0.0 deg
            S 'B010'  T 'B000010'
        """
        name = name.strip("/")
        if name not in self._robots:
            raise KeyError(f"no robot named {name!r} in this view (robots: {', '.join(self._robots) or 'none'})")
        self._readout = name
        self._readout_frames = (tool, base)
        return self

    def readout_text(self):
        """The text of the readout (see readout()), or "" when the view has none."""
        if self._readout is None:
            return ""
        from kr5lib import kuka

        q = self._axes[self._readout]
        tool, base = self._readout_frames
        x, y, z, a, b, c = np.round(kuka.forward(q, tool=tool, base=base), 6) + 0.0
        s, t = kuka.status_turn(q)
        return (f"X {x:6.1f}  Y {y:6.1f}  Z {z:6.1f} mm\n"
                f"A {a:6.1f}  B {b:6.1f}  C {c:6.1f} deg\n"
                f"S {kuka.format_status(s)}  T {kuka.format_turn(t)}")

    def follow_frames(self, name="kr5", visible=True, scale_mm=130.0):
        """The DH frames 0..6 (dh_frames) on robot `name`, moving with it; `show_frames(False)`
        hides them (the checkbox of jog()).

        Example:
            >>> v = View().robot().follow_frames()
            >>> v.set_axes([30, -90, 90, 0, 0, 0]) is v and ("o", "/kr5_dh/3/x") in v._cmds
            True
        """
        name = name.strip("/")
        if name not in self._robots:
            raise KeyError(f"no robot named {name!r} in this view (robots: {', '.join(self._robots) or 'none'})")
        self._follow[name] = scale_mm
        self.dh_frames(self._axes[name], name=f"{name}_dh", scale_mm=scale_mm,
                       offset_mm=self._robots[name][:3, 3] * 1000.0)
        return self.show_frames(visible, name)

    def show_frames(self, visible=True, name="kr5"):
        """Show or hide the frames that follow robot `name` (follow_frames); while they show, the
        robot's links are drawn as glass (opacity 0.4) so that the frames inside them can be seen.

        Example:
            >>> v = View().robot().follow_frames(visible=False)
            >>> umsgpack.unpackb(v.show_frames(True)._cmds[("p", "/kr5_dh", "visible")])["value"]
            True
        """
        name = name.strip("/")
        if name not in self._follow:
            raise KeyError(f"robot {name!r} has no frames; call follow_frames({name!r}) first")
        color, opacity = self._paint[name]
        with self._batched():
            for path in (f"/{name}_dh", f"/{name}_dh_links"):
                self._set_property(path, "visible", bool(visible))
            # the links turn to glass while the frames are on, so that the frames inside show
            for link in model.LINK_NAMES:
                rgba = model.link_color(link) if color is None or link == "mounting_flange" else color
                alpha = min(opacity, 0.4) if visible else opacity
                self._set_property(f"/{name}/{link}/<object>", "color", [float(c) for c in rgba[:3]] + [alpha])
        return self

    def _move_dh_frames(self, name):
        # The frames and sticks keep their shapes (a link is rigid): only their transforms change.
        from kr5lib import dh, kuka

        F = np.array(dh.KR5_ARC.frames(kuka.axes_to_dh(self._axes[name])), dtype=float)
        F[..., :3, 3] = F[..., :3, 3] * 1000.0 + self._robots[name][:3, 3] * 1000.0
        for i, T_i in enumerate(F):
            self._set_transform(f"/{name}_dh/{i}", _matrix_m(T_i))
        for i in range(len(F) - 1):
            M, length = _stick_matrix(F[i, :3, 3], F[i + 1, :3, 3])
            if length > 1e-9:
                self._set_transform(f"/{name}_dh_links/{i + 1}", M)

    # --- frames, targets, traces, points ------------------------------------------------------
    def frames(self, T_mm, labels=None, name="frames", scale_mm=100.0):
        """Labelled triads (x red, y green, z blue) at the frames T_mm (k, 4, 4), mm.

        Example:
            >>> View().frames([np.eye(4)], ["0"]).size_bytes() > 0
            True
        """
        T = np.asarray(T_mm, dtype=float).reshape(-1, 4, 4)
        labels = [str(i) for i in range(len(T))] if labels is None else [str(s) for s in labels]
        if len(labels) != len(T):
            raise ValueError(f"{len(T)} frames but {len(labels)} labels")
        origins = T[:, :3, 3]
        for k, (T_i, label) in enumerate(zip(T, labels)):
            # frames at (nearly) one point, like 4 and 5 at the wrist centre: labels one above the other
            near = int(np.sum(np.linalg.norm(origins[:k] - origins[k], axis=1) < 0.4 * scale_mm))
            self._triad(f"/{name.strip('/')}/{_safe(label)}", T_i, label, scale_mm, stack=near)
        return self

    def dh_frames(self, axes_deg, name="dh", scale_mm=150.0, links=True, offset_mm=(0, 0, 0)):
        """The DH frames 0..6 of the KR 5 arc (kr5lib.dh.KR5_ARC, seed Table 2.1 with alpha5 =
        -90 deg) at the controller axes axes_deg, as labelled triads, joined by grey sticks.

        The angles go through kuka.axes_to_dh (seed Table 4.2), so the triads sit on the
        robot drawn at the same axes: frame i's z axis is the axis of joint i + 1.

        Example:
            >>> v = View().robot([0, -90, 90, 0, 0, 0]).dh_frames([0, -90, 90, 0, 0, 0])
            >>> ("o", "/dh/6/x") in v._cmds
            True
        """
        from kr5lib import dh, kuka

        return self.dh_chain(dh.KR5_ARC, kuka.axes_to_dh(np.asarray(axes_deg, float)), name=name,
                             scale_mm=scale_mm, links=links, offset_mm=offset_mm)

    def dh_chain(self, chain, theta_rad, name="chain", scale_mm=150.0, links=True, offset_mm=(0, 0, 0)):
        """Any DH chain (kr5lib.dh.DHChain, lengths in m) at joint angles theta_rad: its frames
        0..n as labelled triads (eq. 2.1 products) and, with links=True, a stick from each frame
        origin to the next, e.g. the planar 2R arm of chapter 01.

        Example:
            >>> from kr5lib import dh
            >>> v = View().dh_chain(dh.PLANAR_2R, [0.3, 0.5], name="arm")
            >>> ("o", "/arm/2/label") in v._cmds
            True
        """
        F = np.array(chain.frames(np.asarray(theta_rad, float)), dtype=float)
        F[..., :3, 3] = F[..., :3, 3] * 1000.0 + np.asarray(offset_mm, float)
        name = name.strip("/")
        self.frames(F, [str(i) for i in range(len(F))], name=name, scale_mm=scale_mm)
        if links:
            for i in range(len(F) - 1):
                self._stick(f"/{name}_links/{i + 1}", F[i, :3, 3], F[i + 1, :3, 3], radius_mm=0.08 * scale_mm)
        return self

    def _stick(self, path, p0_mm, p1_mm, radius_mm=10.0, color=(0.55, 0.57, 0.6)):
        M, length = _stick_matrix(p0_mm, p1_mm)
        if length < 1e-9:          # frames at one point (the wrist centre): no stick
            return
        cyl = {"type": "CylinderGeometry", "radiusTop": radius_mm / 1000.0, "radiusBottom": radius_mm / 1000.0,
               "height": length, "radialSegments": 16}
        self._set_object(path, _object(path, cyl, _phong(color)))
        self._set_transform(path, M)

    def _triad(self, path, T_mm, label, scale_mm, stack=0):
        s = scale_mm / 1000.0
        r = max(s * 0.035, 0.002)
        self._set_transform(path, _matrix_m(T_mm))
        cyl = {"type": "CylinderGeometry", "radiusTop": r, "radiusBottom": r, "height": s,
               "radialSegments": 12}
        # A y-standing cylinder of height s moved to lie along x, y or z from the origin.
        placements = {
            "x": ((0.9, 0.1, 0.1), [[0, 1, 0, s / 2], [-1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]),
            "y": ((0.1, 0.75, 0.1), [[1, 0, 0, 0], [0, 1, 0, s / 2], [0, 0, 1, 0], [0, 0, 0, 1]]),
            "z": ((0.1, 0.2, 0.95), [[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, s / 2], [0, 0, 0, 1]]),
        }
        for axis, (rgb, M) in placements.items():
            self._set_object(f"{path}/{axis}", _object(f"{path}/{axis}", cyl, _phong(rgb), matrix=M))
        if label:
            # at the origin; the page puts the box beside it in the widest gap between the three
            # axes as they show on screen, so that no axis runs through its own label (labels of
            # frames at one point one below the other, a clear gap apart)
            self._label(f"{path}/label", label, (0.0, 0.0, 0.0), 0.6 * s + 0.08,
                        anchor=(-0.08, -0.15 - 1.6 * stack), clear_axes=(s, stack))

    def _label(self, path, text, at_m, size_m, px=15, anchor=(0.0, 0.0), color="#1d2330", clear_axes=None):
        """A text label at at_m (in its parent's frame). In a page the label is drawn px pixels
        high on a light box whatever the distance, with the point `anchor` of the box (0..1 from its
        lower left) at at_m; a live meshcat server shows meshcat's own text sprite of size_m.
        clear_axes=(axis length m, stack): the label of a triad at its origin; the page moves the box
        off the three axes as they show (and `stack` boxes down, for frames at one point)."""
        self._labels[("o", path)] = {"op": "label", "path": _ROOT + path, "text": str(text), "px": float(px),
                                     "cx": float(anchor[0]), "cy": float(anchor[1]), "color": color}
        if clear_axes is not None:
            self._labels[("o", path)].update(axes=float(clear_axes[0]), stack=int(clear_axes[1]))
        tex = {"uuid": _uuid(path, "tex"), "type": "_text", "text": str(text), "font_size": 96,
               "font_face": "sans-serif"}
        mat = {"type": "SpriteMaterial", "map": tex["uuid"], "transparent": True, "depthTest": False,
               "color": 0xffffff}
        M = np.diag([size_m, size_m, size_m, 1.0])
        M[:3, 3] = at_m
        obj = _object(path, {"type": "PlaneGeometry", "width": 1, "height": 1}, mat, kind="Sprite",
                      matrix=M, extra={"textures": [tex]})
        obj["object"].pop("geometry")
        obj["geometries"] = []
        self._set_object(path, obj)

    def base_axes(self, length_mm=1200.0, tick_mm=100.0, label_every_mm=500.0, name="base_axes"):
        """The base frame's X, Y and Z axes as rulers from the origin (the foot of A1): a tick every
        tick_mm and a number every label_every_mm, so that distances can be read off the view.

        Example:
            >>> ("o", "/base_axes/x/500") in View().base_axes()._cmds
            True
        """
        colors = {"x": (0.85, 0.1, 0.1), "y": (0.1, 0.6, 0.1), "z": (0.1, 0.2, 0.9)}
        ticks = np.arange(tick_mm, length_mm + 1e-9, tick_mm)
        for k, axis in enumerate("xyz"):
            e = np.eye(3)[k]
            self._stick(f"/{name}/{axis}/line", np.zeros(3), e * length_mm, radius_mm=4.0, color=colors[axis])
            across = np.eye(3)[1] if axis == "x" else np.eye(3)[0]       # ticks lie across the axis
            seg = np.concatenate([[e * t - across * 25.0, e * t + across * 25.0] for t in ticks]) / 1000.0
            geometry = {"type": "BufferGeometry", "data": {"attributes": {"position": _f32(seg.T)}}}
            material = {"type": "LineBasicMaterial", "color": _rgb_int(colors[axis]), "linewidth": 2,
                        "vertexColors": 0}
            self._set_object(f"/{name}/{axis}/ticks", _object(f"{name}/{axis}/ticks", geometry, material,
                                                             kind="LineSegments"))
            for t in ticks:
                if abs(t / label_every_mm - round(t / label_every_mm)) < 1e-9:
                    self._label(f"/{name}/{axis}/{int(round(t))}", f"{t:.0f}", e * t / 1000.0, 0.12, px=12,
                                anchor=(0.5, 1.2), color="#333")
            self._label(f"/{name}/{axis}/name", f"{axis.upper()} (mm)", e * (length_mm + 130.0) / 1000.0, 0.15,
                        px=14, anchor=(0.5, 0.5), color="#%02x%02x%02x" % tuple(int(200 * c) for c in colors[axis]))
        return self

    def target(self, pose_mm, name="target", scale_mm=150.0, label=None):
        """A target frame: X,Y,Z,A,B,C (mm, deg; R = Rz(A) Ry(B) Rx(C), eq. 4.7) or a 4x4 in mm.

        Example:
            >>> View().target([800, 0, 1000, 0, 90, 0]).size_bytes() > 0
            True
        """
        T = _pose_matrix_mm(pose_mm)
        self._triad("/" + name.strip("/"), T, name if label is None else label, scale_mm)
        return self

    def trace(self, points_mm, name="trace", color=(0.1, 0.35, 0.9)):
        """A polyline through points_mm (N, 3), e.g. the TCP path of a motion.

        Example:
            >>> View().trace([[0, 0, 0], [100, 0, 0], [100, 100, 0]]).size_bytes() > 0
            True
        """
        P = np.asarray(points_mm, dtype=float).reshape(-1, 3)
        if len(P) < 2 or not np.all(np.isfinite(P)):
            raise ValueError(f"a trace needs at least 2 finite points, got {len(P)} ({np.sum(~np.isfinite(P))} not finite)")
        geometry = {"type": "BufferGeometry", "data": {"attributes": {"position": _f32(P.T / 1000.0)}}}
        material = {"type": "LineBasicMaterial", "color": _rgb_int(color), "linewidth": 2,
                    "vertexColors": 0}
        self._set_object("/" + name.strip("/"), _object(name, geometry, material, kind="Line"))
        return self

    def points(self, points_mm, colors=None, name="points", size_mm=25.0):
        """Points (N, 3) in mm, coloured per point (N, 3 in 0..1) or all blue; e.g. the workspace.

        Example:
            >>> View().points(np.zeros((5, 3))).size_bytes() > 0
            True
        """
        P = np.asarray(points_mm, dtype=float).reshape(-1, 3)
        C = (np.tile([0.15, 0.35, 0.85], (len(P), 1)) if colors is None
             else np.broadcast_to(np.asarray(colors, float), P.shape))
        geometry = {"type": "BufferGeometry",
                    "data": {"attributes": {"position": _f32(P.T / 1000.0), "color": _f32(C.T)}}}
        material = {"type": "PointsMaterial", "color": 0xffffff, "size": size_mm / 1000.0,
                    "vertexColors": 2}
        self._set_object("/" + name.strip("/"), _object(name, geometry, material, kind="Points"))
        return self

    def ellipsoid(self, centre_mm, axes, directions=None, name="ellipsoid", color=(0.15, 0.4, 0.9),
                  opacity=0.55, scale=1.0, min_mm=0.5):
        """An ellipsoid centred at centre_mm: a unit sphere mapped by a matrix, e.g. a velocity or force
        ellipsoid at the TCP (kr5lib.velocity.velocity_ellipsoid, force_ellipsoid).

        axes is a 3x3 matrix whose columns are semi-axes, or (with directions, 3x3 whose columns are
        unit vectors) the lengths of the three semi-axes, the SVD factors; scale (mm per unit) turns
        them into mm. The surface drawn is {centre + A u : |u| = 1} with A = U S of the SVD of the
        matrix; a semi-axis shorter than min_mm is drawn min_mm long, a flat disc rather than nothing.

        Example:
            >>> v = View().ellipsoid([800, 0, 900], [300, 100, 20], np.eye(3), scale=0.5)
            >>> M = np.reshape(umsgpack.unpackb(v._cmds[("o", "/ellipsoid")])["object"]["object"]["matrix"], (4, 4)).T
            >>> (1000 * np.linalg.norm(M[:3, :3], axis=0)).round(1).tolist(), (1000 * M[:3, 3]).round(1).tolist()
            ([150.0, 50.0, 10.0], [800.0, 0.0, 900.0])
        """
        c = np.asarray(centre_mm, dtype=float).reshape(-1)
        A = np.asarray(axes, dtype=float)
        if directions is not None:
            D = np.asarray(directions, dtype=float)
            if A.shape != (3,) or D.shape != (3, 3):
                raise ValueError(f"ellipsoid: with directions (3x3, got {D.shape}) axes is the 3 semi-axis "
                                 f"lengths, got shape {A.shape}")
            A = D * A[None, :]
        if c.shape != (3,) or A.shape != (3, 3) or not (np.all(np.isfinite(c)) and np.all(np.isfinite(A))):
            raise ValueError(f"ellipsoid: centre_mm is 3 finite numbers and axes a finite 3x3 matrix (or 3 "
                             f"lengths with directions), got shapes {c.shape} and {A.shape}")
        U, S, _ = np.linalg.svd(A * float(scale))          # the sphere's own turn (V^T) changes nothing
        if np.linalg.det(U) < 0:
            U[:, 2] *= -1.0                                 # a proper rotation: the same surface
        M = np.eye(4)
        M[:3, :3] = U * (np.maximum(S, min_mm) / 1000.0)[None, :]
        M[:3, 3] = c / 1000.0
        sphere = {"type": "SphereGeometry", "radius": 1.0, "widthSegments": 40, "heightSegments": 24}
        path = "/" + name.strip("/")
        self._set_object(path, _object(path, sphere, _phong(color, opacity), matrix=M))
        return self

    # --- animation ----------------------------------------------------------------------------
    def animate(self, times_s, axes_deg, name="kr5", trace=True, play=True, loop=False, fps=25.0,
                controls=None):
        """Animate robot `name` along sampled axes (N, 6) in deg at times_s (N,). It plays once, from
        its start, when its view first comes into sight on the page (at least partly in the window;
        not at page load, so an animation further down waits until it is scrolled to); a view out
        of sight draws nothing and goes on where it left off when it is back. With play=False it
        stays at its start until its play control is pressed. Its play controls (play, pause,
        reset, a time slider) are under meshcat's folded panel, "Open Controls" -> Animations, or
        open from the start with controls=True.

        Samples are thinned to at most fps per second of motion; a joint out of
        its Table 4.1 range shows its red ring while it is out. With trace=True
        the flange path is drawn.

        Example:
            >>> t = np.linspace(0, 1, 11)
            >>> q = HOME_DEG + np.outer(t, [30, 0, 0, 0, 0, 0])
            >>> View().robot().animate(t, q).size_bytes() > 0
            True
        """
        t = np.asarray(times_s, dtype=float).reshape(-1)
        q = np.asarray(axes_deg, dtype=float).reshape(-1, 6)
        if len(t) != len(q) or len(t) < 2:
            raise ValueError(f"animate needs as many times as axes rows (>= 2), got {len(t)} and {len(q)}")
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(t))):
            row = int(np.argmax(~np.isfinite(q).all(1) | ~np.isfinite(t)))
            raise ValueError(f"animate: sample {row} is not finite (t={t[row]}, axes={q[row]})")
        if np.any(np.diff(t) < 0):
            raise ValueError("animate: times_s must not decrease")
        if controls is not None:
            self.controls = bool(controls)
        keep = _thin(t, fps)
        t, q = t[keep] - t[0], q[keep]
        if name.strip("/") not in self._robots:
            self.robot(q[0], name=name)
        name = name.strip("/")
        frames = self._robots[name] @ model.link_frames(q)          # (N, 8, 4, 4)
        clips = []
        for k, link in enumerate(model.LINK_NAMES):
            pos = frames[:, k, :3, 3]
            quat = _quaternions(frames[:, k, :3, :3])
            clips.append({"path": f"{_ROOT}/{name}/{link}", "clip": {"fps": 1, "name": "default", "tracks": [
                {"name": ".position", "type": "vector3",
                 "keys": [{"time": float(ti), "value": [float(v) for v in p]} for ti, p in zip(t, pos)]},
                {"name": ".quaternion", "type": "quaternion",
                 "keys": [{"time": float(ti), "value": [float(v) for v in qq]} for ti, qq in zip(t, quat)]},
            ]}})
        for path, T in self._tool_parts(name):
            F = frames[:, 7] @ T
            clips.append({"path": _ROOT + path, "clip": {"fps": 1, "name": "default", "tracks": [
                {"name": ".position", "type": "vector3",
                 "keys": [{"time": float(ti), "value": [float(v) for v in p]} for ti, p in zip(t, F[:, :3, 3])]},
                {"name": ".quaternion", "type": "quaternion",
                 "keys": [{"time": float(ti), "value": [float(v) for v in qq]}
                          for ti, qq in zip(t, _quaternions(F[:, :3, :3]))]},
            ]}})
        lo, hi = model.LIMITS_DEG.T
        bad = (q < lo) | (q > hi)
        for i in range(6):
            if ("o", f"/{name}/{model.LINK_NAMES[i + 1]}/limit") in self._cmds and bad[:, i].any():
                clips.append({"path": f"{_ROOT}/{name}/{model.LINK_NAMES[i + 1]}/limit", "clip": {
                    "fps": 1, "name": "default", "tracks": [{"name": ".visible", "type": "bool", "keys": [
                        {"time": float(ti), "value": bool(b)} for ti, b in zip(t, bad[:, i])]}]}})
        self._anim = {"clips": clips, "options": {"play": bool(play), "repetitions": 1000000 if loop else 1},
                      "t0": float(np.asarray(times_s, float).reshape(-1)[0]), "end": float(t[-1]), "fps": fps}
        self._put_animation()
        if trace:
            self.trace(frames[:, 7, :3, 3] * 1000.0, name=f"{name}_trace")
        return self

    def _put_animation(self):
        a = self._anim
        self._put(("a",), {"type": "set_animation", "path": "", "animations": a["clips"] + self._hit_clips,
                           "options": a["options"]}, single=True)

    # --- the work cell, the tool and contacts (kr5lib.cell) ----------------------------------------
    def tool(self, tool_urdf=None, name="kr5", tcp=False, scale_mm=90.0, _move=True):
        """Put a tool on the flange of robot `name`: the <visual> meshes of tool_urdf (a URDF whose
        root is KUKA's flange frame, as kr5lib.cell's torch; default that torch), moving with the
        robot in set_axes and animate. tcp=True draws the tool's frame `tcp` (its $TOOL) as a
        labelled triad at the TCP.

        The part at path /<name>/tool/<body> stands at link_frames(axes)[7] @ placement, the flange
        frame of kr5lib.model composed with the body's placement in the URDF; the TCP frame at
        /<name>/tcp is kuka.forward(axes, tool=$TOOL) as a matrix.

        Example:
            >>> v = View().robot().tool(tcp=True)
            >>> sorted(p for p in v._cmds if p[0] == "o" and p[1].startswith("/kr5/tool/"))
            [('o', '/kr5/tool/nozzle'), ('o', '/kr5/tool/torch'), ('o', '/kr5/tool/wire'), ('o', '/kr5/tool/wire_tip')]
        """
        from kr5lib import cell as cell_mod

        name = name.strip("/")
        if name not in self._robots:
            raise KeyError(f"no robot named {name!r} in this view (robots: {', '.join(self._robots) or 'none'})")
        urdf = cell_mod.TORCH_URDF if tool_urdf is None else Path(tool_urdf)
        if not Path(urdf).is_file():
            raise FileNotFoundError(f"{urdf}: no such tool URDF")
        c = cell_mod.load(None, urdf)
        self.delete(f"/{name}/tool")
        self.delete(f"/{name}/tcp")
        parts = []
        color, opacity = self._paint[name]
        for body, mesh, rgba, frame, T in c.visuals():
            if frame != 7:
                continue
            path = f"/{name}/tool/{body}"
            rgb = tuple(float(v) for v in rgba[:3]) if color is None else color
            self._set_object(path, _object(path, _mesh_geometry(mesh), _phong(rgb, opacity, flatShading=True)))
            parts.append((body, path, T, mesh, rgb))
        tcp_T = c.tool_frames.get("tcp")
        self._tools[name] = {"parts": parts, "tcp": tcp_T if tcp else None, "urdf": str(urdf)}
        if tcp and tcp_T is not None:
            self._triad(f"/{name}/tcp", np.eye(4), "TCP", scale_mm)
        elif tcp:
            raise ValueError(f"{urdf}: the tool has no frame named 'tcp' to draw")
        if _move:
            self.set_axes(self._axes[name], name)
        return self

    def _tool_parts(self, name):
        """(scene path, placement in the flange frame, m) of what moves with robot `name`'s flange."""
        t = self._tools.get(name)
        if not t:
            return []
        out = [(path, T) for _, path, T, _, _ in t["parts"]]
        if t["tcp"] is not None:
            out.append((f"/{name}/tcp", t["tcp"]))
        return out

    # colours that read in a view: a light floor, a grey table, a dark fixture, a blue-grey part
    CELL_COLORS = {"floor": (0.90, 0.90, 0.91), "table": (0.56, 0.58, 0.61), "fixture": (0.20, 0.22, 0.27),
                   "workpiece": (0.50, 0.66, 0.86)}
    SEAM_COLOR = (1.0, 0.78, 0.0)
    CONTACT_COLOR = (0.9, 0.05, 0.05)

    def cell(self, cell=None, name="cell", seams=True):
        """Draw the bodies of a work cell (kr5lib.cell.Cell; default kr5lib.cell.load(), the welding
        cell) from the meshes of its URDF, fixed in $ROBROOT at /<name>/<body>: the floor light (just
        under the floor grid), the table grey, the fixture dark, the workpiece blue-grey, any other
        body in its URDF colour. With seams=True the workpiece's seams are drawn as yellow lines: from
        each frame `X_start` to `X_end` of the cell, and a circle about each `X_centre` of the radius
        of the cylinder that stands on it. robot(torch=True) or tool() puts the torch on the flange.

        Example:
            >>> v = View().cell()
            >>> sorted(v._cells["cell"])
            ['fixture', 'floor', 'table', 'workpiece']
        """
        from kr5lib import cell as cell_mod

        c = cell_mod.load() if cell is None else cell
        name = name.strip("/")
        self.delete("/" + name)
        bodies = {}
        for body, mesh, rgba, frame, T in c.visuals():
            if frame != -1:
                continue
            path = f"/{name}/{body}"
            rgb = self.CELL_COLORS.get(body, tuple(float(v) for v in rgba[:3]))
            # the floor's top is z = 0, where the grid lies: pushed back in depth, the grid shows
            extra = {"polygonOffset": True, "polygonOffsetFactor": 2, "polygonOffsetUnits": 2} if body == "floor" else {}
            self._set_object(path, _object(path, _mesh_geometry(mesh), _phong(rgb, flatShading=True, **extra)))
            self._set_transform(path, T)
            bodies[body] = (path, rgb, mesh)
        self._cells[name] = bodies
        if seams:
            for k, P in enumerate(self._seam_lines(c)):
                # a line (for a live server) and a tube 3 mm thick around it, which a page draws wider than 1 px
                self.trace(P * 1000.0, name=f"{name}/seams/{k}", color=self.SEAM_COLOR)
                self._set_object(f"/{name}/seams/{k}_tube", _object(f"{name}/seams/{k}_tube", _tube(P, 0.003),
                                                                    _phong(self.SEAM_COLOR)))
        return self

    @staticmethod
    def _seam_lines(c):
        """Polylines (m) of the seams named by a cell's frames: X_start..X_end, circles about X_centre."""
        lines = []
        for fname, T in sorted(c.frames.items()):
            if fname.endswith("_start") and fname[:-6] + "_end" in c.frames:
                lines.append(np.array([T[:3, 3], c.frames[fname[:-6] + "_end"][:3, 3]]))
            elif fname.endswith("_centre"):
                centre = T[:3, 3]
                radii = [float(g.radius) for _, g, P in c._pieces
                         if hasattr(g, "radius") and hasattr(g, "halfLength")
                         and np.linalg.norm(P[:2, 3] - centre[:2]) < 1e-6 and abs(P[2, 2]) > 1 - 1e-9]
                if radii:
                    a = np.linspace(0.0, 2 * np.pi, 65)
                    lines.append(centre + radii[0] * np.stack([np.cos(a), np.sin(a), 0 * a], 1) @ T[:3, :3].T)
        return lines

    def _body_path(self, body, name, cell_name):
        """(scene path, rgb, opacity, geometry) of a body a hit names: a robot link, a tool part, a cell body."""
        body = str(body)
        if body in model.LINK_NAMES and name in self._robots:
            color, opacity = self._paint[name]
            rgba = model.link_color(body) if color is None or body == "mounting_flange" else color
            return f"/{name}/{body}", tuple(float(v) for v in rgba[:3]), opacity, _link_geometry(body)
        for b, path, _, mesh, rgb in self._tools.get(name, {}).get("parts", []):
            if b == body:
                return path, rgb, self._paint[name][1], _mesh_geometry(mesh)
        if body in self._cells.get(cell_name, {}):
            path, rgb, mesh = self._cells[cell_name][body]
            return path, rgb, 1.0, _mesh_geometry(mesh)
        known = list(model.LINK_NAMES if name in self._robots else ())
        known += [b for b, *_ in self._tools.get(name, {}).get("parts", [])] + list(self._cells.get(cell_name, {}))
        raise KeyError(f"contacts: no body {body!r} in this view (robot {name!r}, cell {cell_name!r}: "
                       f"{', '.join(known) or 'none drawn'})")

    def contacts(self, hits=(), name="kr5", cell_name="cell"):
        """Turn the bodies in contact red: hits is a list of kr5lib.cell.Hit (its two bodies) or a set
        of body names (Cell.touching); every other body gets its colour back, so contacts(()) clears.

        In an animated view (animate() first) the Hit records are placed in time instead: each body
        of a hit shows red from the hit's t_start_s through its t_end_s (program time, as the
        animation's times; off one frame, 1/fps, after it), and stays red if the motion ends in it. meshcat animates transforms and visibility, not colours, so the
        red is a red copy of the body that the animation shows and hides.

        Example:
            >>> from kr5lib import cell
            >>> v = View().robot([0, -180, -15, 0, 0, 0]).cell()
            >>> sorted(v.contacts(cell.load().touching([0, -180, -15, 0, 0, 0]))._red)
            ['/kr5/arm', '/kr5/column']
        """
        hits = list(hits)
        timed = self._anim is not None and hits and all(hasattr(h, "body_a") for h in hits)
        names = set()
        for h in hits:
            names.update((h.body_a, h.body_b) if hasattr(h, "body_a") else (h,))
        found = {b: self._body_path(b, name, cell_name) for b in sorted(names)}    # names checked first
        with self._batched():
            for path, (rgb, opacity) in list(self._red.items()):
                self._set_property(path + "/<object>", "color", [float(v) for v in rgb] + [opacity])
                del self._red[path]
            for key in [k for k in self._cmds if k[0] == "o" and k[1].endswith("/hit")]:
                self.delete(key[1])
            self._hit_clips = []
            if not timed:
                for b, (path, rgb, opacity, _) in found.items():
                    self._red[path] = (rgb, opacity)
                    self._set_property(path + "/<object>", "color", [float(v) for v in self.CONTACT_COLOR] + [1.0])
            else:
                a = self._anim
                spans = {}
                for h in hits:
                    # red from the first sample of the hit through its last (one frame past it,
                    # never past the end); a hit that lasts to the last sample stays red
                    t0 = max(float(h.t_start_s) - a["t0"], 0.0)
                    last = float(h.t_end_s) - a["t0"] >= a["end"] - 1e-9
                    t1 = np.inf if last else min(float(h.t_end_s) - a["t0"] + 1.0 / a["fps"], a["end"])
                    for b in (h.body_a, h.body_b):
                        spans.setdefault(b, []).append((t0, t1))
                for b, sp in spans.items():
                    path, rgb, opacity, geometry = found[b]
                    over = path + "/hit"
                    self._set_object(over, _object(over, geometry, _phong(self.CONTACT_COLOR, flatShading=True)))
                    self._clones[("o", over)] = {"op": "clone", "src": _ROOT + path, "path": _ROOT + over,
                                                 "color": _rgb_int(self.CONTACT_COLOR), "opacity": 1.0}
                    self._set_property(over, "visible", False)
                    keys = [{"time": 0.0, "value": False}]
                    for t0, t1 in _union(sp):          # keys in time order: overlapping hits merged
                        keys.append({"time": t0, "value": True})
                        if np.isfinite(t1):            # else: in contact when the motion stops
                            keys.append({"time": t1, "value": False})
                    self._hit_clips.append({"path": _ROOT + over, "clip": {"fps": 1, "name": "default", "tracks": [
                        {"name": ".visible", "type": "bool", "keys": keys}]}})
                    self._red[over] = (self.CONTACT_COLOR, 1.0)
                self._put_animation()
        return self

    def reach(self, r, name="reach", size_mm=None, camera=True):
        """A kr5lib.cell.Reach as points on the table: at each grid point a small dot for every status
        S the torch reaches it with (eight places around the point, one per S, in S's colour), a grey
        dot where no S does, and a legend of the colours in the view's label style. camera=True
        looks at the table from the robot's side and above.

        Example:
            >>> from kr5lib import cell
            >>> v = View().cell().reach(cell.reach(spacing_mm=100.0))
            >>> ("o", "/reach/legend/none") in v._cmds
            True
        """
        name = name.strip("/")
        self.delete("/" + name)
        xs, ys = np.asarray(r.x_mm, float), np.asarray(r.y_mm, float)
        step = min(np.diff(xs).min() if len(xs) > 1 else 100.0, np.diff(ys).min() if len(ys) > 1 else 100.0)
        X, Y = np.meshgrid(xs, ys)                                   # (ny, nx), as r.reached[..., S]
        z = float(r.z_mm) + 2.0
        ring = 0.27 * step * np.stack([np.cos(np.arange(8) * np.pi / 4 + np.pi / 2),
                                       np.sin(np.arange(8) * np.pi / 4 + np.pi / 2)], 1)
        pts, cols = [], []
        none = ~r.reached.any(-1)
        for iy, ix in zip(*np.nonzero(none)):
            pts.append([X[iy, ix], Y[iy, ix], z])
            cols.append(REACH_NONE)
        for s_ in range(8):
            for iy, ix in zip(*np.nonzero(r.reached[..., s_])):
                pts.append([X[iy, ix] + ring[s_, 0], Y[iy, ix] + ring[s_, 1], z])
                cols.append(REACH_COLORS[s_])
        size = 0.45 * step if size_mm is None else float(size_mm)
        if pts:
            self.points(np.array(pts), np.array(cols), name=f"{name}/points", size_mm=size)
        # the legend: labels one under the other from the table's far left corner, in the colours of S
        from kr5lib import kuka

        at = np.array([xs.max() + step, ys.max() + step, z]) / 1000.0
        entries = [(f"S {s_} {kuka.format_status(s_)}: {int(r.reached[..., s_].sum())} points", REACH_COLORS[s_], str(s_))
                   for s_ in range(8) if r.reached[..., s_].any()]
        entries.append((f"none: {int(none.sum())} points", REACH_NONE, "none"))
        a, b, c = r.abc_deg
        entries.insert(0, (f"reach at A {a:g}, B {b:g}, C {c:g}", (0.11, 0.14, 0.19), "title"))
        for k, (text, rgb, key) in enumerate(entries):
            self._label(f"/{name}/legend/{key}", text, at, 0.1, px=15, anchor=(0.0, 1.2 * k),
                        color="#%02x%02x%02x" % tuple(int(round(200 * v)) for v in rgb))
        if camera:
            mid = np.array([(xs.min() + xs.max()) / 2, (ys.min() + ys.max()) / 2, z])
            span = max(np.ptp(xs), np.ptp(ys), 300.0)
            self.camera(mid + span * np.array([0.3, -1.1, 1.2]), mid, fov_deg=45.0)
        return self

    # --- output -------------------------------------------------------------------------------
    def _commands_js(self):
        """The scene for the page: meshcat commands in base64, copies of shared meshes as JSON."""
        items = []
        for k, p in self._cmds.items():
            items.append(json.dumps(self._clones[k]) if k in self._clones
                         else '"' + base64.b64encode(p).decode("ascii") + '"')
            if k in self._labels:
                items.append(json.dumps(self._labels[k]))
        return "[" + ",".join(items) + "]"

    def html(self, standalone=False, script=None):
        """The view as HTML. standalone=True: a complete page with the viewer script (for a
        file or a browser). Otherwise a fragment for a notebook output that includes the
        script only if `script` is True (default: the first view shown in this kernel)."""
        if standalone:
            return ("<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>KR 5 arc</title>"
                    "<style>html,body{margin:0;height:100%;overflow:hidden}</style></head><body>\n"
                    + self._fragment(True, "100vh") + "\n</body></html>\n")
        return self._fragment(bool(script), f"{self.height}px")

    def _fragment(self, with_script, height_css):
        cmds = self._commands_js()
        head = f"<script>{viewer_script()}</script>\n<script>{PENDING_JS}</script>\n" if with_script else ""
        # each display has a pane of its own (a view shown twice draws twice); live updates go
        # to every pane of the view (kr5viewers[view id].panes)
        self._panes += 1
        pane = f"{self.id}-{self._panes}"
        readout = ""
        if self._readout is not None:
            readout = (f'<pre class="kr5-readout" data-kr5-view="{self.id}" style="position:absolute;left:6px;'
                       'top:6px;margin:0;padding:4px 7px;font:12px/1.35 monospace;color:#1d2330;'
                       'background:rgba(255,255,255,0.85);border-radius:4px;pointer-events:none;z-index:2">'
                       + html_lib.escape(self.readout_text()) + "</pre>")
        # border-box: the border goes inside the 100% width, so that no output gets a scrollbar
        return (f'<div class="kr5-view" style="position:relative;box-sizing:border-box;width:100%;'
                f'max-width:100%;height:{height_css};overflow:hidden;border:1px solid #ccd">'
                f'<div id="{pane}" style="width:100%;height:100%"></div>{readout}</div>\n' + head
                + "<script>\n" + BOOT_JS.replace("__ID__", self.id).replace("__PANE__", pane)
                .replace("__CMDS__", cmds)
                .replace("__TARGET__", json.dumps(self._camera_target))
                .replace("__CAMERAS__", json.dumps(self._cameras))
                .replace("__CONTROLS__", "true" if self.controls else "false")
                + "\n</script>")

    def size_bytes(self, standalone=False):
        """Size of the view's HTML in bytes (the viewer script adds about 0.85 MB when included)."""
        return len(self.html(standalone=standalone, script=False).encode("utf-8"))

    def save(self, path):
        """Write a standalone HTML page of the view; returns the path."""
        path = Path(path)
        path.write_text(self.html(standalone=True), encoding="utf-8")
        return path

    def _repr_html_(self):
        run = _execution_count()
        if self._displayed == (run, self._version):
            return None        # shown by show() in this very cell and unchanged: not twice
        cell, deleted = _cell_of_request()
        with_script = script_needed(cell, run, deleted)    # once per kernel (kr5lib.page)
        fragment = self.html(script=with_script)
        if with_script:
            script_sent(cell, run)
        self._displayed = (run, self._version)
        self._attach_page()
        return fragment

    def __repr__(self):
        robots = ", ".join(self._robots) or "no robot"
        anim = ", animated" if ("a",) in self._cmds else ""
        return f"<kr5lib.viz.View {self.id}: {robots}{anim}, {self.size_bytes() / 1e3:.0f} kB>"

    def show(self):
        """Display the view (a snapshot of the scene now) in the notebook; returns None."""
        from IPython.display import HTML, display

        fragment = self._repr_html_()
        if fragment is None:            # already shown in this cell as it is
            self._displayed = None
            fragment = self._repr_html_()
        display(HTML(fragment))

    # --- live updates -------------------------------------------------------------------------
    def _attach_page(self):
        """After a view is shown, push new commands to the page while the kernel runs."""
        if self._shown:
            return
        self._shown = True
        channel = _page_channel()
        if channel is None:
            return
        view_id = self.id

        def push(batch):
            channel.send(view_id, [packed for _, packed in batch], self.readout_text() or None)

        self._sinks.append(push)

    def serve(self):
        """Mirror the view on a live meshcat server; returns its URL (open it in a browser tab).

        Every later call on the view goes to the server at once. The server is a
        child process that cannot outlive this Python process (see `Server`);
        `view.server.stop()` ends it earlier.
        """
        if getattr(self, "server", None) is None or not self.server.alive():
            self.server = Server()
            self._sinks.append(self.server.send)
        self.server.send([(None, packed) for packed in self._cmds.values()])
        return self.server.web_url

    def iframe(self, height=None):
        """The live server's page in a notebook output (blank once the kernel is gone:
        use the view itself, `show()`, for anything that must survive an export)."""
        from IPython.display import HTML

        url = self.serve()
        return HTML(f'<iframe src="{url}" style="width:100%;height:{height or self.height}px;border:0"></iframe>')


def _union(spans):
    """Time spans [(t0, t1), ...] merged where they overlap or touch, in time order.

    >>> _union([(0.4, 0.9), (0.4, 3.0), (5.0, 6.0), (1.0, 2.0)])
    [(0.4, 3.0), (5.0, 6.0)]
    """
    out = []
    for t0, t1 in sorted(spans):
        if out and t0 <= out[-1][1]:
            out[-1] = (out[-1][0], max(out[-1][1], t1))
        else:
            out.append((t0, t1))
    return out


def _safe(label):
    return "".join(ch if ch.isalnum() or ch in "_-" else "_" for ch in str(label)) or "_"


def _thin(t, fps):
    """Indices of samples at least 1/fps apart (always keeping the first and the last)."""
    keep, last = [0], t[0]
    for k in range(1, len(t) - 1):
        if t[k] - last >= 1.0 / fps - 1e-12:
            keep.append(k)
            last = t[k]
    keep.append(len(t) - 1)
    return np.array(keep)


# --- one-call views ---------------------------------------------------------------------------

def show(axes_deg=HOME_DEG, height=420, **robot_kw):
    """A view of the robot at axes_deg (deg), shown in the notebook; returns the View.

    Example:
        >>> v = show([0, -90, 90, 0, 0, 0])   # doctest: +SKIP
    """
    view = View(height=height).robot(axes_deg, **robot_kw)
    if _in_kernel():
        view.show()
    return view


# colours of the statuses S 0..7 in a reach view, and of a point that none reaches
REACH_COLORS = [(0.12, 0.47, 0.71), (1.0, 0.5, 0.05), (0.17, 0.63, 0.17), (0.58, 0.4, 0.74),
                (0.55, 0.34, 0.29), (0.89, 0.47, 0.76), (0.09, 0.75, 0.81), (0.74, 0.74, 0.13)]
REACH_NONE = (0.72, 0.72, 0.74)

_PALETTE = [(0.95, 0.40, 0.0), (0.15, 0.45, 0.85), (0.2, 0.65, 0.3), (0.75, 0.2, 0.6),
            (0.85, 0.7, 0.1), (0.1, 0.65, 0.7), (0.55, 0.35, 0.2), (0.45, 0.45, 0.5)]


def solutions(axes_deg_list, labels=None, target_pose_mm=None, columns=4, spacing_mm=(3300.0, 2000.0),
              height=None, display=True, view_from_deg=0.0):
    """Several robots side by side, one per row of axes_deg_list (k, 6), like seed Fig. 2.1.

    The robots stand in a grid read like a page: `columns` to a row from left to right (spacing_mm[1]
    apart), the rows one behind the other (at least spacing_mm[0] apart) and seen from above, so that
    each row stands higher in the picture than the one in front of it, no robot hides another and no
    label covers another robot (kr5lib.layout.solutions_layout computes where each lands on screen, for
    every notebook width from kr5lib.layout.NARROWEST_PX up; view_from_deg
    turns the camera toward the side, e.g. -60 to see A2 and A3 turn). Each robot
    has its own colour and its label just above it (default: S and T as KRL writes them, 'B010',
    kr5lib.kuka.status_turn); with target_pose_mm each also shows the target frame, which its flange
    must meet. Rows of NaN (a branch that does not exist) leave their place empty, labelled so.

    Example:
        >>> v = solutions([[0, -90, 90, 0, 0, 0], [0, -90, 90, 0, 30, 0]], labels=["a", "b"], display=False)
        >>> sorted(v._robots), v._labels[("o", "/labels/sol1")]["text"]
        (['sol0', 'sol1'], 'b')
    """
    Q = np.asarray(axes_deg_list, dtype=float).reshape(-1, 6)
    n = len(Q)
    if labels is None:
        from kr5lib import kuka

        S, T = kuka.status_turn(np.nan_to_num(Q))
        labels = [f"S {kuka.format_status(s)}\nT {kuka.format_turn(t)}" if np.all(np.isfinite(q))
                  else "no solution" for q, s, t in zip(Q, np.atleast_1d(S), np.atleast_1d(T))]
    if len(labels) != n:
        raise ValueError(f"{n} robots but {len(labels)} labels")
    height = height or 260 + 190 * (-(-n // columns))
    lay = solutions_layout(Q, columns=columns, spacing_mm=spacing_mm, height_px=height, view_from_deg=view_from_deg,
                           label_texts=labels)
    view = View(height=height, grid=False)
    for k, q in enumerate(Q):
        off = lay["offsets_mm"][k]
        view._label(f"/labels/sol{k}", labels[k], tuple(lay["labels_mm"][k] / 1000.0), 0.9,
                    px=15, anchor=(0.5, 0.0), color="#%02x%02x%02x" % tuple(
                        int(170 * v) for v in _PALETTE[k % len(_PALETTE)]))
        view._stick(f"/pads/sol{k}", off - [0, 0, 2.0], off, radius_mm=lay["pad_mm"], color=(0.86, 0.87, 0.9))
        if not np.all(np.isfinite(q)):
            continue
        view.robot(q, name=f"sol{k}", color=_PALETTE[k % len(_PALETTE)], offset_mm=off)
        if target_pose_mm is not None:
            T = _pose_matrix_mm(target_pose_mm).copy()
            T[:3, 3] += off
            view._triad(f"/targets/sol{k}", T, "", 200.0)
    view.camera(position_mm=lay["camera_mm"], target_mm=lay["target_mm"], fov_deg=lay["fov_deg"])
    # the page takes the camera made for its width (kr5lib.layout: the robots stay, the camera comes nearer)
    view._cameras = [[int(w), (np.asarray(e) / 1000.0).tolist(), (np.asarray(a) / 1000.0).tolist()]
                     for w, e, a in lay["cameras"]]
    if display and _in_kernel():
        view.show()
    return view


def reach_view(r, cell=None, height=480, display=True, robot=True):
    """A kr5lib.cell.Reach as a 3D view: the cell (default the welding cell), the robot at HOME
    (robot=True) and the table's points coloured by the S they are reached with (View.reach).

    Example:
        >>> from kr5lib import cell
        >>> v = reach_view(cell.reach(spacing_mm=100.0), display=False)
        >>> ("o", "/reach/points") in v._cmds and "cell" in v._cells
        True
    """
    view = View(height=height)
    if robot:
        view.robot(HOME_DEG)
    view.cell(cell).reach(r)
    if display and _in_kernel():
        view.show()
    return view


def live(*children, layout=None):
    """A VBox of the widgets that drive shown views, with the kernel's channel to the page inside.

    A view shown in a cell is a static page; what the kernel changes afterwards (a slider moved,
    a button clicked) reaches it through a hidden ipywidgets Output, the channel, which must be
    on the page to carry anything. Every widget the course builds for a view (jog, the pendant)
    is made by this function, so it cannot be shown without its channel.

    Example:
        >>> box = live()       # outside a kernel: a plain VBox   # doctest: +SKIP
    """
    import ipywidgets as widgets

    channel = _page_channel()
    items = list(children)
    if channel is not None:
        items.append(channel.out)
        channel.displayed = True
    return widgets.VBox(items, layout=layout or widgets.Layout())


def jog(axes_deg=HOME_DEG, view=None, name="kr5", height=420, frames=False, readout=True, cell=None,
        torch=None, tool=None):
    """Six sliders A1..A6 (ranges of Table 4.1) that move the robot of a shown view.

    Returns (view, box). The view is shown first (and stays in a static export at the axes it
    started with), with the flange pose X, Y, Z, A, B, C and S, T read out in its corner
    (readout=True); the box holds the sliders, a "DH frames" checkbox (the frames of chapter 01
    moving with the robot, on from the start with frames=True) and the channel that pushes each
    move to the page, which redraws at once.

    In a work cell: cell (a kr5lib.cell.Cell, or True for the welding cell) draws the cell and,
    unless torch=False, puts the cell's tool (the torch) on the flange; the readout then gives
    the TCP, with tool ($TOOL; default kr5lib.cell.TORCH_TOOL when the torch is drawn).

    Example:
        >>> view, box = jog([0, -90, 90, 0, 0, 0])   # doctest: +SKIP
        >>> view, box = jog(cell=True)                 # the welding cell, the torch, its TCP  # doctest: +SKIP
    """
    import ipywidgets as widgets
    from IPython.display import display

    if cell is True:
        from kr5lib import cell as cell_mod

        cell = cell_mod.load()
    if torch is None:
        torch = cell is not None
    if view is None:
        view = View(height=height).robot(axes_deg, name=name)
    if cell is not None:
        view.cell(cell)
    if torch:
        from kr5lib import cell as cell_mod

        urdf = cell.tool_urdf if cell is not None and cell.tool_urdf is not None else cell_mod.TORCH_URDF
        view.tool(urdf, name=name, tcp=True)
        if tool is None and Path(urdf).resolve() == cell_mod.TORCH_URDF.resolve():
            tool = cell_mod.TORCH_TOOL
    if readout:
        view.readout(name, tool=tool)
    view.follow_frames(name, visible=bool(frames))
    sliders = [widgets.FloatSlider(value=float(a), min=float(lo), max=float(hi), step=0.5,
                                   description=f"A{i + 1}", continuous_update=True,
                                   layout=widgets.Layout(width="95%"))
               for i, (a, (lo, hi)) in enumerate(zip(axes_deg, model.LIMITS_DEG))]
    show_frames = widgets.Checkbox(value=bool(frames), description="DH frames", indent=False)

    def moved(_change):
        view.set_axes([s.value for s in sliders], name=name)

    for s in sliders:
        s.observe(moved, names="value")
    show_frames.observe(lambda change: view.show_frames(change["new"], name), names="value")
    view.show()
    box = live(*sliders, show_frames)
    display(box)
    return view, box

"""The page transport of kr5lib.viz: how a recorded view reaches the notebook page and stays live.

A view (kr5lib.viz.View) is a list of meshcat commands. This module carries them: meshcat's
viewer script (`viewer_script`, 0.85 MB, put into the page once per kernel: `script_needed`,
`script_sent`, `reset_page`), the boot script that starts one viewer per display of a view
(`BOOT_JS`, each display in a pane of its own, which draws only while it is in sight and plays
its animation when it first comes into sight), the live channel to the shown panes (`Channel`,
a hidden ipywidgets Output that runs `PUSH_JS` with the new commands, and `page_channel`), a
live meshcat server for a separate tab that dies with its kernel (`Server`), and what the kernel
knows of the cell being run (`cell_of_request`, `execution_count`, `in_kernel`).

Nothing here knows the robot: it moves bytes and scripts.

>>> "window.MeshCat" in BOOT_JS and "__PANE__" in BOOT_JS
True
"""
from __future__ import annotations

import base64
import importlib.util
import json
import os
from pathlib import Path

import umsgpack

__all__ = ["viewer_script", "reset_page", "script_needed", "script_sent", "page_channel", "Channel",
           "Server", "BOOT_JS", "PENDING_JS", "PUSH_JS", "cell_of_request", "execution_count", "in_kernel"]

# meshcat's browser viewer, found without importing meshcat (which pulls in zmq and tornado)
_VIEWER_JS = Path(importlib.util.find_spec("meshcat").origin).resolve().parent / "viewer" / "dist" / "main.min.js"
_SCRIPT_SENT = False   # has this kernel already put the viewer script into the page?
_SCRIPT_CELL = None    # (cell id, execution count) of the output that carries it


def viewer_script():
    """meshcat's viewer (main.min.js) wrapped so that it always defines window.MeshCat.

    The bundle is UMD: on a page with an AMD loader (require.js, which some
    notebook exports include) it would register a module instead of the global;
    the wrapper hides define/module/exports from it.
    """
    src = _VIEWER_JS.read_text(encoding="utf-8")
    if "</script" in src.lower():
        raise RuntimeError(f"{_VIEWER_JS}: contains '</script' and cannot be inlined")
    return "(function(define, module, exports){\n" + src + "\n}).call(window);"


def script_needed(cell, run, deleted):
    """Must the viewer script go with the view displayed now (cell id, execution count, ids of
    cells deleted since)? Yes for the first view of the kernel, and again when the output that
    carried it is being replaced (its cell runs again) or its cell was deleted."""
    carrier_gone = _SCRIPT_CELL is not None and _SCRIPT_CELL[0] is not None and (
        (cell == _SCRIPT_CELL[0] and run != _SCRIPT_CELL[1]) or _SCRIPT_CELL[0] in deleted)
    return not _SCRIPT_SENT or carrier_gone


def script_sent(cell, run):
    """Note that the output of this cell and run carries the viewer script."""
    global _SCRIPT_SENT, _SCRIPT_CELL
    _SCRIPT_SENT, _SCRIPT_CELL = True, (cell, run)


# A meshcat server that cannot outlive its parent: the child asks the kernel to kill it when
# the parent dies (PR_SET_PDEATHSIG, Linux) and also watches the parent's pid, because nbval
# kills kernels outright and an atexit hook never runs then.
_SERVER_MAIN = r"""
import os, sys, threading, time
parent = int(sys.argv[1])
def watch():
    while True:
        if os.getppid() != parent:
            os._exit(0)
        time.sleep(0.25)
threading.Thread(target=watch, daemon=True).start()
sys.argv = ["meshcat-server"]
from meshcat.servers.zmqserver import main
main()
"""


def _die_with_parent():
    """preexec_fn: SIGKILL this child when the process that started it dies (Linux)."""
    try:
        import ctypes
        import signal

        libc = ctypes.CDLL(None, use_errno=True)
        PR_SET_PDEATHSIG = 1
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):
        pass     # not Linux: the pid watchdog still ends the server


class Server:
    """A live meshcat server process for View.serve(); pid, zmq_url and web_url."""

    def __init__(self, timeout_s=20.0):
        import subprocess
        import sys
        import time

        import zmq

        import threading

        # PR_SET_PDEATHSIG fires when the starting *thread* ends: use it from the main thread
        # only (where a kernel runs its cells); the pid watchdog covers the other cases.
        on_main = threading.current_thread() is threading.main_thread()
        self.proc = subprocess.Popen([sys.executable, "-u", "-c", _SERVER_MAIN, str(os.getpid())],
                                     stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                                     preexec_fn=_die_with_parent if os.name == "posix" and on_main else None)
        self.pid = self.proc.pid
        self.zmq_url = self.web_url = None
        deadline = time.monotonic() + timeout_s
        while self.web_url is None:
            line = self.proc.stdout.readline().decode("utf-8", "replace").strip()
            if not line and self.proc.poll() is not None:
                raise RuntimeError(f"the meshcat server exited at start (code {self.proc.returncode})")
            if line.startswith("zmq_url="):
                self.zmq_url = line.split("=", 1)[1]
            elif line.startswith("web_url="):
                self.web_url = line.split("=", 1)[1]
            if time.monotonic() > deadline:
                self.stop()
                raise RuntimeError(f"the meshcat server did not start within {timeout_s} s")
        self.proc.stdout.close()
        self._socket = zmq.Context.instance().socket(zmq.REQ)
        self._socket.setsockopt(zmq.RCVTIMEO, 5000)     # a dead server must not hang the kernel
        self._socket.setsockopt(zmq.LINGER, 0)
        self._socket.connect(self.zmq_url)

    def alive(self):
        return self.proc.poll() is None

    def send(self, batch):
        """Forward packed meshcat commands [(cmd or None, packed), ...] to the server."""
        import zmq

        if not self.alive():
            return
        for _, packed in batch:
            cmd = umsgpack.unpackb(packed)
            try:
                self._socket.send_multipart([cmd["type"].encode(), cmd.get("path", "").encode(), packed])
                self._socket.recv()
            except zmq.ZMQError as e:
                self.stop()
                raise RuntimeError(f"the meshcat server (pid {self.pid}) stopped answering: {e}; "
                                   "call view.serve() for a new one") from None

    def stop(self):
        """End the server process now."""
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()


BOOT_JS = r"""(function(){
  var id = "__ID__", cmds = __CMDS__;
  // this display's pane: the first of that id not yet started (the same output may be rendered twice)
  var pane = Array.prototype.filter.call(document.querySelectorAll('[id="__PANE__"]'),
    function(p) { return p.getAttribute("data-kr5") !== "on"; })[0];
  if (!pane) { return; }
  if (!window.MeshCat) {
    // The viewer script may come with an output further down the page (a cell run earlier
    // than this one): wait for it, and say what to do if it never comes.
    (window.kr5pending = window.kr5pending || []).push(boot);
    pane.innerHTML = '<p style="font:14px sans-serif;padding:1em">Waiting for the 3D viewer script. ' +
      'If this stays, the output that carried it was cleared: run <code>kr5lib.viz.reset_page()</code> ' +
      'and show the view again, or save it with <code>view.save("view.html")</code>.</p>';
    return;
  }
  boot();
  function boot() {
  pane.innerHTML = "";
  pane.setAttribute("data-kr5", "on");
  var decode = function(s) { var b = atob(s), a = new Uint8Array(b.length);
    for (var i = 0; i < b.length; i++) { a[i] = b.charCodeAt(i); } return a; };
  var viewer = new MeshCat.Viewer(pane);
  // Only a view in sight draws: out of the window its render loop stops (no frame, no animation
  // step) and starts again when it comes back, where its animation left off. An animation set to
  // play (meshcat plays it when it arrives) waits until its pane is at least partly in sight and
  // then plays from its start: at page load, or when a live push brings it to a view out of sight.
  var inSight = !window.IntersectionObserver, looping = false, waiting = false;
  var frame = function() {
    if (!inSight) { looping = false; return; }
    requestAnimationFrame(frame);
    viewer.animator.update();
    if (viewer.needs_render) { viewer.render(); }
  };
  viewer.animate = function() { if (!looping && inSight) { looping = true; frame(); } };
  var setAnimation = viewer.set_animation.bind(viewer);
  viewer.set_animation = function(animations, options) {
    options = options || {};
    var play = options.play === undefined || !!options.play;
    waiting = play && !inSight;
    options.play = play && inSight;
    setAnimation(animations, options);
  };
  var sight = function(on) {
    if (on === inSight) { return; }
    inSight = on;
    if (!on) { return; }
    var a = viewer.animator;
    if (a.playing) { a.clock.getDelta(); }        // the time spent out of sight is not played
    if (waiting) { waiting = false; if (!a.playing) { a.reset(); a.play(); } }
    viewer.set_dirty(); viewer.animate();
  };
  if (window.IntersectionObserver) {
    new IntersectionObserver(function(es) { sight(es[es.length - 1].isIntersecting); }).observe(pane);
  }
  var resize = viewer.set_3d_pane_size.bind(viewer);
  viewer.set_3d_pane_size = function(w, h) {
    w = (w === undefined) ? pane.clientWidth : w; h = (h === undefined) ? pane.clientHeight : h;
    if (w > 0 && h > 0) { resize(w, h); if (place) { place(w); } if (fit) { fit(); } if (clear) { clear(); } }
  };
  // a camera for each pane width (a view of several robots): the widest not above this pane's
  var cameras = __CAMERAS__, placed = null;
  var place = function(w) {
    var f = null;
    cameras.forEach(function(c) { if (!f || c[0] <= w) { f = c; } });
    if (!f || f === placed) { return; }
    placed = f;
    viewer.set_property(split("/Cameras/default/rotated/<object>"), "position", [f[1][0], f[1][2], -f[1][1]]);
    viewer.controls.target.set(f[2][0], f[2][2], -f[2][1]); viewer.controls.update();
  };
  if (window.ResizeObserver) { new ResizeObserver(function(){ viewer.set_3d_pane_size(); }).observe(pane); }
  var split = function(p) { return p.split("/").filter(function(x) { return x.length > 0; }); };
  var copy = function(c) {      // a robot link as a copy of the shared, hidden mesh
    var src = viewer.scene_tree.find(split(c.src).concat(["<object>"])).object;
    var obj = src.clone();
    obj.material = src.material.clone();
    obj.material.color.setHex(c.color);
    obj.material.opacity = c.opacity;
    obj.material.transparent = c.opacity < 1;
    viewer.set_object(split(c.path), obj);
  };
  var labels = [];
  var label = function(c) {     // a text label: its own canvas, the same size on screen at any distance
    var node = viewer.scene_tree.find(split(c.path).concat(["<object>"]));
    var obj = node && node.object;
    if (!obj || !obj.material || !obj.material.map || !obj.center) { return; }
    var k = 2, pad = Math.round(c.px * 0.35), font = "600 " + c.px + "px sans-serif";
    var lines = c.text.split("\n"), line = Math.round(c.px * 1.3);
    var cv = document.createElement("canvas"), g = cv.getContext("2d");
    g.font = font;
    var w = Math.ceil(Math.max.apply(null, lines.map(function(s) { return g.measureText(s).width; }))) + 2 * pad;
    var h = lines.length * line + Math.round(c.px * 0.2);
    cv.width = w * k; cv.height = h * k;
    g = cv.getContext("2d"); g.scale(k, k);
    g.fillStyle = "rgba(255,255,255,0.8)"; g.fillRect(0, 0, w, h);
    g.font = font; g.fillStyle = c.color; g.textBaseline = "middle";
    lines.forEach(function(s, i) { g.fillText(s, pad, (i + 0.5) * line + Math.round(c.px * 0.1) + 1); });
    obj.material.map.image = cv; obj.material.map.needsUpdate = true;
    obj.material.sizeAttenuation = false; obj.material.needsUpdate = true;
    obj.center.set(c.cx, c.cy);
    labels.push({obj: obj, w: w, h: h, axes: c.axes, stack: c.stack || 0});
  };
  var clear = function() {      // a triad's label beside its origin, in the widest gap between its axes on screen
    var cam = viewer.camera, W = pane.clientWidth, H = pane.clientHeight;
    if (!cam || !W || !H) { return; }
    viewer.scene.updateMatrixWorld(true); cam.updateMatrixWorld(true);
    if (cam.matrixWorldInverse.copy) { cam.matrixWorldInverse.copy(cam.matrixWorld).invert(); }
    labels.forEach(function(l) {
      if (!l.axes || !l.obj.parent) { return; }
      var V = l.obj.position.constructor, m = l.obj.parent.matrixWorld;
      var o = new V(0, 0, 0).applyMatrix4(m).project(cam), ang = [];
      [[1, 0, 0], [0, 1, 0], [0, 0, 1]].forEach(function(a) {
        var p = new V(a[0] * l.axes, a[1] * l.axes, a[2] * l.axes).applyMatrix4(m).project(cam);
        var dx = (p.x - o.x) * W / 2, dy = (p.y - o.y) * H / 2;
        if (dx * dx + dy * dy > 9) { ang.push(Math.atan2(dy, dx)); }
      });
      ang.sort(function(a, b) { return a - b; });
      var best = -0.75 * Math.PI, gap = -1;
      for (var k = 0; k < ang.length; k++) {
        var a0 = ang[k], a1 = k + 1 < ang.length ? ang[k + 1] : ang[0] + 2 * Math.PI;
        if (a1 - a0 > gap) { gap = a1 - a0; best = (a0 + a1) / 2; }
      }
      var ux = Math.cos(best), uy = Math.sin(best);
      var r = Math.abs(ux) * l.w / 2 + Math.abs(uy) * l.h / 2 + 5;      // the box just clear of the origin
      l.obj.center.set(0.5 - ux * r / l.w, 0.5 - uy * r / l.h + l.stack * 1.6);
    });
  };
  var fit = function() {        // sprite scale for w x h pixels in this pane (sizeAttenuation off)
    var cam = viewer.camera, hpx = pane.clientHeight;
    if (!cam || !hpx) { return; }
    var t = 2 * Math.tan((cam.fov || 45) * Math.PI / 360) / hpx;
    labels.forEach(function(l) { l.obj.scale.set(l.w * t, l.h * t, 1); });
  };
  for (var i = 0; i < cmds.length; i++) {
    if (typeof cmds[i] === "string") { viewer.handle_command_bytearray(decode(cmds[i])); }
    else if (cmds[i].op === "clone") { copy(cmds[i]); }
    else if (cmds[i].op === "label") { label(cmds[i]); }
  }
  fit(); clear();
  viewer.set_dirty();
  viewer.controls.addEventListener("change", function() { clear(); });
  // Orbit about the point of interest (meshcat's z-up world is three.js's (x, z, -y)).
  var c = __TARGET__; viewer.controls.target.set(c[0], c[2], -c[1]); viewer.controls.update();
  if (viewer.gui.__folders["Scene"]) { viewer.gui.__folders["Scene"].close(); }
  var rec = viewer.animator && viewer.animator.folder && viewer.animator.folder.__folders["default"];
  if (rec && rec.__folders["Recording"]) { rec.__folders["Recording"].close(); }
  if (__CONTROLS__) { viewer.gui.open(); } else { viewer.gui.close(); }   // the panel folded unless asked for
  viewer.set_3d_pane_size();
  window.kr5viewers = window.kr5viewers || {};
  var known = window.kr5viewers[id] || {panes: []};
  known.panes.push({viewer: viewer, pane: pane});
  window.kr5viewers[id] = {viewer: viewer, decode: decode, panes: known.panes};   // viewer: the latest
  }
})();"""

# After the viewer script: start the views above it on the page that were waiting for it.
PENDING_JS = "(window.kr5pending || []).splice(0).forEach(function(boot) { boot(); });"

PUSH_JS = r"""(function(){ var v = (window.kr5viewers || {})["__ID__"]; if (!v) { return; }
  v.panes = v.panes.filter(function(p) { return p.pane.isConnected; });   // outputs gone from the page
  var cmds = __CMDS__;
  v.panes.forEach(function(p) {
    for (var i = 0; i < cmds.length; i++) { p.viewer.handle_command_bytearray(v.decode(cmds[i])); } });
  var text = __READOUT__;
  if (text !== null) { document.querySelectorAll('.kr5-readout[data-kr5-view="__ID__"]').forEach(
    function(r) { r.textContent = text; }); }
})();"""


def reset_page():
    """Put the viewer script into the page again with the next view shown (e.g. after the
    output that carried it was cleared)."""
    global _SCRIPT_SENT, _SCRIPT_CELL
    _SCRIPT_SENT, _SCRIPT_CELL = False, None


class Channel:
    """An ipywidgets Output that carries small scripts from the kernel to shown views."""

    def __init__(self, widgets):
        from IPython.display import display

        self.out = widgets.Output(layout=widgets.Layout(height="0px", overflow="hidden"))
        self.pending = {}
        self.displayed = False
        self._display = display

    def send(self, view_id, packed_list, readout=None):
        from IPython.display import HTML

        if not self.displayed:
            return
        cmds = "[" + ",".join('"' + base64.b64encode(p).decode("ascii") + '"' for p in packed_list) + "]"
        text = json.dumps(readout).replace("</", "<\\/")
        js = PUSH_JS.replace("__ID__", view_id).replace("__CMDS__", cmds).replace("__READOUT__", text)
        with self.out:
            self.out.clear_output(wait=True)
            self._display(HTML(f"<script>{js}</script>"))


_CHANNEL = None


def page_channel():
    """The kernel's channel to the page, or None outside a notebook kernel."""
    global _CHANNEL
    try:
        from IPython import get_ipython

        ip = get_ipython()
        if ip is None or not hasattr(ip, "kernel"):
            return None
        import ipywidgets as widgets
    except ImportError:
        return None
    if _CHANNEL is None:
        _CHANNEL = Channel(widgets)
    return _CHANNEL


def cell_of_request():
    """(cell id, ids of cells deleted since) of the cell being run, as JupyterLab and other
    front ends send them with each execute request; (None, []) when unknown."""
    try:
        from IPython import get_ipython

        ip = get_ipython()
        meta = ip.kernel.get_parent().get("metadata", {}) if ip is not None and hasattr(ip, "kernel") else {}
        return meta.get("cellId"), list(meta.get("deletedCells") or [])
    except Exception:          # an older kernel without get_parent: behave as if unknown
        return None, []


def execution_count():
    """The number of the cell being run (None outside IPython)."""
    try:
        from IPython import get_ipython

        ip = get_ipython()
        return None if ip is None else ip.execution_count
    except ImportError:
        return None


def in_kernel():
    try:
        from IPython import get_ipython

        ip = get_ipython()
        return ip is not None and hasattr(ip, "kernel")
    except ImportError:
        return False

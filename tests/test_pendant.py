"""The teach pendant of chapter 11, driven from Python: under nbval a widget's callbacks run only
for the initial value, so its buttons are clicked here."""

import numpy as np
import pytest

from kr5lib import kuka
from kr5lib.krl.program import PtpAxes
from kr5lib.pendant import Pendant, PendantPanel


def test_axis_jog_stays_within_the_limits():
    pen = Pendant(view=False)
    assert pen.jog_axis(0, 30.0) and pen.axes[0] == 30.0
    assert not pen.jog_axis(1, 200.0)
    assert "A2 would be 110.0 deg, outside its range -180 .. +65 deg" == pen.message
    assert pen.axes[1] == -90.0                                  # nothing moved


def test_cartesian_jog_keeps_the_branch_and_the_orientation():
    pen = Pendant(view=False)
    assert not pen.jog_pose(2, -100.0)                          # A5 = 0: S cannot be kept
    assert "S" in pen.message or "jump" in pen.message
    assert pen.jog_axis(4, 30.0)
    s0, pose0 = kuka.status_turn(pen.axes)[0], kuka.forward(pen.axes)
    assert pen.jog_pose(2, -100.0)
    assert np.allclose(kuka.forward(pen.axes), pose0 + [0, 0, -100, 0, 0, 0], atol=1e-6)
    assert kuka.status_turn(pen.axes)[0] == s0
    assert not pen.jog_pose(0, 5000.0) and "out of reach" in pen.message


def test_panel_buttons_teach_generate_and_replay(tmp_path):
    pytest.importorskip("ipywidgets")
    pen = Pendant(view=False)
    panel = PendantPanel(pen)
    assert pen.points == [] and "<ol></ol>" in panel.status.value           # empty until recorded
    panel.mode.value, panel.step.value = "axes", 10.0
    for _ in range(3):
        panel.plus[0].click()
    for _ in range(3):
        panel.plus[4].click()
    assert np.allclose(pen.axes, [30, -90, 90, 0, 30, 0])
    assert "A1 =     30.00" in panel.values[0].value
    panel.ptp_speed.value = 40.0
    panel.rec.click()
    panel.mode.value, panel.step.value = "XYZABC", 50.0
    panel.minus[2].click()                                       # Z -50 mm
    panel.kind.value, panel.lin_speed.value = "LIN", 0.3
    panel.rec.click()
    assert [(type(c).__name__, getattr(c, "vel_pct", None) or c.vel_m_s) for c in pen.points] == \
        [("PtpAxes", 40.0), ("Lin", 0.3)]
    assert "<ol><li>PTP" in panel.status.value and "at 0.3 m/s</li>" in panel.status.value
    assert "color:#1a7f37" in panel.status.value and "recorded P2: LIN at 0.3 m/s" in panel.status.value
    text = panel.generate()
    assert text == panel.krl_src and "DEFDAT PENDANT" in panel.krl_dat
    assert "DEF PENDANT" in text and text.count("PTP XP") == 1 and text.count("LIN XP") == 1
    assert pen.ok and pen.message.startswith(f"wrote PENDANT.src ({len(text.splitlines())} lines) and PENDANT.dat")
    assert "2 points" in pen.message
    log = panel.replay()
    assert np.allclose(log.axes[-1], kuka.HOME, atol=1e-6)
    assert np.allclose(pen.axes, log.axes[-1]) and "replayed PENDANT.src" in pen.message   # left where it ended
    for q in pen.taught:
        assert np.abs(log.axes - q).max(axis=1).min() < 0.5
    panel.undo.click()
    assert len(pen.points) == 1 and pen.message == "removed P2"
    panel.clear.click()
    assert pen.points == [] and pen.taught == [] and pen.message == "cleared 1 point"


@pytest.mark.parametrize("kind, speed, why", [
    ("PTP", 0.1, "P1 (PTP): speed 0.1 % is outside 1..100 %"),
    ("PTP", 500.0, "P1 (PTP): speed 500 % is outside 1..100 %"),
    ("LIN", 5.0, "P1 (LIN): CP speed 5 m/s is above the 2 m/s"),
    ("LIN", 0.0, "P1 (LIN): CP speed (m/s) must be positive, got 0"),
])
def test_a_bad_speed_is_refused_when_the_point_is_recorded_naming_the_point(kind, speed, why):
    pytest.importorskip("ipywidgets")
    pen = Pendant(view=False)
    panel = PendantPanel(pen)
    panel.leave_singularity()
    panel.kind.value = kind
    (panel.ptp_speed if kind == "PTP" else panel.lin_speed).value = speed
    assert panel.record() is False and pen.points == []
    assert pen.message.startswith("not recorded: " + why) and not pen.ok
    assert "color:#b00" in panel.status.value                      # a refusal is red


def test_home_is_the_wrist_singularity_and_the_panel_says_so_and_leaves_it():
    pytest.importorskip("ipywidgets")
    pen = Pendant(view=False)
    panel = PendantPanel(pen)
    assert pen.at_wrist_singularity() and "wrist singularity" in panel.status.value
    panel.mode.value = "XYZABC"
    assert panel.jog(2, -1) is False and "jump" in pen.message
    panel.away.click()
    assert pen.axes[4] == 30.0 and not pen.at_wrist_singularity()
    assert "wrist singularity" not in panel.status.value
    assert panel.jog(2, -1) is True                                  # Z - 10 mm now works


def test_with_a_tool_abc_jogs_turn_about_the_tcp():
    from kr5lib import cell

    pen = Pendant(view=False, tool=cell.TORCH_TOOL)
    pen.jog_axis(4, 60.0), pen.jog_axis(1, 20.0)
    tcp0, flange0 = kuka.forward(pen.axes, tool=cell.TORCH_TOOL), kuka.forward(pen.axes)
    for j in (3, 4, 5):
        assert pen.jog_pose(j, 5.0), pen.message
    tcp1 = kuka.forward(pen.axes, tool=cell.TORCH_TOOL)
    assert np.allclose(tcp1[:3], tcp0[:3], atol=1e-6)             # the wire tip stays where it was
    assert np.linalg.norm(kuka.forward(pen.axes)[:3] - flange0[:3]) > 10.0   # the flange swings round it
    assert pen.jog_pose(2, -10.0)
    assert np.allclose(kuka.forward(pen.axes, tool=cell.TORCH_TOOL)[:3], tcp1[:3] + [0, 0, -10], atol=1e-6)


def test_a_program_that_cannot_be_generated_says_why():
    pytest.importorskip("ipywidgets")
    pen = Pendant(view=False)
    panel = PendantPanel(pen)
    pen.points.append(PtpAxes((0, -90, 200, 0, 0, 0), 50.0))      # not through record(): A3 beyond its limit
    pen.taught.append(np.array([0, -90, 200, 0, 0, 0.0]))
    assert panel.generate() is None
    assert pen.message.startswith("cannot generate:") and not pen.ok
    assert panel.replay() is None


def test_generate_and_replay_leave_no_folder_behind(tmp_path, monkeypatch):
    pytest.importorskip("ipywidgets")
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    pen = Pendant(view=False)
    panel = PendantPanel(pen)
    pen.jog_axis(0, 20.0)
    assert pen.record("PTP", 50.0)
    assert panel.replay() is not None and panel.generate()
    assert list(tmp_path.iterdir()) == []            # written, replayed, and removed at once


def test_the_panel_widget_carries_the_page_channel(monkeypatch):
    """Each move reaches the shown 3D view only through the channel: the box that holds the
    buttons must hold it too, and a click must push the new transforms and the readout."""
    widgets = pytest.importorskip("ipywidgets")
    from kr5lib import viz

    sent = []

    class FakeChannel:
        out = widgets.Output()
        displayed = False

        def send(self, view_id, packed_list, readout=None):
            if self.displayed:
                sent.append((view_id, readout))

    fake = FakeChannel()
    monkeypatch.setattr(viz, "_page_channel", lambda: fake)
    pen = Pendant()
    panel = PendantPanel(pen)
    monkeypatch.setattr(pen.view, "show", lambda: pen.view._attach_page())   # as if shown in a page
    monkeypatch.setattr("IPython.display.display", lambda *a, **k: None)
    panel.show()
    box = panel.widget()
    assert fake.out in box.children and fake.displayed
    panel.plus[0].click()                                      # A1 + 10
    assert sent and sent[-1][0] == pen.view.id
    x, y = kuka.forward(pen.axes)[:2]
    assert sent[-1][1].startswith(f"X {x:6.1f}  Y {y:6.1f}")
    n = len(sent)
    panel.frames.value = True                                  # the DH frames on request
    assert len(sent) == n + 1
    import umsgpack
    shown = [umsgpack.unpackb(p) for k, p in pen.view._cmds.items() if k == ("p", "/kr5_dh", "visible")]
    assert shown and shown[0]["value"] is True

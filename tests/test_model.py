"""The URDF and its pinocchio model against the reference chain and kuka.forward."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from kr5lib import kuka, meshes, model
import reference_chain  # tests/reference_chain.py (pytest puts tests/ on sys.path)

import pinocchio as pin  # noqa: E402  (only model.py and the tests import it)

AXES = st.lists(st.floats(-1.0, 1.0), min_size=6, max_size=6).map(
    lambda u: model.LIMITS_DEG[:, 0] + (np.array(u) + 1) / 2 * np.ptp(model.LIMITS_DEG, axis=1))


def test_committed_urdf_is_the_generated_one():
    assert model.URDF_PATH.read_text(encoding="utf-8") == model.urdf_text(meshes.link_inertials())


def test_pinocchio_reads_six_revolute_joints_a1_to_a6_and_the_flange_frame():
    m, _ = model.load()
    assert m.nq == 6 and m.nv == 6
    assert [m.names[i] for i in range(1, 7)] == ["A1", "A2", "A3", "A4", "A5", "A6"]
    assert all(m.joints[i].shortname() == "JointModelRZ" for i in range(1, 7))
    assert m.existFrame("flange")


def test_urdf_limits_and_speeds_are_table_4_1_in_radians():
    m, _ = model.load()
    assert np.allclose(np.degrees(m.lowerPositionLimit), kuka.LIMITS[:, 0], atol=1e-12)
    assert np.allclose(np.degrees(m.upperPositionLimit), kuka.LIMITS[:, 1], atol=1e-12)
    assert np.allclose(np.degrees(m.velocityLimit), kuka.VMAX, atol=1e-9)


@pytest.mark.parametrize("axes, xyz", [
    ([0, -90, 90, 0, 0, 0], [915, 0, 1120]),
    ([0, -90, 90, 0, 90, 0], [800, 0, 1005]),
    ([0, 0, 0, 0, 0, 0], [1515, 0, 520]),
])
def test_check_values_of_the_reference(axes, xyz):
    for T in (model.forward_matrix(axes), model.flange_matrix(axes)):
        assert np.allclose(T[:3, 3], xyz, atol=1e-9)


def test_tool_points_down_with_a5_at_90():
    T = model.forward_matrix([0, -90, 90, 0, 90, 0])
    assert np.allclose(T[:3, 0], [0, 0, -1], atol=1e-12)      # KUKA's tool direction is flange x


@settings(max_examples=200, deadline=None)
@given(AXES)
def test_pinocchio_numpy_chain_reference_and_kuka_agree(axes):
    T_pin = model.forward_matrix(axes)
    T_ref = reference_chain.flange(axes)
    T_ref[:3, 3] *= 1000.0
    assert np.allclose(T_pin, T_ref, atol=1e-9)
    assert np.allclose(model.flange_matrix(axes), T_ref, atol=1e-9)
    assert np.allclose(kuka.forward_matrix(axes), T_ref, atol=1e-8)


def test_every_link_frame_agrees_with_pinocchio():
    m, d = model.load()
    rng = np.random.default_rng(4)
    Q = rng.uniform(model.LIMITS_DEG[:, 0], model.LIMITS_DEG[:, 1], (20, 6))
    T = model.link_frames(Q)
    for k, q in enumerate(Q):
        pin.framesForwardKinematics(m, d, np.radians(q))
        for i, link in enumerate(model.LINK_NAMES):
            assert np.allclose(d.oMf[m.getFrameId(link)].homogeneous, T[k, i], atol=1e-12), link


def test_batched_shapes():
    Q = np.zeros((3, 2, 6))
    assert model.link_frames(Q).shape == (3, 2, 8, 4, 4)
    assert model.forward_matrix(Q).shape == (3, 2, 4, 4)


def test_bad_axes_are_named():
    with pytest.raises(ValueError, match=r"6 values A1..A6 .* shape \(5,\)"):
        model.link_frames([0, 0, 0, 0, 0])
    with pytest.raises(ValueError, match="finite"):
        model.link_frames([0, 0, np.nan, 0, 0, 0])
    with pytest.raises(ValueError, match="no frame named 'tcp'"):
        model.forward_matrix(np.zeros(6), frame="tcp")


def test_visual_meshes_resolve_and_load():
    geom = pin.buildGeomFromUrdf(model.load()[0], str(model.URDF_PATH), pin.GeometryType.VISUAL,
                                 package_dirs=[str(model.MESH_DIR)])
    names = sorted(o.meshPath.split("/")[-1] for o in geom.geometryObjects)
    assert names == sorted(f"{link}.stl" for link in model.LINK_NAMES)

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

from eyehand.robot import model
from eyehand.robot.urdf_build import Solid, build_urdf, union_inertial


@pytest.mark.parametrize("rail", [False, True])
def test_shipped_urdf_is_the_generated_one(rail):
    assert model.urdf_path(rail).read_text() == build_urdf(rail=rail)


@pytest.mark.parametrize("rail", [False, True])
def test_every_link_has_a_full_inertial_and_primitive_geometry(rail):
    root = ET.parse(model.urdf_path(rail)).getroot()
    for link in root.findall("link"):
        if link.get("name") == "world":
            continue  # the fixed root of the rail variant: no body in either simulator
        inertial = link.find("inertial")
        assert inertial is not None, link.get("name")
        assert float(inertial.find("mass").get("value")) > 0
        moments = [float(inertial.find("inertia").get(k)) for k in ("ixx", "iyy", "izz")]
        assert min(moments) > 0
        # triangle inequality of principal moments: a physical body
        assert max(moments) <= sum(moments) - max(moments) + 1e-15
        for geom in link.iter("geometry"):
            assert geom[0].tag in ("box", "cylinder")


def test_pinocchio_reads_names_limits_and_mass():
    m = pin.buildModelFromUrdf(str(model.urdf_path()))
    assert [m.names[i] for i in range(1, 7)] == list(model.JOINT_NAMES) + ["gripper"]
    np.testing.assert_allclose(m.lowerPositionLimit[:5], model.JOINT_LIMITS[:, 0])
    np.testing.assert_allclose(m.upperPositionLimit[:5], model.JOINT_LIMITS[:, 1])
    np.testing.assert_allclose(m.upperPositionLimit[5], model.GRIPPER_LIMITS[1])
    # SO-101 reference: about 0.63 kg in all (plus the tool frame's 1 mg).
    assert sum(i.mass for i in m.inertias) == pytest.approx(0.632001, abs=1e-9)
    np.testing.assert_allclose(m.damping, model.DAMPING)
    np.testing.assert_allclose(m.friction, model.FRICTION)


def test_zero_pose_tool_height_is_the_sum_of_offsets():
    m = pin.buildModelFromUrdf(str(model.urdf_path()))
    d = m.createData()
    pin.framesForwardKinematics(m, d, np.zeros(m.nq))
    tool = d.oMf[m.getFrameId(model.TOOL_FRAME)]
    # 0.0624 + 0.0648 + 0.116 + 0.135 + 0.0637 + 0.0984 (SO-101 distances)
    np.testing.assert_allclose(tool.translation, [0, 0, 0.5403], atol=1e-12)
    np.testing.assert_allclose(tool.rotation, np.eye(3), atol=1e-12)


def test_union_inertial_of_two_halves_is_the_whole_box():
    whole = Solid("box", (0.2, 0.1, 0.05), (0, 0, 0), 2.0)
    halves = [Solid("box", (0.1, 0.1, 0.05), (x, 0, 0), 1.0) for x in (-0.05, 0.05)]
    mass, com, inertia = union_inertial(halves)
    assert mass == 2.0
    np.testing.assert_allclose(com, 0, atol=1e-15)
    np.testing.assert_allclose(inertia, whole.inertia_about_center(), atol=1e-15)


def test_check_joints_names_the_argument():
    with pytest.raises(ValueError, match="q must have shape"):
        model.check_joints([0, 0])
    assert model.within_limits(np.zeros(5))
    assert not model.within_limits(np.array([0, 0, 2.0, 0, 0]))

"""Generate the arm's URDF from plain parameters (primitive geometry, full inertials).

The shipped files ``data/arm5.urdf`` and ``data/arm5_rail.urdf`` are the output of
:func:`build_urdf` with the defaults of :mod:`eyehand.robot.model`; a test checks that they
are. Regenerate them with ``python -m eyehand.robot.urdf_build``.

Every link is a union of axis-aligned boxes and cylinders of uniform density. Its inertial
is the exact union (parallel-axis theorem), written in its principal frame (``rpy`` on the
``<inertial>`` origin), because PyBullet reads only ``ixx, iyy, izz`` and would silently drop
products of inertia.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation


@dataclass(frozen=True)
class Solid:
    """A box (``size`` = x, y, z extents) or a z-axis cylinder (``size`` = radius, length)."""

    kind: str
    size: tuple[float, ...]
    center: tuple[float, float, float]
    mass: float

    def inertia_about_center(self) -> np.ndarray:
        m = self.mass
        if self.kind == "box":
            x, y, z = self.size
            return np.diag([m * (y * y + z * z), m * (x * x + z * z), m * (x * x + y * y)]) / 12.0
        r, h = self.size
        i_side = m * (3 * r * r + h * h) / 12.0
        return np.diag([i_side, i_side, m * r * r / 2.0])

    def geometry_xml(self) -> str:
        if self.kind == "box":
            return '<box size="{:.6g} {:.6g} {:.6g}"/>'.format(*self.size)
        return '<cylinder radius="{:.6g}" length="{:.6g}"/>'.format(*self.size)


def union_inertial(solids: list[Solid]) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, centre of mass ``(3,)`` and inertia about the COM ``(3, 3)`` of a union."""
    mass = sum(s.mass for s in solids)
    com = sum(s.mass * np.asarray(s.center) for s in solids) / mass
    inertia = np.zeros((3, 3))
    for s in solids:
        d = np.asarray(s.center) - com
        inertia += s.inertia_about_center() + s.mass * (d @ d * np.eye(3) - np.outer(d, d))
    return mass, com, inertia


def _fmt(v) -> str:
    return " ".join(f"{x + 0.0:.9g}" for x in v)


def _inertial_xml(solids: list[Solid]) -> str:
    mass, com, inertia = union_inertial(solids)
    off_diagonal = inertia - np.diag(np.diag(inertia))
    if np.abs(off_diagonal).max() <= 1e-15:
        rpy, principal = np.zeros(3), np.diag(inertia)
    else:
        _, axes = np.linalg.eigh(inertia)
        if np.linalg.det(axes) < 0:
            axes[:, 0] = -axes[:, 0]
        rpy = np.round(Rotation.from_matrix(axes).as_euler("xyz"), 9)
        # Moments from the rounded angles, so both readers see one tensor.
        axes = Rotation.from_euler("xyz", rpy).as_matrix()
        principal = np.diag(axes.T @ inertia @ axes)
    com = np.where(np.abs(com) < 1e-15, 0.0, com)
    return (
        f'    <inertial>\n      <origin xyz="{_fmt(com)}" rpy="{_fmt(rpy)}"/>\n'
        f'      <mass value="{mass:.9g}"/>\n'
        f'      <inertia ixx="{principal[0]:.9g}" ixy="0" ixz="0" iyy="{principal[1]:.9g}" '
        f'iyz="0" izz="{principal[2]:.9g}"/>\n    </inertial>\n'
    )


def _link_xml(name: str, solids: list[Solid], rgba: str) -> str:
    out = [f'  <link name="{name}">\n', _inertial_xml(solids)]
    for s in solids:
        origin = f'<origin xyz="{_fmt(s.center)}" rpy="0 0 0"/>'
        geom = s.geometry_xml()
        out.append(
            f"    <visual>\n      {origin}\n      <geometry>{geom}</geometry>\n"
            f'      <material name="{name}_color"><color rgba="{rgba}"/></material>\n    </visual>\n'
            f"    <collision>\n      {origin}\n      <geometry>{geom}</geometry>\n    </collision>\n"
        )
    out.append("  </link>\n")
    return "".join(out)


def _joint_xml(name, kind, parent, child, xyz, axis=None, limits=None, dyn=None) -> str:
    out = [f'  <joint name="{name}" type="{kind}">\n',
           f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n',
           f'    <origin xyz="{_fmt(xyz)}" rpy="0 0 0"/>\n']
    if axis is not None:
        out.append(f'    <axis xyz="{_fmt(axis)}"/>\n')
    if limits is not None:
        lo, hi, effort, velocity = limits
        out.append(f'    <limit lower="{lo:.9g}" upper="{hi:.9g}" effort="{effort:.9g}" '
                   f'velocity="{velocity:.9g}"/>\n')
    if dyn is not None:
        out.append(f'    <dynamics damping="{dyn[0]:.9g}" friction="{dyn[1]:.9g}"/>\n')
    out.append("  </joint>\n")
    return "".join(out)


#: The tool link is a frame, but PyBullet gives a link without ``<inertial>`` 1 kg: give it
#: a negligible one instead (both simulators then carry the same 1 mg).
_FRAME_INERTIAL = (
    '    <inertial>\n      <origin xyz="0 0 0" rpy="0 0 0"/>\n      <mass value="1e-06"/>\n'
    '      <inertia ixx="1e-12" ixy="0" ixz="0" iyy="1e-12" iyz="0" izz="1e-12"/>\n'
    '    </inertial>\n'
)


def build_urdf(rail: bool = False, payload_kg: float = 0.0) -> str:
    """The arm's URDF text.

    ``rail=True`` adds a prismatic joint along y under the base; ``payload_kg > 0`` adds a
    link ``payload`` holding that point mass at the tool point (for simulators that cannot
    add one after loading).
    """
    from eyehand.robot import model as m

    d = m.JOINT_OFFSETS
    masses = m.LINK_MASSES
    g = m.GRIPPER_GEOMETRY
    jaw_len = g["jaw_length"]
    jaw_t = g["jaw_thickness"]
    links = {
        "base_link": [Solid("cylinder", (0.045, d[0]), (0, 0, d[0] / 2), masses["base_link"])],
        "shoulder_link": [Solid("box", (0.05, 0.06, d[1]), (0, 0, d[1] / 2), masses["shoulder_link"])],
        "upper_arm_link": [Solid("box", (0.03, 0.04, d[2]), (0, 0, d[2] / 2), masses["upper_arm_link"])],
        "lower_arm_link": [Solid("box", (0.028, 0.035, d[3]), (0, 0, d[3] / 2), masses["lower_arm_link"])],
        "wrist_link": [Solid("box", (0.03, 0.035, d[4]), (0, 0, d[4] / 2), masses["wrist_link"])],
        "gripper_link": [
            Solid("box", (0.05, 0.035, g["palm_length"]), (0, 0, g["palm_length"] / 2),
                  masses["gripper_link"] * 0.75),
            Solid("box", (jaw_t, g["jaw_width"], jaw_len),
                  (-g["half_gap"] - jaw_t / 2, 0, g["palm_length"] + jaw_len / 2),
                  masses["gripper_link"] * 0.25),
        ],
        "jaw_link": [Solid("box", (jaw_t, g["jaw_width"], jaw_len),
                           (jaw_t / 2, 0, jaw_len / 2), masses["jaw_link"])],
    }
    colors = {"base_link": "0.2 0.2 0.2 1", "jaw_link": "0.9 0.5 0.1 1",
              "gripper_link": "0.9 0.5 0.1 1"}
    name = "arm5_rail" if rail else "arm5"
    out = [f'<?xml version="1.0"?>\n<!-- Generated by eyehand.robot.urdf_build; do not edit. -->\n'
           f'<robot name="{name}">\n']
    if rail:
        out.append('  <link name="world"/>\n')
        out.append(_link_xml("rail_carriage", [Solid("box", (0.12, 0.12, 0.02), (0, 0, -0.01),
                                                      m.RAIL_CARRIAGE_MASS)], "0.4 0.4 0.4 1"))
    for link, solids in links.items():
        out.append(_link_xml(link, solids, colors.get(link, "0.95 0.95 0.9 1")))
    out.append(f'  <link name="tool">\n{_FRAME_INERTIAL}  </link>\n')
    if payload_kg > 0:
        out.append(
            f'  <link name="payload">\n    <inertial>\n      <origin xyz="0 0 0" rpy="0 0 0"/>\n'
            f'      <mass value="{payload_kg:.9g}"/>\n      <inertia ixx="1e-12" ixy="0" ixz="0" '
            f'iyy="1e-12" iyz="0" izz="1e-12"/>\n    </inertial>\n  </link>\n')
    if rail:
        lo, hi = m.RAIL_LIMITS
        out.append(_joint_xml(m.RAIL_JOINT_NAME, "prismatic", "world", "rail_carriage", (0, 0, 0),
                              (0, 1, 0), (lo, hi, m.RAIL_FORCE_LIMIT, m.RAIL_VELOCITY_LIMIT),
                              (m.RAIL_DAMPING, 0.0)))
        out.append(_joint_xml("rail_mount", "fixed", "rail_carriage", "base_link", (0, 0, 0)))
    chain = ["base_link", "shoulder_link", "upper_arm_link", "lower_arm_link", "wrist_link",
             "gripper_link"]
    axes = [(0, 0, 1), (0, 1, 0), (0, 1, 0), (0, 1, 0), (0, 0, 1)]
    for i, joint in enumerate(m.JOINT_NAMES):
        lo, hi = m.JOINT_LIMITS[i]
        out.append(_joint_xml(joint, "revolute", chain[i], chain[i + 1], (0, 0, d[i]), axes[i],
                              (lo, hi, m.TORQUE_LIMITS[i], m.VELOCITY_LIMITS[i]),
                              (m.DAMPING, m.FRICTION)))
    lo, hi = m.GRIPPER_LIMITS
    out.append(_joint_xml(m.GRIPPER_JOINT_NAME, "revolute", "gripper_link", "jaw_link",
                          (g["half_gap"], 0, g["palm_length"]), (0, 1, 0),
                          (lo, hi, m.GRIPPER_TORQUE_LIMIT, m.GRIPPER_VELOCITY_LIMIT),
                          (m.DAMPING, m.FRICTION)))
    out.append(_joint_xml("tool_joint", "fixed", "gripper_link", "tool", (0, 0, m.TOOL_OFFSET)))
    if payload_kg > 0:
        out.append(_joint_xml("payload_joint", "fixed", "tool", "payload", (0, 0, 0)))
    out.append("</robot>\n")
    return "".join(out)


def write_shipped(directory: Path | None = None) -> list[Path]:
    """Write ``arm5.urdf`` and ``arm5_rail.urdf`` into the package's data directory."""
    directory = directory or Path(__file__).parent / "data"
    paths = []
    for rail, fname in ((False, "arm5.urdf"), (True, "arm5_rail.urdf")):
        path = directory / fname
        path.write_text(build_urdf(rail=rail))
        paths.append(path)
    return paths


if __name__ == "__main__":
    write_shipped()

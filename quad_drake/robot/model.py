"""The robot's parameters, read from its model files (never typed in).

`Robot` is the one object every component asks about the quadruped: names, masses,
inertias, hip offsets, link lengths, joint and torque limits, the nominal stance. Everything
is derived from `models/<name>/<name>.urdf` (generated from example-robot-data) through
Pinocchio, so Go1 or Go2 needs no code change.

Leg order is FR, FL, RR, RL everywhere in this project; per-leg joint order is hip (roll
about x), thigh (pitch about y), calf (pitch about y). "Project order" for the 12 joints is
leg-major: FR_hip, FR_thigh, FR_calf, FL_hip, ...
"""

import dataclasses
import functools
import xml.etree.ElementTree as ET

import numpy as np

from quad_drake import MODELS_DIR

LEG_NAMES = ("FR", "FL", "RR", "RL")
"""The project's leg order (Drake's URDF order for the A1)."""

JOINT_KINDS = ("hip", "thigh", "calf")

KNEE_JOINTS = [3 * leg + JOINT_KINDS.index("calf") for leg in range(len(LEG_NAMES))]
"""Each leg's knee (calf joint) in the project's 12-joint order."""

SUPPORTED_ROBOTS = ("a1", "go1", "go2")


@dataclasses.dataclass
class RobotConfig:
    """Which robot to simulate and control.

    name: one of a1, go1, go2 (models/<name>/<name>.urdf).
    """

    name: str = "a1"

    def validate(self):
        if self.name not in SUPPORTED_ROBOTS:
            raise ValueError(
                f"robot.name: unknown robot '{self.name}' (choose one of "
                f"{', '.join(SUPPORTED_ROBOTS)})"
            )


@functools.lru_cache
def urdf_link_names(robot_name: str) -> tuple[str, ...]:
    """The link (body) names of models/<robot_name>/<robot_name>.urdf."""
    root = ET.parse(MODELS_DIR / robot_name / f"{robot_name}.urdf").getroot()
    return tuple(link.get("name") for link in root.findall("link"))


@dataclasses.dataclass(frozen=True)
class LegGeometry:
    """One leg's kinematic constants, in the base frame B (all from the URDF).

    p_BH: hip (roll) joint origin in B.
    thigh_offset_y: signed lateral offset from hip joint to thigh joint (along the hip's y).
    thigh_length: distance thigh joint -> calf joint (along -z of the thigh).
    calf_length: distance calf joint -> foot centre (along -z of the calf).
    """

    p_BH: np.ndarray
    thigh_offset_y: float
    thigh_length: float
    calf_length: float


class Robot:
    """A quadruped's parameters derived from its model (see module docstring)."""

    def __init__(self, config: RobotConfig):
        import pinocchio

        self.name = config.name
        self.urdf_path = MODELS_DIR / self.name / f"{self.name}.urdf"
        self.srdf_path = MODELS_DIR / self.name / f"{self.name}.srdf"
        self.package_xml_path = MODELS_DIR / "package.xml"
        self.leg_names = LEG_NAMES
        self.joint_names = tuple(f"{leg}_{kind}_joint" for leg in LEG_NAMES for kind in JOINT_KINDS)
        self.foot_frame_names = tuple(f"{leg}_foot" for leg in LEG_NAMES)
        self._urdf = ET.parse(self.urdf_path).getroot()
        joints = {joint.get("name"): joint for joint in self._urdf.findall("joint")}
        # The trunk is the body the hips are attached to (trunk for A1/Go1, base for Go2);
        # the floating base is the URDF root (massless `base` welded to it for A1/Go1).
        self.trunk_body_name = joints[self.joint_names[0]].find("parent").get("link")
        children = {joint.find("child").get("link") for joint in joints.values()}
        roots = [
            link.get("name")
            for link in self._urdf.findall("link")
            if link.get("name") not in children
        ]
        (self.floating_body_name,) = roots

        model = pinocchio.buildModelFromUrdf(str(self.urdf_path), pinocchio.JointModelFreeFlyer())
        self.pinocchio_model = model
        self.mass = float(pinocchio.computeTotalMass(model))
        self.legs = tuple(self._leg_geometry(leg, joints) for leg in LEG_NAMES)

        v_indices, q_indices = self.pinocchio_v_joints, self.pinocchio_q_joints
        self.torque_limits = np.array(model.effortLimit)[v_indices]
        self.velocity_limits = np.array(model.velocityLimit)[v_indices]
        self.joint_lower_limits = np.array(model.lowerPositionLimit)[q_indices]
        self.joint_upper_limits = np.array(model.upperPositionLimit)[q_indices]
        foot_link = next(
            link
            for link in self._urdf.findall("link")
            if link.get("name") == self.foot_frame_names[0]
        )
        self.foot_radius = float(foot_link.find("collision/geometry/sphere").get("radius"))
        self.nominal_joint_positions = self._standing_posture_from_srdf()
        self.nominal_base_height = self._base_height_on_flat(self.nominal_joint_positions)

    # ----- derived quantities -------------------------------------------------------------

    @functools.cached_property
    def trunk_inertia_B(self) -> np.ndarray:
        """Rotational inertia of the trunk link alone about its COM, in B (3x3)."""
        model = self.pinocchio_model
        frame = model.frames[model.getFrameId(self.trunk_body_name)]
        return np.array(model.inertias[frame.parentJoint].inertia)

    @functools.cached_property
    def composite_inertia_B(self) -> np.ndarray:
        """Whole-robot rotational inertia about its COM at the nominal stance, in B (3x3).

        The single-rigid-body model of the MPC lumps the legs into the body; this is the
        inertia that lumped body has (centroidal composite rigid-body inertia).
        """
        import pinocchio

        model = self.pinocchio_model
        data = model.createData()
        pinocchio.ccrba(
            model, data, self.pinocchio_q(self.nominal_joint_positions), np.zeros(model.nv)
        )
        return np.array(data.Ig.inertia)

    @functools.cached_property
    def p_BCom_nominal(self) -> np.ndarray:
        """Whole-robot centre of mass in B at the nominal stance."""
        import pinocchio

        model = self.pinocchio_model
        data = model.createData()
        return np.array(
            pinocchio.centerOfMass(model, data, self.pinocchio_q(self.nominal_joint_positions))
        )

    @functools.cached_property
    def leg_geometry(self) -> tuple:
        """(p_BH 4x3, thigh_offset_y 4, thigh_length 4, calf_length 4) [m], legs FR, FL, RR,
        RL: the arrays of robot.leg_kinematics."""
        legs = self.legs
        return (
            np.array([leg.p_BH for leg in legs]),
            np.array([leg.thigh_offset_y for leg in legs]),
            np.array([leg.thigh_length for leg in legs]),
            np.array([leg.calf_length for leg in legs]),
        )

    @functools.cached_property
    def pinocchio_q_joints(self) -> np.ndarray:
        """Indices into Pinocchio's q of the 12 joints, in project order."""
        model = self.pinocchio_model
        return np.array([model.joints[model.getJointId(name)].idx_q for name in self.joint_names])

    @functools.cached_property
    def pinocchio_v_joints(self) -> np.ndarray:
        """Indices into Pinocchio's v of the 12 joints, in project order."""
        model = self.pinocchio_model
        return np.array([model.joints[model.getJointId(name)].idx_v for name in self.joint_names])

    @property
    def p_BH(self) -> np.ndarray:
        """Hip joint origins in B, one row per leg (FR, FL, RR, RL), 4x3."""
        return np.array([leg.p_BH for leg in self.legs])

    @property
    def p_BS(self) -> np.ndarray:
        """Shoulders in B: the hip joint origins moved by each leg's lateral thigh offset,
        where the leg's sagittal plane starts (the Raibert hips), 4x3 (FR, FL, RR, RL)."""
        shoulders = self.p_BH
        shoulders[:, 1] += [leg.thigh_offset_y for leg in self.legs]
        return shoulders

    @property
    def nominal_p_BF(self) -> np.ndarray:
        """Foot centres in B at the nominal stance, 4x3 (FR, FL, RR, RL)."""
        from quad_drake.robot.leg_kinematics import foot_positions_in_base

        return foot_positions_in_base(self, self.nominal_joint_positions)

    @property
    def max_leg_reach(self) -> float:
        """Largest hip-to-foot distance in the leg's sagittal plane (straight knee)."""
        return self.legs[0].thigh_length + self.legs[0].calf_length

    def pinocchio_q(self, joint_positions, p_WB=(0.0, 0.0, 0.0), quaternion_xyzw=(0, 0, 0, 1)):
        """A Pinocchio configuration from project-order joint angles and a base pose."""
        q = np.zeros(self.pinocchio_model.nq)
        q[0:3] = p_WB
        q[3:7] = quaternion_xyzw
        q[self.pinocchio_q_joints] = joint_positions
        return q

    # ----- parsing helpers ----------------------------------------------------------------

    def _leg_geometry(self, leg: str, joints: dict) -> LegGeometry:
        def origin(joint_name):
            element = joints[joint_name].find("origin")
            xyz = element.get("xyz", "0 0 0") if element is not None else "0 0 0"
            rpy = element.get("rpy", "0 0 0") if element is not None else "0 0 0"
            if any(abs(float(value)) > 1e-12 for value in rpy.split()):
                raise ValueError(
                    f"{self.name}: joint {joint_name} has a rotated origin; "
                    "the analytic leg kinematics assume aligned frames"
                )
            return np.array([float(value) for value in xyz.split()])

        def axis(joint_name):
            return np.array([float(v) for v in joints[joint_name].find("axis").get("xyz").split()])

        hip, thigh, calf = (f"{leg}_{kind}_joint" for kind in JOINT_KINDS)
        foot_joint = next(
            name
            for name, joint in joints.items()
            if joint.find("child").get("link") == f"{leg}_foot"
        )
        p_hip_thigh, p_thigh_calf, p_calf_foot = origin(thigh), origin(calf), origin(foot_joint)
        expected = ((hip, [1, 0, 0]), (thigh, [0, 1, 0]), (calf, [0, 1, 0]))
        for joint_name, expected_axis in expected:
            if not np.allclose(axis(joint_name), expected_axis):
                raise ValueError(f"{self.name}: joint {joint_name} axis is not {expected_axis}")
        for offset, what in (
            (p_hip_thigh[[0, 2]], "hip->thigh x/z"),
            (p_thigh_calf[:2], "thigh->calf x/y"),
            (p_calf_foot[:2], "calf->foot x/y"),
        ):
            if np.any(np.abs(offset) > 1e-9):
                raise ValueError(
                    f"{self.name}: leg {leg} has a {what} offset the analytic "
                    "leg kinematics do not model"
                )
        return LegGeometry(
            p_BH=origin(hip),
            thigh_offset_y=float(p_hip_thigh[1]),
            thigh_length=float(-p_thigh_calf[2]),
            calf_length=float(-p_calf_foot[2]),
        )

    def _standing_posture_from_srdf(self) -> np.ndarray:
        root = ET.parse(self.srdf_path).getroot()
        state = next(
            element for element in root.findall("group_state") if element.get("name") == "standing"
        )
        values = {
            joint.get("name"): float(joint.get("value").split()[0])
            for joint in state.findall("joint")
            if joint.get("name") != "root_joint"
        }
        return np.array([values[name] for name in self.joint_names])

    def _base_height_on_flat(self, joint_positions) -> float:
        from quad_drake.robot.leg_kinematics import foot_positions_in_base

        p_BF = foot_positions_in_base(self, joint_positions)
        return float(-p_BF[:, 2].mean() + self.foot_radius)

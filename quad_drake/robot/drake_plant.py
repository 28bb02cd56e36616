"""Adds a quadruped to a Drake MultibodyPlant from the project's model files."""

import dataclasses

import numpy as np
from pydrake.geometry import (
    CollisionFilterDeclaration,
    GeometrySet,
    ProximityProperties,
    RoleAssign,
)
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import CoulombFriction
from pydrake.multibody.tree import PdControllerGains


@dataclasses.dataclass
class MotorConfig:
    """The joint-level servo of each motor (Unitree drivers run joint PD on board).

    kp [N m / rad], kd [N m s / rad]: the drivers' PD gains, simulated implicitly by the plant
    (SAP) so stiff gains stay stable at 1 ms. The controller sends q_des, v_des and a
    feed-forward torque, as to the real robot's low-level interface. Torque is clamped to
    each joint's URDF effort limit by the plant.
    """

    kp: float = 60.0
    kd: float = 2.0

    def __post_init__(self):
        if self.kp < 0 or self.kd < 0:
            raise ValueError("actuators: kp and kd must be >= 0")


def add_robot_to_plant(plant, scene_graph, robot, *, friction: float, motors: MotorConfig):
    """Parses robot's URDF into plant (before Finalize) and returns its model instance.

    Every robot collision geometry gets Coulomb friction `friction` (Drake combines two
    equal coefficients into the same value, so the terrain's friction is what acts), and
    collisions between the robot's own links are filtered out.
    """
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(robot.package_xml_path))
    (instance,) = parser.AddModels(str(robot.urdf_path))
    for joint_name in robot.joint_names:
        # (GetJointActuatorIndices is empty until Finalize; the actuators are named by
        # models/generate.py.)
        actuator = plant.GetJointActuatorByName(f"{joint_name}_motor", instance)
        actuator.set_controller_gains(PdControllerGains(p=motors.kp, d=motors.kd))

    bodies = [plant.get_body(index) for index in plant.GetBodyIndices(instance)]
    geometry_ids = [gid for body in bodies for gid in plant.GetCollisionGeometriesForBody(body)]
    inspector = scene_graph.model_inspector()
    for geometry_id in geometry_ids:
        properties = ProximityProperties(inspector.GetProximityProperties(geometry_id))
        coulomb = CoulombFriction(friction, friction)
        if properties.HasProperty("material", "coulomb_friction"):
            properties.UpdateProperty("material", "coulomb_friction", coulomb)
        else:
            properties.AddProperty("material", "coulomb_friction", coulomb)
        scene_graph.AssignRole(plant.get_source_id(), geometry_id, properties,
                               RoleAssign.kReplace)
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeWithin(GeometrySet(geometry_ids)))
    return instance

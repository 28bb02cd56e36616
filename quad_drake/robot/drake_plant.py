"""Adds a quadruped to a Drake MultibodyPlant from the project's model files."""

from pydrake.geometry import (
    CollisionFilterDeclaration,
    GeometrySet,
    ProximityProperties,
    RoleAssign,
)
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import CoulombFriction


def add_robot_to_plant(plant, scene_graph, robot, *, friction: float):
    """Parses robot's URDF into plant (before Finalize) and returns its model instance.

    Every robot collision geometry gets Coulomb friction `friction` (Drake combines two
    equal coefficients into the same value, so the terrain's friction is what acts), and
    collisions between the robot's own links are filtered out.
    """
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(robot.package_xml_path))
    (instance,) = parser.AddModels(str(robot.urdf_path))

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
        scene_graph.AssignRole(plant.get_source_id(), geometry_id, properties, RoleAssign.kReplace)
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeWithin(GeometrySet(geometry_ids))
    )
    return instance

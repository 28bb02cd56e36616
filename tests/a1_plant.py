"""Shared test fixtures: the A1 in a continuous Drake plant (the controllers' reference for
feet, Jacobians and dynamics), and random estimated base states."""

import dataclasses

import numpy as np
from pydrake.math import RollPitchYaw
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.framework import DiagramBuilder

from quad_drake.robot.drake_plant import add_robot_to_plant
from quad_drake.robot.index_maps import IndexMaps
from quad_drake.robot.model import Robot, RobotConfig


@dataclasses.dataclass
class A1Plant:
    """robot, plant (continuous, finalized), instance, maps (IndexMaps), plant_context,
    feet (the four foot frames, legs FR, FL, RR, RL)."""

    robot: Robot
    plant: object
    instance: object
    maps: IndexMaps
    plant_context: object
    feet: list


def a1_plant() -> A1Plant:
    robot = Robot(RobotConfig("a1"))
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.0), DiagramBuilder())
    instance = add_robot_to_plant(plant, scene_graph, robot, friction=0.8)
    plant.Finalize()
    return A1Plant(
        robot=robot,
        plant=plant,
        instance=instance,
        maps=IndexMaps(robot=robot, plant=plant, model_instance=instance),
        plant_context=plant.CreateDefaultContext(),
        feet=[plant.GetFrameByName(name, instance) for name in robot.foot_frame_names],
    )


def random_base_state(rng, robot: Robot) -> np.ndarray:
    """[quaternion wxyz, p_WB, w_WB in W, v_WB in W] (13): attitude within 0.3 rad, x, y
    within 0.5 m, height within 3 cm of nominal, random rates."""
    return np.concatenate(
        [
            RollPitchYaw(rng.uniform(-0.3, 0.3, size=3)).ToQuaternion().wxyz(),
            [
                rng.uniform(-0.5, 0.5),
                rng.uniform(-0.5, 0.5),
                robot.nominal_base_height + rng.uniform(-0.03, 0.03),
            ],
            rng.normal(scale=0.5, size=3),
            rng.normal(scale=0.3, size=3),
        ]
    )

"""Robot models: one URDF per robot, loaded into Drake and Pinocchio, with name-based maps."""

from quad_drake.robot.model import LEG_NAMES, Robot, RobotConfig

__all__ = ["LEG_NAMES", "Robot", "RobotConfig"]

"""The controller Diagram: sensor signals in, motor command out (DESIGN.md section 1).

It sees only what the real robot provides (joint encoders now; IMU, foot pressure, camera
and the operator's command as F2-F5 add them), never the plant's context, so the same
Diagram could be driven by hardware. The pipeline reads top to bottom in
`make_controller_diagram`.
"""

from pydrake.systems.framework import DiagramBuilder

from quad_drake.control.stand_controller import StandController


def make_controller_diagram(*, robot, config):
    """Builds the controller for `config` (a scenario's ControllerConfig).

    Input ports: joint_positions, joint_velocities (12, project order).
    Output port: motor_command ([q_des, v_des, tau_ff], 36, project order).
    """
    builder = DiagramBuilder()
    stand = builder.AddSystem(StandController(robot=robot, params=config.stand))
    builder.ExportInput(stand.joint_positions_input, "joint_positions")
    builder.ExportInput(stand.joint_velocities_input, "joint_velocities")
    builder.ExportOutput(stand.motor_command_output, "motor_command")
    diagram = builder.Build()
    diagram.set_name("controller")
    return diagram

"""The browser as the operator's joystick (the paper's teleoperation, section 3.1).

Reads Meshcat's gamepad when one is connected (left stick: vx, vy; right stick x: yaw rate)
and otherwise keyboard keys bound to Meshcat buttons: W/S forward/back, A/D left/right,
Q/E turn left/right (each press steps the command by a tenth of its maximum), space stops.
"""

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from quad_drake.common.timing import timed

# (button label, key code, command index, direction)
KEYS = (
    ("Forward (W)", "KeyW", 0, +1),
    ("Back (S)", "KeyS", 0, -1),
    ("Left (A)", "KeyA", 1, +1),
    ("Right (D)", "KeyD", 1, -1),
    ("Turn left (Q)", "KeyQ", 2, +1),
    ("Turn right (E)", "KeyE", 2, -1),
)
STOP = ("Stop (space)", "Space")
STEPS_PER_MAXIMUM = 10
DEADZONE = 0.1


class TeleopCommandSource(LeafSystem):
    """Operator command from the Meshcat page.

    .. pydrake_system::

        name: command_source
        output_ports:
        - command

    command: [vx, vy, wz] in the yaw frame, polled at `period`.
    """

    def __init__(self, *, meshcat, teleop, period: float = 0.05):
        super().__init__()
        self.set_name("command_source")
        self._meshcat = meshcat
        self._maximum = np.array([teleop.max_vx, teleop.max_vy, teleop.max_wz])
        for label, key, _, _ in KEYS:
            meshcat.AddButton(label, key)
        meshcat.AddButton(*STOP)
        # State: the command (3) and the click counts already consumed (7).
        self._state = self.DeclareDiscreteState(3 + len(KEYS) + 1)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, timed("command_source")(self._poll))
        self.command_output = self.DeclareVectorOutputPort(
            "command",
            3,
            self._calc_command,
            prerequisites_of_calc={self.discrete_state_ticket(self._state)},
        )

    def _poll(self, context, state):
        values = context.get_discrete_state(self._state).get_value().copy()
        command, seen = values[0:3], values[3:]
        gamepad = self._meshcat.GetGamepad()
        if gamepad.index is not None and len(gamepad.axes) >= 4:
            axes = np.array(gamepad.axes, dtype=float)
            axes[np.abs(axes) < DEADZONE] = 0.0
            command = -np.array([axes[1], axes[0], axes[2]]) * self._maximum
        clicks = [self._meshcat.GetButtonClicks(label) for label, *_ in KEYS]
        clicks.append(self._meshcat.GetButtonClicks(STOP[0]))
        for index, (_, _, axis, direction) in enumerate(KEYS):
            presses = clicks[index] - seen[index]
            command[axis] += direction * presses * self._maximum[axis] / STEPS_PER_MAXIMUM
        if clicks[-1] > seen[-1]:
            command[:] = 0.0
        command = np.clip(command, -self._maximum, self._maximum)
        state.get_mutable_vector(self._state).SetFromVector(
            np.concatenate([command, np.asarray(clicks, dtype=float)])
        )

    def _calc_command(self, context, output: BasicVector):
        output.SetFromVector(context.get_discrete_state(self._state).get_value()[0:3])

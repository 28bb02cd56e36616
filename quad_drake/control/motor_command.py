"""The low-level motor command the controller sends, as to the A1's SDK (LowCmd).

A 60-vector in project order: [q_des (12), v_des (12), kp (12), kd (12), tau_ff (12)]. The
motor drivers (control/motor_drivers.py) apply, at the plant rate,
tau = kp (q_des - q) + kd (v_des - v) + tau_ff, clamped to the joint's effort limit. Gains
travel with every command, so a controller can make a leg stiff in swing and compliant in
stance, as on the real robot.
"""

import numpy as np

MOTOR_COMMAND_SIZE = 60


def pack(q_desired, v_desired, kp, kd, tau_feedforward) -> np.ndarray:
    return np.concatenate(
        [
            q_desired,
            v_desired,
            np.broadcast_to(kp, (12,)),
            np.broadcast_to(kd, (12,)),
            tau_feedforward,
        ]
    )


def unpack(command):
    """(q_des, v_des, kp, kd, tau_ff), each 12."""
    command = np.asarray(command)
    return tuple(command[12 * k : 12 * (k + 1)] for k in range(5))

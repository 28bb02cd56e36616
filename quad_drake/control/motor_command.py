"""The low-level motor command the controller sends, as to the real robot's SDK.

A 36-vector in project order: [q_des (12), v_des (12), tau_feedforward (12)]. The motor
drivers (simulated by the plant's PD-controlled actuators) apply
tau = kp (q_des - q) + kd (v_des - v) + tau_feedforward, clamped to the effort limit.
"""

import numpy as np

MOTOR_COMMAND_SIZE = 36


def pack(q_desired, v_desired, tau_feedforward) -> np.ndarray:
    return np.concatenate([q_desired, v_desired, tau_feedforward])


def unpack(command):
    command = np.asarray(command)
    return command[0:12], command[12:24], command[24:36]

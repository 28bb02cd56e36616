"""The column names of every logged signal (the .npz logs' `<name>_columns`, the MCAP
log's fields), so a log reads without the docstrings: `pandas.DataFrame(logs["state"],
columns=logs["state_columns"])`.

Names follow the ports' docstrings: legs FR, FL, RR, RL; joints `<leg>_<hip|thigh|calf>`;
world-frame vectors `_x`, `_y`, `_z`; the MPC's state [roll, pitch, yaw, com, w, v].
"""

from quad_drake.control.safe_stand import STATUS_NAMES
from quad_drake.robot.model import JOINT_KINDS, LEG_NAMES
from quad_drake.terrain.stair_model import FLIGHT_RISERS

MPC_STATE_NAMES = (
    "roll",
    "pitch",
    "yaw",
    "com_x",
    "com_y",
    "com_z",
    "w_x",
    "w_y",
    "w_z",
    "v_x",
    "v_y",
    "v_z",
)
"""The MPC's 12 states (control/mpc_model.py): attitude [rad], p_WC [m], w_WB [rad/s], v_WC
[m/s], world frame."""

JOINTS = tuple(f"{leg}_{kind}" for leg in LEG_NAMES for kind in JOINT_KINDS)
"""The 12 joints in project order."""


def _per_leg(suffixes) -> list[str]:
    return [f"{leg}_{suffix}" for leg in LEG_NAMES for suffix in suffixes]


def _steps(names, steps: int) -> list[str]:
    return [f"k{k}_{name}" for k in range(1, steps + 1) for name in names]


def signal_columns(*, plant, horizon_steps: int, actuator_joints) -> dict[str, list[str]]:
    """{log name: column names} of every signal the Diagram can log. actuator_joints: the
    project-order joint names in the plant's actuator order."""
    xyz = ("x", "y", "z")
    return {
        "state": list(plant.GetStateNames(add_model_instance_prefix=False)),
        "command": ["vx", "vy", "wz"],
        "foot_forces": _per_leg(["normal_force"]),
        "actuation": [f"{joint}_torque" for joint in actuator_joints],
        "reference_trajectory": _steps(MPC_STATE_NAMES, horizon_steps),
        "estimated_base_state": ["qw", "qx", "qy", "qz", "x", "y", "z"]
        + [f"w_{a}" for a in xyz]
        + [f"v_{a}" for a in xyz],
        "mpc_statistics": ["solves", "failures"],
        "planned_contact": _per_leg(["stance"]),
        "swing_progress": _per_leg(["swing_progress"]),
        "detected_contact": _per_leg(["contact"]),
        "footholds": _per_leg(xyz),
        "mpc_foot_forces": _per_leg(["fx", "fy", "fz"]),
        "predicted_trajectory": _steps(MPC_STATE_NAMES, horizon_steps),
        "foot_references": [
            f"{kind}_{leg}_{axis}"
            for kind in ("p_ref", "v_ref", "a_ref")
            for leg in LEG_NAMES
            for axis in xyz
        ],
        "safety_status": list(STATUS_NAMES),
        "wbic_statistics": ["ticks", "fallbacks", "saturated_ticks"],
        "mass_scale": ["mass_scale"],
        "flight": ["direction_x", "direction_y", "risers_found", "frontier", "rise", "tread"]
        + ["ground"]
        + [f"riser{k}_station" for k in range(FLIGHT_RISERS)]
        + [f"riser{k}_level" for k in range(FLIGHT_RISERS)],
    }

"""Detects a fall from the plant's (ground-truth) state.

A fall is: trunk, hip or thigh touching the terrain; |roll| or |pitch| > 60 deg; or the
base lower than 0.12 m above the terrain beneath it (60 deg and 0.12 m: FallCriteria's
defaults, the scenario's `fall` key). The first fall is latched with its time and reason;
the simulation runner stops there when the scenario asks it to.

Leaving the terrain is its own outcome, not a fall: a base within EDGE_MARGIN of the
ground slab's edge (GROUND_HALF_EXTENT) is latched as left_terrain, and the runner stops.
"""

import dataclasses
import math

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.value import Value
from pydrake.math import RollPitchYaw
from pydrake.multibody.plant import ContactResults
from pydrake.systems.framework import LeafSystem

from quad_drake.common.timing import timed
from quad_drake.robot.model import LEG_NAMES
from quad_drake.terrain.terrains import GROUND_HALF_EXTENT

TOUCHED = " touched the terrain"

EDGE_MARGIN = 0.5
"""[m] A base this close to the ground slab's edge has left the terrain."""


@dataclasses.dataclass
class FallCriteria:
    """max_tilt_deg: |roll| or |pitch| beyond this is a fall. min_base_height [m]: base
    origin height above the terrain beneath it. period [s]: how often it checks."""

    max_tilt_deg: float = 60.0
    min_base_height: float = 0.12
    period: float = 0.005


@dataclasses.dataclass
class FallRecord:
    """The first fall, or the robot leaving the terrain (left_terrain, not a fall), with
    its time [s] and reason."""

    fell: bool = False
    time: float = math.nan
    reason: str = ""
    left_terrain: bool = False


class FallMonitor(LeafSystem):
    """Latches the first fall (see module docstring).

    .. pydrake_system::

        name: fall_monitor
        input_ports:
        - plant_state
        - contact_results
        output_ports:
        - fall_record

    fall_record is a FallRecord (abstract): fell, time, reason, left_terrain.
    """

    def __init__(self, *, plant, model_instance, index_maps, terrain, criteria: FallCriteria):
        super().__init__()
        self.set_name("fall_monitor")
        self._index_maps = index_maps
        self._terrain = terrain
        self._criteria = criteria
        robot_bodies = [plant.get_body(index) for index in plant.GetBodyIndices(model_instance)]
        # Feet and calves may touch the terrain (a calf on a stair nose is a stumble);
        # anything else (trunk, hips, thighs, rotors, shoulders) is a fall.
        self._forbidden = {
            body.index(): body.name()
            for body in robot_bodies
            if not (body.name().endswith("_foot") or body.name().endswith("_calf"))
        }
        self._world = plant.world_body().index()
        self.plant_state_input = self.DeclareVectorInputPort(
            "plant_state", index_maps.nq + index_maps.nv
        )
        self.contact_results_input = self.DeclareAbstractInputPort(
            "contact_results", Value(ContactResults())
        )
        self._record = self.DeclareAbstractState(Value(FallRecord()))
        self.DeclarePeriodicUnrestrictedUpdateEvent(
            criteria.period, 0.0, timed("fall_monitor")(self._calc_check)
        )
        self.fall_record_output = self.DeclareStateOutputPort("fall_record", self._record)

    def _calc_check(self, context, state):
        record = context.get_abstract_state(self._record).get_value()
        if record.fell or record.left_terrain:
            return
        x = self.plant_state_input.Eval(context)
        quaternion_wxyz, p_WB = self._index_maps.base_pose(x[: self._index_maps.nq])
        if max(abs(p_WB[0]), abs(p_WB[1])) > GROUND_HALF_EXTENT - EDGE_MARGIN:
            state.get_mutable_abstract_state(self._record).set_value(
                FallRecord(
                    time=context.get_time(),
                    reason=f"left the terrain at x = {p_WB[0]:.1f} m, y = {p_WB[1]:.1f} m",
                    left_terrain=True,
                )
            )
            return
        reason = self._fall_reason(context, quaternion_wxyz, p_WB)
        if reason:
            state.get_mutable_abstract_state(self._record).set_value(
                FallRecord(fell=True, time=context.get_time(), reason=reason)
            )

    def _fall_reason(self, context, quaternion_wxyz, p_WB) -> str:
        rpy = RollPitchYaw(Quaternion(quaternion_wxyz / np.linalg.norm(quaternion_wxyz)))
        limit = math.radians(self._criteria.max_tilt_deg)
        if abs(rpy.roll_angle()) > limit:
            return f"roll {math.degrees(rpy.roll_angle()):.0f} deg beyond +-{self._criteria.max_tilt_deg:.0f}"
        if abs(rpy.pitch_angle()) > limit:
            return f"pitch {math.degrees(rpy.pitch_angle()):.0f} deg beyond +-{self._criteria.max_tilt_deg:.0f}"
        clearance = p_WB[2] - float(self._terrain.height_at(p_WB[0], p_WB[1]))
        if clearance < self._criteria.min_base_height:
            return (
                f"base {clearance:.3f} m above the terrain, below "
                f"{self._criteria.min_base_height} m"
            )
        contacts = self.contact_results_input.Eval(context)
        for index in range(contacts.num_point_pair_contacts()):
            info = contacts.point_pair_contact_info(index)
            for body, other in (
                (info.bodyA_index(), info.bodyB_index()),
                (info.bodyB_index(), info.bodyA_index()),
            ):
                if body in self._forbidden and other == self._world:
                    return f"{self._forbidden[body]}{TOUCHED}"
        return ""


def fall_cause(reason: str) -> str:
    """A fall reason of FallMonitor reduced to what fell: the leg ("FR leg" for its hip,
    thigh or hip motor), another body by name ("trunk"), "base too low" or "roll" / "pitch"
    (beyond the tilt limit); the reason itself otherwise (apps/sweep.py counts them)."""
    reason = (reason or "").strip()
    if reason.endswith(TOUCHED):
        body = reason[: -len(TOUCHED)]
        leg = body.split("_", 1)[0]
        return f"{leg} leg" if leg in LEG_NAMES and body != leg else body
    if reason.startswith("base ") and "below" in reason:
        return "base too low"
    for angle in ("roll", "pitch"):
        if reason.startswith(angle + " ") and "beyond" in reason:
            return angle
    return reason or "unknown"

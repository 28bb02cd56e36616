"""The scenarios' plant keeps contact forces inside the Coulomb cone (|f_t| <= mu f_n).

A foot-sized sphere (its rotational inertia large, so it slides instead of rolling) on the
terrain, pushed sideways at half its weight while a lift unloads it in 20 ms: it must stick
until mu f_n falls below the push and then slide at the bound, never with more friction
than mu f_n. And dropped onto the terrain while pushed past the cone, it slides at the
bound from its first contact, never with less. Drake's "lagged" approximation fails both
(its friction bound is a normal force from the previous step's state: 1.51 f_n while
unloading, up to 0.68 f_n short of it at a touchdown), which on the stairs let a loaded
foot slide off a tread at zero friction.
"""

import unittest

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce, SpatialVelocity
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    CoulombFriction,
    ExternallyAppliedSpatialForce,
)
from pydrake.multibody.tree import SpatialInertia, UnitInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from quad_drake.scenario import Scenario
from quad_drake.terrain.terrains import Flat

MU = 0.8
MASS = 10.0
RADIUS = 0.02
GRAVITY = 9.81


class _PushAndLift(LeafSystem):
    """A constant sideways push; a lift ramped from 0 to 0.9 m g over 20 ms from 0.2 s."""

    def __init__(self, *, body_index, push):
        super().__init__()
        self._body_index = body_index
        self._push = push
        self.DeclareAbstractOutputPort(
            "forces",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc_forces,
        )

    def _calc_forces(self, context, output):
        lift = np.clip((context.get_time() - 0.2) / 0.02, 0.0, 1.0) * 0.9 * MASS * GRAVITY
        force = ExternallyAppliedSpatialForce()
        force.body_index = self._body_index
        force.F_Bq_W = SpatialForce([0.0, 0.0, 0.0], [self._push, 0.0, lift])
        output.set_value([force])


def _contact_history(*, push, v0, z0, duration):
    """[(f_t, f_n, slip speed)] of the sphere's contact every 1 ms with the default plant."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(Scenario().plant_config, builder)
    Flat().add_to_plant(plant, MU)
    body = plant.AddRigidBody(
        "foot", SpatialInertia(MASS, np.zeros(3), UnitInertia.TriaxiallySymmetric(100.0))
    )
    plant.RegisterCollisionGeometry(
        body, RigidTransform(), Sphere(RADIUS), "foot", CoulombFriction(MU, MU)
    )
    plant.Finalize()
    forces = builder.AddSystem(_PushAndLift(body_index=body.index(), push=push))
    builder.Connect(forces.get_output_port(), plant.get_applied_spatial_force_input_port())
    simulator = Simulator(builder.Build())
    context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    plant.SetFreeBodyPose(context, body, RigidTransform([0.0, 0.0, z0]))
    plant.SetFreeBodySpatialVelocity(context, body, SpatialVelocity(np.zeros(3), v0))
    history = []
    for step in range(1, int(round(duration / 0.001)) + 1):
        simulator.AdvanceTo(step * 0.001)
        results = plant.get_contact_results_output_port().Eval(context)
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            f = info.contact_force()
            history.append((float(np.hypot(f[0], f[1])), abs(float(f[2])), info.slip_speed()))
    return np.array(history)


class TestContactFriction(unittest.TestCase):
    def test_unloading_foot_stays_inside_the_cone(self):
        """Pushed at 0.5 m g while lifted off: |f_t| <= mu f_n at every loaded tick."""
        history = _contact_history(
            push=0.5 * MASS * GRAVITY, v0=np.zeros(3), z0=RADIUS - 5e-4, duration=0.25
        )
        loaded = history[history[:, 1] > 1.0]
        self.assertGreater(len(loaded), 100)
        ratio = loaded[:, 0] / loaded[:, 1]
        self.assertLessEqual(ratio.max(), MU + 0.02)
        # Before the lift it sticks: the push is inside the cone, so friction matches it.
        np.testing.assert_allclose(loaded[:100, 0], 0.5 * MASS * GRAVITY, rtol=0.02)

    def test_touchdown_while_sliding_gets_full_friction(self):
        """Dropped while pushed sideways past the cone (1.2 m g): it slides, and
        |f_t| = mu f_n from the first loaded tick."""
        history = _contact_history(
            push=1.2 * MASS * GRAVITY,
            v0=np.array([0.5, 0.0, -0.3]),
            z0=RADIUS + 0.003,
            duration=0.1,
        )
        loaded = history[history[:, 1] > 1.0]
        self.assertGreater(len(loaded), 5)
        self.assertTrue(np.all(loaded[:, 2] > 1e-2))
        np.testing.assert_allclose(loaded[:, 0] / loaded[:, 1], MU, atol=0.02)


if __name__ == "__main__":
    unittest.main()

"""Gait scheduling (paper 3.5): the gait library (gaits), the schedule's rules (schedule:
phase, switches, early and late contact, the lift-off wait; horizon: the contact table over
the MPC horizon) and the gait scheduler LeafSystem that runs them (gait_scheduler)."""

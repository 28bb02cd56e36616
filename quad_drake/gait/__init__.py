"""Gait scheduling (paper 3.5): the gait library and the time-based gait scheduler."""

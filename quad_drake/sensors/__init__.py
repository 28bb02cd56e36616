"""Sensor models between the plant and the controller (encoders; IMU, foot force, camera in F2/F5)."""

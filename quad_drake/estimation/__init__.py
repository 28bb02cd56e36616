"""State estimation: the base's position and velocity from leg kinematics and the IMU.

linear_kalman_filter: the controller's estimator (Bloesch 2013, MIT Cheetah's linear KF);
kalman_step: its predict/correct math. contact_detector: foot contact (paper 3.4).
mass_estimator: the robot weighs itself while it stands (ours).
ground_truth: the plant's own state in the same ports, for ablations only.
"""

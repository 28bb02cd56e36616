# Pitch/roll velocity heuristics (paper section 3.3), identified by
#   python apps/identify_heuristics.py --scenario trot_go2 --write-model
# scenario: trot_go2 (robot: go2; WBIC, estimator kalman), flat ground,
# heuristics and walking plane off during the runs; Drake RollPitchYaw signs
# (pitch > 0 nose down, roll > 0 left side up), angles in rad, speeds in m/s.
# plant: 1 ms step, point contact, similar approximation (the drift depends on the contact model)
# drift pitch = -0.00025943 * vx +0.000853112 (the correction is its negative): R^2 = 0.2714 over vx = 0, 0.2, 0.4, 0.6, 0.8
# drift roll = -0.00302668 * vy -0.000172984 (the correction is its negative): R^2 = 0.9993 over vy = -0.3, -0.15, 0, 0.15, 0.3
# correction vs the paper's printed values (A1, Raisim; see the sign note in the module docstring): k_vx +0.0003 (paper +0.072), k_ox -0.0009 (paper +0.047), k_vy +0.0030 (paper -0.33), k_oy +0.0002 (paper +0.00027)
# Loaded as controller.heuristics when controller.pitch_roll_heuristics is on
# (controller.heuristics_file: robot = models/go2/heuristics.yaml, or this file's path).
k_vx: 0.00025943
k_ox: -0.000853112
k_vy: 0.00302668
k_oy: 0.000172984

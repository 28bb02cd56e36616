# Pitch/roll velocity heuristics (paper section 3.3), identified by
#   python apps/identify_heuristics.py --write-model --workers 1
# scenario: trot_flat (robot: a1; WBIC, estimator kalman), flat ground,
# heuristics and walking plane off during the runs; Drake RollPitchYaw signs
# (pitch > 0 nose down, roll > 0 left side up), angles in rad, speeds in m/s.
# plant: 1 ms step, point contact, similar approximation (the drift depends on the contact model)
# drift pitch = -0.00248876 * vx -0.000232076 (the correction is its negative): R^2 = 0.9851 over vx = 0, 0.2, 0.4, 0.6, 0.8
# drift roll = +0.00252248 * vy -0.00172629 (the correction is its negative): R^2 = 0.9735 over vy = -0.3, -0.15, 0, 0.15, 0.3
# correction vs the paper's printed values (A1, Raisim; see the sign note in the module docstring): k_vx +0.0025 (paper +0.072), k_ox +0.0002 (paper +0.047), k_vy -0.0025 (paper -0.33), k_oy +0.0017 (paper +0.00027)
# Loaded as controller.heuristics when controller.pitch_roll_heuristics is on
# (controller.heuristics_file: robot = models/a1/heuristics.yaml, or this file's path).
k_vx: 0.00248876
k_ox: 0.000232076
k_vy: -0.00252248
k_oy: 0.00172629

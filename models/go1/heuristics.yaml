# Pitch/roll velocity heuristics (paper section 3.3), identified by
#   python apps/identify_heuristics.py --scenario trot_go1
# scenario: trot_go1 (robot: go1; WBIC, estimator kalman), flat ground,
# heuristics and walking plane off during the runs; Drake RollPitchYaw signs
# (pitch > 0 nose down, roll > 0 left side up), angles in rad, speeds in m/s.
# drift pitch = -0.000917418 * vx +0.000615507 (the correction is its negative): R^2 = 0.8147 over vx = 0, 0.2, 0.4, 0.6, 0.8
# drift roll = +0.00224276 * vy -0.00111422 (the correction is its negative): R^2 = 0.9543 over vy = -0.3, -0.15, 0, 0.15, 0.3
# correction vs the paper's printed values (A1, Raisim; see the sign note in the module docstring): k_vx +0.0009 (paper +0.072), k_ox -0.0006 (paper +0.047), k_vy -0.0022 (paper -0.33), k_oy +0.0011 (paper +0.00027)
# Loaded as controller.heuristics when controller.pitch_roll_heuristics is on
# (controller.heuristics_file: robot = models/go1/heuristics.yaml, or this file's path).
k_vx: 0.000917418
k_ox: -0.000615507
k_vy: -0.00224276
k_oy: 0.00111422

# MIT's convex-MPC controller as the paper compares against: `controller: {baseline: true}`
# lays these keys over the scenario's controller (ControllerConfig.resolved). The paper's
# four modifications and ours are off; timings, gains and the swing height stay the
# scenario's.
early_contact: false
walking_plane: false
pitch_roll_heuristics: false
global_height_heuristic: false
footstep: {follow_the_leader: false, foothold_height: stance_mean, blocked_distance: 0.0}
swing: {stub_distance: 0.0, lift_fraction: 0.0}
speed_limit: {max_speed: 0.0}
mass: {enabled: false}
stair_model: {enabled: false}

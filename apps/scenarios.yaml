# Named scenarios. Every key is a field of quad_drake.scenario.Scenario (docs/architecture.md).
# Override any of them with --scenario-text, e.g.
#   python apps/simulate.py --scenario stand --scenario-text "robot: {name: go1}"

stand:
  # Rise from a crouch on flat ground and hold the nominal stance.
  robot: {name: a1}
  terrain: !Flat {}
  controller: {mode: stand}
  duration: 5.0

stand_on_step:
  # The balance case's posture (paper section 4.2): the front-right foot on a 10 cm block.
  robot: {name: a1}
  terrain: !Step {height: 0.10, x: 0.10, depth: 0.30, width: 0.20, y: -0.20}
  controller: {mode: stand}
  duration: 5.0

stairs_blind_15cm:
  # The main job (paper section 4.1): 5 steps of 15 cm rise and 30 cm tread, climbed blind
  # with the paper's modifications and ours (docs/stairs.md). The baseline MIT
  # controller is the same scenario with --scenario-text "controller: {baseline: true}".
  robot: {name: a1}
  terrain: !Stairs {step_height: 0.15, step_depth: 0.30, num_steps: 5, width: 1.6, start_x: 0.8}
  command: !ConstantVelocity {vx: 0.3, vy: 0.0, wz: 0.0, start_time: 1.0}
  controller: &stairs_controller
    gait: trot
    early_contact: true
    walking_plane: true
    pitch_roll_heuristics: true
    # The flight learnt from the feet (the stair model): risers from where the feet stood
    # and stubbed, a regular flight extrapolated ahead, given to the footstep planner as
    # the elevation map a camera would give (beyond what it knows, the blind swing).
    stair_model: {enabled: true}
    # A contact while a swing still rises (a foot meeting a riser after a stumble restart)
    # is no touchdown, nor is one where the map puts the ground more than 5 cm below the
    # sole (a foot caught on a step's nose); a foot lifting off against a mapped riser
    # rises over its nose before it moves. The height reference comes down until no foot
    # is farther than 90 % of the leg's reach from its shoulder (a hind foot on the lower
    # tread had its leg straight at the knee's limit). A 0.35 s trot with an 18 cm swing
    # apex where the map has no riser, 5 cm over the mapped ones. Where the map shows
    # steps the robot takes them at 0.2 m/s at most, and it weighs itself while it stands,
    # before the trot. Measured: docs/stairs.md (round 44) and docs/perception.md.
    mass: {enabled: true}
    schedule: {cycle_duration: 0.35, early_contact_min_progress: 0.65,
               touchdown_only_descending: true, touchdown_on_mapped_ground: true}
    swing: {height: 0.18, stub_distance: 0.05}
    footstep: {foothold_height: liftoff, step_lift_fraction_at_riser: 0.35}
    body: {height_offset: 0.03, max_leg_extension: 0.90}
    speed_limit: {max_speed: 0.20}
  duration: 15.0

stairs_blind_10cm:
  # The same flight with 10 cm rises.
  robot: {name: a1}
  terrain: !Stairs {step_height: 0.10, step_depth: 0.30, num_steps: 5, width: 1.6, start_x: 0.8}
  command: !ConstantVelocity {vx: 0.3, vy: 0.0, wz: 0.0, start_time: 1.0}
  controller: *stairs_controller
  duration: 15.0

stairs_down_15cm:
  # Down the 15 cm flight: the robot starts on the top landing (late contacts: every
  # stance begins by reaching down for a tread that is lower than the last).
  robot: {name: a1}
  terrain: !Stairs {step_height: 0.15, step_depth: 0.30, num_steps: 5, width: 1.6, start_x: 0.8,
                    descending: true}
  command: !ConstantVelocity {vx: 0.3, vy: 0.0, wz: 0.0, start_time: 1.0}
  controller:
    # The blind climber of rounds 25-43 (docs/stairs.md: a 0.5 s trot, follow-the-leader
    # footholds, no stair model) with the swing a descent needs: an 8 cm apex (there is no
    # riser to clear going down) whose reference ends 5 cm below the foothold (the foot
    # keeps going down into the lower tread instead of stopping in the air), the walking
    # plane's pitch bounded at 0.35 rad (the front feet a tread lower pitched the trunk
    # nose-down past the flight's slope), a slower reach for a late contact, and a
    # diagonal due to lift off waits, up to 0.1 s, until the other one has found its lower
    # tread. Measured: docs/stairs.md.
    gait: trot
    wbic: true
    early_contact: true
    walking_plane: true
    pitch_roll_heuristics: true
    global_height_heuristic: false
    schedule: {cycle_duration: 0.5, early_contact_min_progress: 0.65, liftoff_max_wait: 0.1}
    swing: {height: 0.08, stub_distance: 0.05, touchdown_depth: 0.05, reach_speed: 0.15}
    footstep: {follow_the_leader: true, foothold_height: liftoff}
    body: {height_offset: 0.03, plane_max_pitch: 0.35, max_position_error: 0.05}
  duration: 15.0

balance_step:
  # Paper section 4.2: trot forward until the right front paw lands on a 10 cm block, stop
  # there and step in place for 5 s. The block (10 cm; the paper gives no height) is
  # narrow enough that only the right front foot reaches it.
  robot: {name: a1}
  terrain: !Step {height: 0.10, x: 0.45, depth: 0.30, width: 0.16, y: -0.13}
  command: !VelocitySchedule
    points: [[1.0, 0.3, 0.0, 0.0], [2.5, 0.0, 0.0, 0.0]]
  controller:
    gait: trot
    early_contact: true
    walking_plane: true
    pitch_roll_heuristics: true
    # Ours: footholds at each foot's own lift-off height (as on the stairs), not MIT's mean
    # of the stance feet: with the right front foot on the block that mean is 3-4 cm above
    # the floor, every other touchdown came late and the Kalman height sank 4 cm. And a
    # swing that ends short of its foothold (the right front foot's against the block's
    # face) makes that leg's next swing rise first, 15 cm (docs/stairs.md).
    footstep: {foothold_height: liftoff, blocked_distance: 0.05}
  duration: 8.0

stairs_perceptive_15cm:
  # F5: the 15 cm flight with the head depth camera's elevation map: footholds moved off the
  # step edges to the nearest steppable cell (Fig. 7), swing apex 5 cm over the mapped
  # steps, and a swing with a riser just ahead of its lift-off rises before it moves.
  # Measured: docs/perception.md.
  robot: {name: a1}
  terrain: !Stairs {step_height: 0.15, step_depth: 0.30, num_steps: 5, width: 1.6, start_x: 0.8}
  command: !ConstantVelocity {vx: 0.3, vy: 0.0, wz: 0.0, start_time: 1.0}
  controller: &perceptive_controller
    # The blind climber's controller, its map from the head camera instead of the feet.
    <<: *stairs_controller
    perception: true
    stair_model: {enabled: false}
  duration: 15.0

stairs_perceptive_18cm:
  # Unitree's own stairs geometry: 18 cm rise, 25 cm tread, 4 steps.
  robot: {name: a1}
  terrain: !Stairs {step_height: 0.18, step_depth: 0.25, num_steps: 4, width: 1.6, start_x: 0.8}
  command: !ConstantVelocity {vx: 0.3, vy: 0.0, wz: 0.0, start_time: 1.0}
  controller: *perceptive_controller
  duration: 15.0

trot_flat:
  # MIT's convex MPC baseline trotting at 0.5 m/s on flat ground (F2).
  robot: {name: a1}
  terrain: !Flat {}
  command: !ConstantVelocity {vx: 0.5, vy: 0.0, wz: 0.0, start_time: 1.5}
  controller: {gait: trot}
  duration: 10.0

trot_fast:
  # Trotting at 1.0 m/s.
  robot: {name: a1}
  terrain: !Flat {}
  command: !ConstantVelocity {vx: 1.0, vy: 0.0, wz: 0.0, start_time: 1.5}
  duration: 10.0

trot_lateral:
  # Trotting sideways (to the left) at 0.3 m/s.
  robot: {name: a1}
  terrain: !Flat {}
  command: !ConstantVelocity {vx: 0.0, vy: 0.3, wz: 0.0, start_time: 1.5}
  duration: 10.0

turn_in_place:
  # Trotting on the spot while turning at 1.0 rad/s.
  robot: {name: a1}
  terrain: !Flat {}
  command: !ConstantVelocity {vx: 0.0, vy: 0.0, wz: 1.0, start_time: 1.5}
  duration: 10.0

velocity_schedule:
  # Stop and go: forward, stop, sideways, turn, back, stop.
  robot: {name: a1}
  terrain: !Flat {}
  command: !VelocitySchedule
    points: [[1.5, 0.4, 0.0, 0.0], [3.5, 0.0, 0.0, 0.0], [4.5, 0.0, -0.2, 0.0],
             [6.0, 0.2, 0.0, 0.6], [7.5, -0.2, 0.0, 0.0], [9.0, 0.0, 0.0, 0.0]]
  duration: 10.0

trot_go1:
  # trot_flat on the Go1, with no code change.
  robot: {name: go1}
  terrain: !Flat {}
  command: !ConstantVelocity {vx: 0.5, vy: 0.0, wz: 0.0, start_time: 1.5}
  duration: 10.0

trot_go2:
  # trot_flat on the Go2, with no code change (its parameters read from its model).
  robot: {name: go2}
  terrain: !Flat {}
  command: !ConstantVelocity {vx: 0.5, vy: 0.0, wz: 0.0, start_time: 1.5}
  duration: 10.0

stairs_perceptive_go2:
  # The perceptive climb on the Go2: the A1's controller, its heuristics identified for
  # the Go2 (models/go2/heuristics.yaml), a 15 cm x 30 cm flight.
  robot: {name: go2}
  terrain: !Stairs {step_height: 0.15, step_depth: 0.30, num_steps: 5, width: 1.6, start_x: 0.8}
  command: !ConstantVelocity {vx: 0.3, vy: 0.0, wz: 0.0, start_time: 1.0}
  controller: *perceptive_controller
  duration: 15.0

teleop:
  # Driven from the browser (apps/teleop.py): gamepad or W/S, A/D, Q/E keys.
  robot: {name: a1}
  terrain: !Flat {}
  command: !Teleop {}
  duration: 600.0

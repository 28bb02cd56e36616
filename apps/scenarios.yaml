# Named scenarios. Every key is a field of quad_drake.scenario.Scenario; see that module
# and DESIGN.md. Override any of them with --scenario-text, e.g.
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
  # with the paper's modifications and ours (see README, "Stairs"). The baseline MIT
  # controller is the same scenario with --scenario-text "controller: {baseline: true}".
  robot: {name: a1}
  terrain: !Stairs {step_height: 0.15, step_depth: 0.30, num_steps: 5, width: 1.6, start_x: 0.8}
  command: !ConstantVelocity {vx: 0.3, vy: 0.0, wz: 0.0, start_time: 1.0}
  controller: &stairs_controller
    gait: trot
    wbic: true
    early_contact: true
    walking_plane: true
    pitch_roll_heuristics: true
    global_height_heuristic: false
    # A slower trot (0.25 s swings) with a 20 cm swing: blind, every riser must be cleared
    # from any lift-off. A foot that still hits one restarts its swing upwards (stub).
    # Footholds 3 cm inside the shoulders along the body (the feet of a side span fewer
    # treads), and a foot counts as lifted only after 10 ticks (20 ms) under the sensor's
    # off threshold: with 2 a stance foot's impact bounce made it "lost", so the scheduler
    # had it reach down and the MPC plan it no force, on and off every few ms.
    # With the three: 49/120 randomised climbs of the 15 cm flight against 16/120 (42 : 9
    # paired; README, "Stairs"). (Measured worse, 40 trials each against 15-22: swings of
    # 16 cm (0/40; 22 cm fell on flat ground: the 0.25 s swing could not come back down in
    # time), cycles of 0.45 and 0.6 s, height offsets of 0 and 6 cm, blocked-swing memory,
    # a 10 % lift fraction, 40 ms debounce.)
    schedule: {cycle_duration: 0.5, early_contact_min_progress: 0.65}
    whole_body: {swing_height: 0.20, stub_distance: 0.05}
    footstep: {follow_the_leader: true, foothold_height: liftoff, longitudinal_inset: 0.03}
    contact: {debounce_off_ticks: 10}
    # The position reference leads the estimate by at most 5 cm, not MIT's 10. It binds
    # only when the trunk lags; the walking plane's height is taken at the reference's
    # position, so on a flight rising 0.5 m per m every cm of lead is half a cm of height.
    # Randomised climbs, seeds 6-9: 63/80 against 49/80 (21 : 7 paired; README, "Stairs").
    body: {height_offset: 0.03, max_position_error: 0.05}
    # The estimator models the feet rolling (the default). This controller was tuned on
    # seeds 0-1 with the Cheetah's still feet, and there still feet climb more (24/40
    # against 18/40); on the fresh seeds 6-9 rolling feet climb more (README, "Stairs").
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
    # The climbing controller, with the swing a descent needs: an 8 cm apex (there is no
    # riser to clear going down) whose reference ends 5 cm below the foothold (the foot
    # keeps going down into the lower tread instead of stopping in the air), and the
    # walking plane's pitch bounded at 0.35 rad (the front feet a tread lower pitched the
    # trunk nose-down past the flight's slope). 4/11 start offsets reach the bottom against
    # 0/11 (README, "Stairs"). The rolling-feet estimator (the default; the climbing
    # controller has run it too since round 25): with still feet the estimate drifted 7 cm rms
    # on the way down, against 1.4 cm; 19/80 randomised descents against 14/80 (both with
    # the plant's former `lagged` contact; with `similar`, 46/120 over seeds 0-5, README
    # "Stairs"). A leg reaching for a late contact moves down at 0.15 m/s, not 0.3: 84/200
    # randomised descents over seeds 0-9 against 65/200 (59 : 40 paired; 0.6 m/s, 1 of 10
    # against 6). And a diagonal due to lift off waits, up to 0.1 s, until the other one
    # has found its lower tread (`schedule.liftoff_max_wait`; without it, for a moment no
    # foot carried the robot): 135/200 against 84/200 (80 : 29 paired; 0.05 and 0.2 s
    # lost on seeds 0-1). And the climb's 5 cm bound on the position reference's lead:
    # 67/80 randomised descents over seeds 0-3 against 53/80 (21 : 7 paired; on seed 3,
    # run after it was adopted, 16/20 against 10/20; README, "Stairs").
    gait: trot
    wbic: true
    early_contact: true
    walking_plane: true
    pitch_roll_heuristics: true
    global_height_heuristic: false
    schedule: {cycle_duration: 0.5, early_contact_min_progress: 0.65, liftoff_max_wait: 0.1}
    whole_body: {swing_height: 0.08, stub_distance: 0.05, touchdown_depth: 0.05,
                 reach_speed: 0.15}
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
    # face) makes that leg's next swing rise first, 15 cm (README, "Stairs").
    footstep: {foothold_height: liftoff, blocked_distance: 0.05}
  duration: 8.0

stairs_perceptive_15cm:
  # F5: the 15 cm flight with the head depth camera's elevation map: footholds moved off the
  # step edges to the nearest steppable cell (Fig. 7), swing apex 5 cm over the mapped
  # steps, and a swing with a riser just ahead of its lift-off rises before it moves.
  robot: {name: a1}
  terrain: !Stairs {step_height: 0.15, step_depth: 0.30, num_steps: 5, width: 1.6, start_x: 0.8}
  command: !ConstantVelocity {vx: 0.3, vy: 0.0, wz: 0.0, start_time: 1.0}
  controller: &perceptive_controller
    gait: trot
    early_contact: true
    walking_plane: true
    pitch_roll_heuristics: true
    perception: true
    # A contact while a swing still rises (a foot meeting a riser after a stumble restart)
    # is no touchdown; a foot lifting off against a mapped riser rises over its nose
    # before it moves (lift fraction 0.35 there, 0.2 at 10 cm). Measured over 11 start
    # offsets: 7/11 climbs against 4/11 without (README, "Perception").
    # The height reference comes down until no foot is farther than 90 % of the leg's
    # reach from its shoulder: at the walking plane's height a hind foot still on the
    # lower tread had its leg straight at the knee's limit, unable to lift off (README).
    # Every foot, not only the stance feet: a front foot reaching for its tread was left
    # out, the body rose out of its reach, and one hind foot carried the robot. At 18 cm,
    # 43/120 randomised climbs against 11/120 with 85 %, then 44/80 with 90 % against
    # 26/80 with 85 %; at 15 cm 90 % gave 36/40 against 39/40 (README, "Perception").
    # And a contact where the map puts the ground more than 5 cm below the sole (a foot
    # caught on a step's nose) is no touchdown either: 23/40 randomised climbs against
    # 19/40 (README, "Perception").
    # A 0.35 s trot, not the blind one's 0.5 s: seeing the risers, the swing need not be
    # long enough to clear one from any lift-off, and the shorter diagonal support rolls
    # the trunk less (it rolled 0.3 rad against a reference under 0.1 rad on the third tread).
    # 67/80 randomised climbs against 45/80 (27 : 5 paired), and 67/80 against 35/80 on 80
    # fresh trials (README, "Perception").
    # And where the map shows steps the robot takes them at 0.2 m/s at most, whatever the
    # command (planning/speed_limit.py): at 18 cm, 30/40 randomised climbs against 19/40
    # (17 : 6 paired; commands of 0.3-0.4 m/s had climbed 4 of 19; README, "Perception").
    # And the robot weighs itself while it stands, before the trot (controller.mass,
    # estimation/mass_estimator.py): the sweeps' plants are up to 10 % off the model's
    # mass, and the model's gravity feed-forward lifted the lighter ones (14 of the 24
    # falls over seeds 0-6 were plants 5-10 % light). At 18 cm, 36/40 randomised climbs
    # against 30/40 (7 : 1 paired), then 37/40 against 33/40 on seeds 2-3 and 19/20
    # against 17/20 on seed 4: 92/100 against 80/100 (README, "Perception").
    mass: {enabled: true}
    schedule: {cycle_duration: 0.35, early_contact_min_progress: 0.65,
               touchdown_only_descending: true, touchdown_on_mapped_ground: true}
    whole_body: {swing_height: 0.18, stub_distance: 0.05}
    footstep: {foothold_height: liftoff, step_lift_fraction_at_riser: 0.35}
    body: {height_offset: 0.03, max_leg_extension: 0.90}
    speed_limit: {max_speed: 0.20}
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

teleop:
  # Driven from the browser (apps/teleop.py): gamepad or W/S, A/D, Q/E keys.
  robot: {name: a1}
  terrain: !Flat {}
  command: !Teleop {}
  duration: 600.0

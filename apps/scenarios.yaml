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
  # The main job: 5 steps of 15 cm rise and 30 cm tread. Until F4 lands the controller
  # stands at the foot of the stairs (climbing arrives with the locomotion controller).
  robot: {name: a1}
  terrain: !Stairs {step_height: 0.15, step_depth: 0.30, num_steps: 5, width: 1.6, start_x: 0.8}
  controller: {mode: stand}
  duration: 5.0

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

# Named scenarios. Every key is a field of quad_drake.scenario.Scenario; see that module
# and DESIGN.md. Override any of them with --scenario-text, e.g.
#   python apps/simulate.py --scenario stand --scenario-text "robot: {name: go1}"

stand:
  # Rise from a crouch on flat ground and hold the nominal stance.
  robot: {name: a1}
  terrain: !Flat {}
  duration: 5.0

stand_on_step:
  # The balance case's posture (paper section 4.2): the front-right foot on a 10 cm block.
  robot: {name: a1}
  terrain: !Step {height: 0.10, x: 0.10, depth: 0.30, width: 0.20, y: -0.20}
  duration: 5.0

stairs_blind_15cm:
  # The main job: 5 steps of 15 cm rise and 30 cm tread. Until F4 lands the controller
  # stands at the foot of the stairs (climbing arrives with the locomotion controller).
  robot: {name: a1}
  terrain: !Stairs {step_height: 0.15, step_depth: 0.30, num_steps: 5, width: 1.6, start_x: 0.8}
  duration: 5.0

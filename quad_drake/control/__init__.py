"""Controllers: the stand (F1); the convex MPC (mpc_model, convex_mpc_problem,
force_qp_solvers, convex_mpc), the swing controller, and the two torque laws: the WBIC
(whole_body_controller, parts in wbic/) and MIT's leg control (leg_controller); the
controller's configuration and its Diagram (controller_config, controller_diagram)."""

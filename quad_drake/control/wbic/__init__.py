"""The whole-body impulse controller's parts: dynamics terms, tasks, the prioritized
null-space recursion and the QP of eq. (5) (composed in control/whole_body_controller.py)."""

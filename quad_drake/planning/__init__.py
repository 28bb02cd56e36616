"""Planning: operator commands, body reference trajectory, footstep placement."""

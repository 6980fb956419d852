"""gripopt: simulation-based design of parallel-jaw gripper fingers."""

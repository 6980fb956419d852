"""Grasp planning on a user's part: reading and repairing the part file, and ranking
parallel-jaw grasps on it (``grasps``)."""

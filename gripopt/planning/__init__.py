"""Grasp planning on a user's part (read by ``gripopt.geometry.part_file``): ranking
parallel-jaw grasps on it (``grasps``), from its surface as the planner sees it
(``surface``) and the kinematic close of the fingers on it (``close``)."""

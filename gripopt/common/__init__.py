"""Small pure helpers every stage uses: SI quantities and unit strings (``units``),
rigid poses and rotations (``poses``), atomic file writes (``files``), perturbation
sets, the sampled pose errors of a task's uncertainty (``perturb``), and linearised
friction cones (``friction``). Imports no other part of gripopt."""

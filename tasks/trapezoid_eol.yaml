# The SMS paper's experiment (uncertainty-aware fingers from Skin Model Shapes): a
# trapezoid-shaped workpiece and three end-of-life variants with local deviations on
# the grasped flanks, grasped from above off a table, with the paper's pose bounds
# (y ±1 mm, a, b, c ±2°, full factorial: 16 poses per part and finger) and motion
# sequence (300 mm at 7000 mm/min and back). Part sizes: tasks/make_sms_parts.py.
name: trapezoid_eol

object:
  mesh: meshes/trapezoid.stl
  units: mm
  mass: 50 g
  friction: 0.5
  support_friction: 0.4
  variants:
    - meshes/trapezoid_broken_corner.stl
    - meshes/trapezoid_buildup.stl
    - meshes/trapezoid_bent_flank.stl

gripper:
  stroke: 70 mm               # Schunk EGU-70 (the paper's gripper)
  max_force: 100 N
  closing_speed: 50 mm/s
  finger_length: 42 mm       # tips 7 mm past the TCP: 3 mm above the table
  finger_thickness: 20 mm     # of the flat and nominal_cut baselines
  tcp_offset: 35 mm

grasp:
  position: [0 mm, 0 mm, 0 mm]  # the meshes are in the grasp frame
  rotation: [0 deg, 0 deg, 0 deg]
  support: table

uncertainty:
  generator: factorial
  bounds: {y: 1 mm, Rx: 2 deg, Ry: 2 deg, Rz: 2 deg}

finger:
  family: sms
  B: {min: 10 mm, max: 40 mm}
  t: {min: 0.5 mm, max: 10 mm}
  material:
    youngs_modulus: 1.7 GPa   # PA12
    stress_limit: 25 MPa

sms:
  holding_force: 20 N         # F_H
  allowable_pressure: 0.1 MPa # p_allow of the compliant insert
  insert_youngs_modulus: 5 MPa
  insert_thickness: 4 mm      # b
  stiffness_ratio: 2          # α of eq. 4
  safety_offset: 2 mm
  alignment_tolerance: 2 mm
  print_resolution: 0.4 mm
  grid_points: 12

objective:
  weights: {S: 0.1, C: 0, A: 1, W: 0.1, R: 0, T: 0.01, V: 0.01, K: 0.1}

evaluation:
  n_trials: 16                # the factorial set has 2^4 = 16 poses
  seed: 1
  motion_distance: 300 mm
  motion_speed: 7000 mm/min

optimizer:
  method: auto                # no race on a factorial set: a screen and rounds on all of it
  budget: 544                 # trials: 8 designs x 68, what a 4-point coordinate pass costs
  n_points: 4                 # for --method coordinate
  max_passes: 1

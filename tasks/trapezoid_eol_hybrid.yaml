# The two papers' ideas in one finger: the SMS paper's trapezoid and its end-of-life
# variants (tasks/trapezoid_eol.yaml), gripped by sms_cutout fingers — the SMS cavity
# and compliant insert, and around the cavity's mouth the cutout paper's trapezoidal
# slot (d, w, α1, α2) whose walls guide an off-pose part into the cavity. Stage 1
# chooses (B*, t*) as for the sms family; stage 2 refines all six variables from
# (B*, t*) and the slot's start, inside stage 1's feasible set.
name: trapezoid_eol_hybrid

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
  finger_length: 42 mm        # tips 7 mm past the TCP: 3 mm above the table
  finger_thickness: 20 mm
  tcp_offset: 35 mm

grasp:
  position: [0 mm, 0 mm, 0 mm]  # the meshes are in the grasp frame
  rotation: [0 deg, 0 deg, 0 deg]
  support: table

uncertainty:
  generator: factorial
  bounds: {y: 1 mm, Rx: 2 deg, Ry: 2 deg, Rz: 2 deg}

finger:
  family: sms_cutout
  B: {min: 10 mm, max: 40 mm}
  t: {min: 0.5 mm, max: 10 mm}
  d: {min: 0 mm, max: 4 mm, start: 1 mm}       # slot depth in the base's face
  w: {min: 0 mm, max: 4 mm, start: 0 mm}       # slot bottom beyond the cavity's mouth
  alpha1: {min: 0 deg, max: 180 deg, start: 90 deg}
  alpha2: {min: 0 deg, max: 180 deg, start: 90 deg}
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
  budget: 612                 # trials: 9 designs x 68 (docs/sms.md: a 3-point coordinate pass
                              # simulates 13; the designs tie within the noise, and 9 keep the
                              # run within its time)
  n_points: 3                 # for --method coordinate
  max_passes: 1

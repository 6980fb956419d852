# The SMS paper's qualitative example (Fig. 2, Fig. 4): a bevel gear of an end-of-life
# angle grinder with one damaged tooth, grasped from above off a table.
name: bevel_gear

object:
  mesh: meshes/bevel_gear.stl
  units: mm
  mass: 40 g
  friction: 0.5
  variants:
    - meshes/bevel_gear_damaged_tooth.stl

gripper:
  stroke: 70 mm
  max_force: 100 N
  finger_length: 33 mm       # tips 3 mm past the TCP: clear of the table
  finger_thickness: 20 mm
  tcp_offset: 30 mm

grasp:
  # The gear turned over (a half turn about x keeps the damaged tooth at +x): its back
  # face towards the gripper, its small end on the table. Its flanks are 30.2° cones,
  # steeper than the friction angle atan 0.5 = 26.6°: pinched the other way up they
  # squeeze it out towards the table (docs/sms.md, "The bevel gear"); this way the
  # fingers' cavities carry it on the cone that widens towards them.
  position: [0 mm, 0 mm, 0 mm]
  rotation: [180 deg, 0 deg, 0 deg]
  support: table

uncertainty:
  generator: factorial
  bounds: {y: 1 mm, Rx: 2 deg, Ry: 2 deg, Rz: 2 deg}

finger:
  family: sms
  B: {min: 8 mm, max: 30 mm}
  t: {min: 0.5 mm, max: 8 mm}

sms:
  holding_force: 10 N
  allowable_pressure: 0.1 MPa
  insert_youngs_modulus: 5 MPa
  insert_thickness: 3 mm

objective:
  weights: {S: 0.1, A: 1, W: 0.1, T: 0.01, V: 0.01, K: 0.1}

evaluation:
  n_trials: 16
  motion_distance: 300 mm

# A second cutout task (the magnet is the first): a Ø8 × 30 mm steel dowel pin lying
# across the fingers, its axis along the finger width, picked from a fixture whose pose
# the vision system knows to ±1 mm and ±3°. A slot centres the pin in the approach
# direction and squares its axis; the search is over the same four cutout variables.
name: pin

object:
  mesh: meshes/pin.stl        # tasks/make_meshes.py: Ø8 × 30 mm, axis along the mesh z
  units: mm
  primitive: cylinder         # simulate the exact cylinder
  mass: 11.8 g                # hardened steel, ISO 8734
  friction: 0.5

gripper:
  stroke: 24 mm               # fingers start 12 mm from the TCP
  max_force: 10 N
  closing_speed: 50 mm/s
  finger_length: 100 mm
  finger_thickness: 20 mm
  tcp_offset: 75 mm

grasp:
  position: [0 mm, 0 mm, 0 mm]
  rotation: [90 deg, 0 deg, 0 deg]  # the pin's axis (mesh z) along the finger width (y)
  support: none

uncertainty:
  generator: sobol
  distribution: uniform
  bounds:                     # object frame: x and y are across the pin's axis
    x: 1 mm
    y: 1 mm
    Rx: 3 deg
    Ry: 3 deg

finger:
  family: cutout
  B: 25 mm
  cut_position: 0 mm
  d: {min: 0 mm, max: 10 mm, start: 0 mm}
  w: {min: 0 mm, max: 10 mm, start: 0 mm}
  alpha1: {min: 0 deg, max: 180 deg, start: 90 deg}
  alpha2: {min: 0 deg, max: 180 deg, start: 90 deg}
  material:
    youngs_modulus: 1.7 GPa   # PA12, laser-sintered
    stress_limit: 25 MPa

objective:
  weights: {S: 0.1, C: 0, A: 1, W: 0.1, R: 0, T: 0.01, V: 0.01, K: 0}
  volume_limit: 200 cm^3

evaluation:
  n_trials: 40
  seed: 1
  timestep: 1 ms
  solver_iterations: 50
  lift_distance: 50 mm
  motion_distance: 0 mm
  hold_time: 0.2 s

optimizer:
  method: auto

output: results

# The cutout paper's magnet task (Wolniakowski et al.): optimise a trapezoidal cutout
# (d, w, α1, α2) that grasps a small disc magnet at its rim and re-aligns it despite
# the vision system's pose error. The paper gives no magnet size: we assume a
# Ø15 × 3 mm NdFeB disc (≈ 4 g), see tasks/make_meshes.py.
name: magnet

object:
  mesh: meshes/magnet.stl     # disc lying flat: axis along z (the approach direction)
  units: mm
  primitive: cylinder         # simulate the exact cylinder, not a faceted hull (docs/concepts.md)
  mass: 4 g
  friction: 0.5

gripper:
  stroke: 24 mm               # fingers start 12 mm from the TCP
  max_force: 10 N
  closing_speed: 50 mm/s
  finger_length: 100 mm       # defaults of the original gripper-optimization software
  finger_thickness: 20 mm
  tcp_offset: 75 mm
  mount: generic_m5            # two counterbored M5 bolt holes near the base (docs/mount.md)

grasp:
  position: [0 mm, 0 mm, 0 mm]  # the disc's centre at the TCP: its 3 mm rim meets the slot
  rotation: [0 deg, 0 deg, 0 deg]
  support: none

uncertainty:
  generator: sobol
  distribution: uniform
  bounds:                     # the vision system's pose error, object frame
    x: 1 mm                   # (Rz, about the disc's own axis, changes nothing: left out)
    z: 1 mm
    Rx: 5 deg
    Ry: 5 deg

finger:
  family: cutout
  B: 25 mm
  cut_position: 0 mm
  d: {min: 0 mm, max: 10 mm, start: 0 mm}        # cutout paper, Table 1
  w: {min: 0 mm, max: 10 mm, start: 0 mm}
  alpha1: {min: 0 deg, max: 180 deg, start: 90 deg}
  alpha2: {min: 0 deg, max: 180 deg, start: 90 deg}
  material:
    youngs_modulus: 1.7 GPa   # PA12, laser-sintered
    stress_limit: 25 MPa

objective:
  weights: {S: 0.1, C: 0, A: 1, W: 0.1, R: 0, T: 0.01, V: 0.01, K: 0}  # cutout paper, Table 2
  volume_limit: 200 cm^3

evaluation:
  n_trials: 40
  seed: 1
  timestep: 1 ms
  solver_iterations: 50
  lift_distance: 50 mm
  motion_distance: 0 mm       # the cutout paper lifts and holds; no motion sequence
  hold_time: 0.2 s

optimizer:
  method: auto
  n_points: 5
  max_passes: 2

output: results

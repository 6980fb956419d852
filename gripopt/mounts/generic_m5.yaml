# A generic two-bolt jaw pattern for M5 socket-head cap screws (ISO 4762), no particular
# gripper's: two clearance holes (5.5 mm, ISO 273 medium) through the finger along the
# closing axis, on its centre line, 10 mm and 25 mm from the base end, each counterbored
# at the finger's inner face for the screw head (8.5 mm across, 5 mm high).
axis: x
origin: base
holes:
  - {at: [0 mm, 10 mm], diameter: 5.5 mm, counterbore: {diameter: 9.5 mm, depth: 5.5 mm}}
  - {at: [0 mm, 25 mm], diameter: 5.5 mm, counterbore: {diameter: 9.5 mm, depth: 5.5 mm}}
pins: []

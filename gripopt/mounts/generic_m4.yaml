# A generic two-bolt jaw pattern for M4 socket-head cap screws (ISO 4762), no particular
# gripper's: two clearance holes (4.5 mm, ISO 273 medium) through the finger along the
# closing axis, on its centre line, 8 mm and 20 mm from the base end, each counterbored
# at the finger's inner face for the screw head (7 mm across, 4 mm high).
axis: x
origin: base
holes:
  - {at: [0 mm, 8 mm], diameter: 4.5 mm, counterbore: {diameter: 8 mm, depth: 4.5 mm}}
  - {at: [0 mm, 20 mm], diameter: 4.5 mm, counterbore: {diameter: 8 mm, depth: 4.5 mm}}
pins: []

# The benchmark of the whole pipeline (BENCHMARKS.md): a simulated campaign
# of 100 000 poses of the ur5e in robots/ur5e.urdf, positions of one marker
# measured by a tracker whose pose, like the marker's offset on the flange,
# is unknown and estimated; the complete model (45 unknowns, rank 27).
# Deviations: 0.5 mm / 0.5 mrad on every row parameter; tracker noise
# 0.02 mm per axis; 1 000 fresh validation poses.
robot:
  urdf: ../robots/ur5e.urdf

parameters:
  identify: [all]

measurements:
  type: position
  noise:
    position: 0.02 mm
  frames: estimate
  source:
    simulate:
      seed: 7
      poses: 100000
      validation_poses: 1000
      random: {length: 0.5 mm, angle: 0.5 mrad, parameters: [joints]}
      frame: {xyz: 2100 -500 300 mm, rpy: 0 0 150 deg}     # the base link in the tracker's frame
      markers: [30 -20 80 mm]                 # the marker on the flange

# A simulated calibration of the panda in robots/panda.urdf: robot.urdf
# marker measured by a tracker whose pose, like the marker's offset on the
# flange, is unknown and estimated; the complete model (every parameter of
# every row, base and tool) is asked for, and the rank analysis finds which
# of them the frames make redundant. Deviations: 0.5 mm / 0.5 mrad on every
# row parameter; tracker noise 0.02 mm per axis.
robot:
  urdf: robot.urdf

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
      poses: 60
      validation_poses: 200
      random: {length: 0.5 mm, angle: 0.5 mrad, parameters: [joints]}
      frame: {xyz: 1800 400 -200 mm, rpy: 5 -10 -60 deg}     # the base link in the tracker's frame
      markers: [20 40 60 mm]                 # the marker on the flange

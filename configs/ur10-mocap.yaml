# A real Universal Robots arm measured with motion capture (FIGAROH
# examples, Apache-2.0; tests/data/README.md). The data set calls it a UR10;
# its URDF (ur10_robot.urdf, robot name "ur10e") describes a UR10e, which is
# what the report names. 23 poses of one marker frame
# (position and roll-pitch-yaw) on wrist_3_link, in the capture system's
# frame. The capture frame's pose and the marker's offset are unknown and
# estimated with the robot's parameters; the robot model is chosen by
# its evidence (select_model: evidence, as for the TIAGo): the sparse
# BIC-forward model, or every joint parameter under an empirical-Bayes
# prior; every choice is re-made inside each leave-one-out fold.
robot:
  urdf: ../tests/data/mocap/ur10_robot.urdf
  base: world
  tip: wrist_3_link

parameters:
  identify: [joints]          # the last row's a/alpha are left out: no URDF origin to carry them
  select_model: evidence

measurements:
  type: pose
  noise:
    position: 2 mm            # per coordinate, declared; the residuals give 1.92 mm
    orientation: 10 mrad      # declared; the residuals give 3.73 mrad (each kind its own level)
  source:
    file:
      path: ../tests/data/mocap/ur10_measurements.csv
      units: {length: m, angle: rad}
  frames: estimate

validation:
  loo: true

# A reading of the paper's text: each iteration identifies from its own 10
# new poses only (30 equations for 12 parameters) instead of all poses so
# far. Much noisier: the scaled step of all parameters never falls below
# the solver's tolerance, so the number of batches caps the iterations (the
# paper's 0.01 mm/mrad rule on the identifiable parameters alone is met by
# chance at the last batch, iteration 8, step 0.0054). Otherwise as
# configs/puma.yaml.
# `robocal run` therefore reports it as poor (termination max_iterations,
# exit 3, no calibrated URDF) unless --allow-poor is given.
robot:
  urdf: ../robots/puma560.urdf

parameters:
  identify: [joints.theta, joints.a]

measurements:
  type: position
  point: 0 0 0 mm            # the flange origin, as in the paper
  noise:
    position: 0.01 mm        # a laser tracker: ~0.01 mm per axis at this range
  source:
    simulate:
      seed: 1
      poses: 10              # new poses per iteration
      batches: 8             # the iteration cap: this variant never settles
      fit: newest            # each iteration fits its own 10 poses only
      validation_poses: 100
      deviations:            # paper table 3, "injected"
        joint_1.theta: 3.1480 mrad
        joint_1.a: 1.4684 mm
        joint_2.theta: -0.1414 mrad
        joint_2.a: 2.5186 mm
        joint_3.theta: -3.109 mrad
        joint_3.a: 1.7107 mm
        joint_4.theta: 0.7147 mrad
        joint_4.a: -0.1888 mm
        joint_5.theta: 1.7409 mrad
        joint_5.a: 3.4735 mm
        joint_6.theta: 1.8491 mrad
        joint_6.a: 1.5489 mm

solver:
  method: gauss-newton
  select: auto
  paper_tolerance: 0.01      # the paper's stopping rule, mm and mrad

compensation:
  joints: [joint_1, joint_2, joint_3]
  targets:
    - position: 800 300 -300 mm

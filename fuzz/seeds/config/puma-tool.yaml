# configs/puma.yaml with an off-axis tool point: a reflector at (50, 0, 100) mm
# in the flange frame instead of the flange origin. Its lever arm makes the
# wrist offsets theta4..theta6 visible, so all 12 parameters of the paper
# become identifiable.
robot:
  urdf: robot.urdf

parameters:
  identify: [joints.theta, joints.a]

measurements:
  type: position
  point: 50 0 100 mm         # reflector on the tool, flange frame
  noise:
    position: 0.01 mm        # laser tracker, per axis
  source:
    simulate:
      seed: 1
      poses: 10
      batches: 4
      fit: cumulative
      validation_poses: 100
      deviations:            # paper table 3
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
  paper_tolerance: 0.01

compensation:
  joints: [joint_1, joint_2, joint_3]
  targets:
    - position: 800 300 -300 mm

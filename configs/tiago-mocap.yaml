# A real PAL TIAGo arm, prismatic torso included, measured with motion
# capture (FIGAROH examples, Apache-2.0; tests/data/README.md): 34 poses,
# positions of marker 1 on the hand in the capture system's frame. Capture
# frame and marker offset are unknown and estimated; the robot model is
# chosen by its evidence (select_model: evidence): the sparse BIC-forward
# model, or every joint parameter under an empirical-Bayes prior (one σ for
# lengths, one for angles, from the data), every choice re-made inside each
# leave-one-out fold.
robot:
  urdf: ../tests/data/mocap/tiago_hey5.urdf
  base: base_footprint
  tip: wrist_ft_tool_link

parameters:
  identify: [joints]
  select_model: evidence

measurements:
  type: position
  noise:
    position: 2 mm            # per coordinate, declared; the residuals give σ̂ = 0.88, 1.77 mm
  source:
    file:
      path: ../tests/data/mocap/tiago_measurements.csv
      markers: [1]
  frames: estimate

validation:
  loo: true

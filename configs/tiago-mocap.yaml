# A real PAL TIAGo arm, prismatic torso included, measured with motion
# capture (FIGAROH examples, Apache-2.0; tests/data/README.md): 34 poses,
# positions of marker 1 on the hand in the capture system's frame. Capture
# frame and marker offset are unknown and estimated; robot parameters are
# chosen by BIC forward selection, re-made inside each leave-one-out fold.
robot:
  urdf: ../tests/data/mocap/tiago_hey5.urdf
  base: base_footprint
  tip: wrist_ft_tool_link

parameters:
  identify: [joints]
  select_model: bic-forward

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

# A real PAL TIAGo arm, prismatic torso included, measured with motion
# capture (FIGAROH examples, Apache-2.0; tests/data/README.md): 34 poses,
# positions of marker 1 on the hand in the capture system's frame. Capture
# frame and marker offset are unknown and estimated; robot parameters are
# chosen by BIC forward selection, re-made inside each leave-one-out fold.
robot:
  urdf: robot.urdf
  base: base_footprint
  tip: wrist_ft_tool_link

parameters:
  identify: [joints]
  select_model: bic-forward

measurements:
  type: position
  noise:
    position: 2 mm            # per coordinate, as the residuals show (σ̂ ≈ 1)
  source:
    file:
      path: data.csv
      markers: [1]
  frames: estimate

validation:
  loo: true

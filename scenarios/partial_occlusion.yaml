# One vehicle partly hidden by another: a van in the near east-bound lane
# overtakes a sedan in the far lane; from the roadside camera the van hides the
# sedan for a while as it passes in front of it.
name: partial_occlusion
description: >-
  A van in the near lane overtakes a sedan in the far lane; the van partly hides
  the sedan (never completely) as it passes in front of it.
seed: 2
duration_s: 6.0
camera:
  position: [-20.0, -12.5, 7.0]
  look_at: [25.0, -1.0, 0.0]
  hfov_deg: 55.0
road: {kind: straight, lanes_per_direction: 2}
vehicles:
  - id: 1
    type: van
    color: white
    trajectory: {route: straight, direction: east, lane: 1, from_m: -10.0, to_m: 100.0, speed_mps: 14.0}
  - id: 2
    type: sedan
    color: blue
    trajectory: {route: straight, direction: east, lane: 0, from_m: 15.0, to_m: 100.0, speed_mps: 9.0}

# Two vehicles passing in opposite directions: an SUV drives away from the
# camera in the near lane while a pickup comes toward it in the far lane; they
# cross in mid-view, both in full view.
name: passing
description: >-
  An SUV driving away and a pickup coming toward the camera pass each other in
  mid-view on a two-lane road.
seed: 6
duration_s: 6.0
camera:
  position: [-20.0, -9.0, 7.0]
  look_at: [30.0, 0.0, 0.0]
  hfov_deg: 50.0
road: {kind: straight, lanes_per_direction: 1, lane_width_m: 3.6, shoulder_m: 1.5}
vehicles:
  - id: 1
    type: suv
    color: silver
    trajectory: {route: straight, direction: east, lane: 0, from_m: -15.0, to_m: 99.0, speed_mps: 10.0}
  - id: 2
    type: pickup
    color: red
    trajectory: {route: straight, direction: west, lane: 0, from_m: 90.0, to_m: -40.0, speed_mps: 12.0}

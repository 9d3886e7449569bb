# A vehicle passes fully behind a truck parked on the shoulder and reappears:
# the pole camera looks down the road past the truck; the hatchback driving
# away in the near lane vanishes behind it and comes out above it, farther on.
name: total_occlusion
description: >-
  A hatchback drives away from the camera, disappears completely behind a truck
  parked on the shoulder, and reappears beyond it.
seed: 3
duration_s: 8.0
camera:
  position: [-20.0, -12.0, 5.0]
  look_at: [30.0, -3.0, 0.0]
  hfov_deg: 55.0
road: {kind: straight, lanes_per_direction: 2}
occluders:
  - kind: parked_truck
    position: [8.0, -8.3]
vehicles:
  - id: 1
    type: hatchback
    color: red
    trajectory: {route: straight, direction: east, lane: 1, from_m: -20.0, to_m: 99.0, speed_mps: 11.0}
  - id: 2
    type: suv
    color: silver
    trajectory: {route: straight, direction: west, lane: 1, from_m: 99.0, to_m: -40.0, speed_mps: 12.0}

# The first paper's turning clip (Roberts et al. 2008, Fig. 4) from the air: a
# low-resolution, near-top-down view from about 80 m over an intersection with
# buildings.  A sedan comes up from the south, stops at the stop line and turns
# right (east); an SUV drives straight through westwards; a hatchback turns
# left from the west into the north-bound lanes after the SUV has passed.
name: aerial_turning
description: >-
  Near-top-down low-resolution view from about 80 m over an intersection with buildings: a sedan stops,
  then turns right; an SUV drives straight through; a hatchback turns left.
seed: 22
fps: 15
duration_s: 9.0
resolution: [320, 240]
camera:
  position: [-6.0, -26.0, 80.0]
  look_at: [2.0, -4.0, 0.0]
  hfov_deg: 45.0
  motion:  # drifts north-east and down while the sedan turns, keeping the intersection in view
    keyframes:
      - {time_s: 4.5, position: [2.0, -20.0, 76.0], look_at: [6.0, -1.0, 0.0]}
      - {time_s: 9.0, position: [10.0, -16.0, 72.0], look_at: [10.0, 0.0, 0.0]}
road: {kind: intersection, lanes_per_direction: 2, length_m: 200.0}
occluders:
  - {kind: building, position: [-27.0, 25.0], width_m: 22.0, depth_m: 18.0, height_m: 24.0}
  - {kind: building, position: [27.0, 26.0], width_m: 20.0, depth_m: 20.0, height_m: 14.0, color: [0.55, 0.57, 0.62]}
  - {kind: building, position: [-26.0, -26.0], width_m: 20.0, depth_m: 20.0, height_m: 10.0, color: [0.80, 0.72, 0.62]}
  - {kind: building, position: [28.0, -27.0], width_m: 22.0, depth_m: 18.0, height_m: 18.0}
vehicles:
  - id: 1
    type: sedan
    color: red
    trajectory: {route: right_turn, from: south, stop_s: 1.5, approach_m: 30.0, exit_m: 60.0, speed_mps: 9.0}
  - id: 2
    type: suv
    color: white
    trajectory: {route: straight, direction: west, lane: 0, from_m: 60.0, to_m: -80.0, speed_mps: 12.0}
  - id: 3
    type: hatchback
    color: blue
    trajectory: {route: left_turn, from: west, approach_m: 45.0, exit_m: 60.0, speed_mps: 10.0, start_s: 3.5}

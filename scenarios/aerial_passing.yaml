# The first paper's passing clip (Roberts et al. 2008, Fig. 5) from the air: two
# cars pass each other travelling in opposite directions on the east-west road
# of an intersection with buildings, low resolution, near-top-down from 90 m;
# a second pair passes in the outer lanes.
name: aerial_passing
description: >-
  Near-top-down low-resolution view from 90 m: two cars pass each other in opposite directions on the
  east-west road of an intersection with buildings; a second pair passes in the outer lanes.
seed: 23
fps: 15
duration_s: 6.0
resolution: [320, 240]
camera:
  position: [-12.0, -18.0, 90.0]
  look_at: [-12.0, 0.0, 0.0]
  hfov_deg: 45.0
  motion:  # a straight pass east along the road at 5 m/s, 90 m up, with a slight shake
    pass: {speed_mps: 5.0, heading_deg: 0.0}
    jitter: {position_m: 0.2, rotation_deg: 0.1, frequency_hz: 0.6}
road: {kind: intersection, lanes_per_direction: 2, length_m: 240.0}
occluders:
  - {kind: building, position: [-30.0, 26.0], width_m: 24.0, depth_m: 18.0, height_m: 16.0}
  - {kind: building, position: [28.0, 28.0], width_m: 20.0, depth_m: 22.0, height_m: 26.0, color: [0.55, 0.57, 0.62]}
  - {kind: building, position: [-30.0, -27.0], width_m: 26.0, depth_m: 20.0, height_m: 12.0, color: [0.80, 0.72, 0.62]}
  - {kind: building, position: [29.0, -28.0], width_m: 22.0, depth_m: 20.0, height_m: 20.0}
vehicles:
  - id: 1
    type: sedan
    color: white
    trajectory: {route: straight, direction: east, lane: 0, from_m: -45.0, to_m: 120.0, speed_mps: 12.0}
  - id: 2
    type: hatchback
    color: red
    trajectory: {route: straight, direction: west, lane: 0, from_m: 40.0, to_m: -120.0, speed_mps: 13.0}
  - id: 3
    type: suv
    color: silver
    trajectory: {route: straight, direction: east, lane: 1, from_m: -50.0, to_m: 120.0, speed_mps: 10.0}
  - id: 4
    type: minivan
    color: green
    trajectory: {route: straight, direction: west, lane: 1, from_m: 30.0, to_m: -120.0, speed_mps: 9.0, start_s: 0.5}

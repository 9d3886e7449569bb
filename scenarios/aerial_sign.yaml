# The first paper's reappearing vehicle (Roberts et al. 2008, Fig. 6) from the
# air: near-top-down from 70 m, low resolution, an east-bound car is lost
# completely under an overpass that spans the east-west road beside an
# intersection with buildings, and reappears on the other side; a west-bound
# van passes under it the other way.
name: aerial_sign
description: >-
  Near-top-down low-resolution view from 70 m: an east-bound car disappears completely under an overpass
  and reappears on the other side; a van passes under it the other way.
seed: 24
fps: 15
duration_s: 8.0
resolution: [320, 240]
camera:
  position: [8.0, -16.0, 70.0]
  look_at: [10.0, 0.0, 0.0]
  hfov_deg: 50.0
road: {kind: intersection, lanes_per_direction: 2, length_m: 200.0}
occluders:
  - kind: overpass  # a 16 m wide deck 7.5 m up, spanning the road north-south
    position: [24.0, 0.0]
    yaw_deg: 90.0
    width_m: 34.0
    depth_m: 16.0
    height_m: 7.5
    panel_height_m: 1.2
  - {kind: building, position: [-24.0, 24.0], width_m: 20.0, depth_m: 18.0, height_m: 16.0}
  - {kind: building, position: [-25.0, -25.0], width_m: 22.0, depth_m: 20.0, height_m: 10.0, color: [0.80, 0.72, 0.62]}
  - {kind: building, position: [50.0, 26.0], width_m: 18.0, depth_m: 20.0, height_m: 22.0, color: [0.55, 0.57, 0.62]}
vehicles:
  - id: 1
    type: sedan
    color: yellow
    trajectory: {route: straight, direction: east, lane: 1, from_m: -20.0, to_m: 100.0, speed_mps: 8.0}
  - id: 2
    type: van
    color: white
    trajectory: {route: straight, direction: west, lane: 0, from_m: 70.0, to_m: -100.0, speed_mps: 9.0, start_s: 1.0}

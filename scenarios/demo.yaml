# A first look: a two-lane-each-way road seen from a pole camera, three
# vehicles, one of them passing behind a roadside tree, plates readable.
name: demo
description: >-
  Three vehicles on a straight two-lane-each-way road from an 8 m pole camera;
  a van passes behind a roadside tree; the oncoming sedan's front plate is readable.
seed: 1
fps: 30
duration_s: 6.0
resolution: [640, 480]
camera:
  position: [-20.0, -12.5, 7.0]
  look_at: [25.0, -1.0, 0.0]
  hfov_deg: 55.0
road:
  kind: straight
  lanes_per_direction: 2
  lane_width_m: 3.5
  length_m: 200.0
  shoulder_m: 2.0
occluders:
  - kind: tree
    position: [1.0, -10.5]
    width_m: 3.0
    height_m: 6.0
vehicles:
  - type: sedan
    color: red
    plate: DM-1234
    plate_style: eu
    trajectory: {route: straight, direction: west, lane: 0, from_m: 55.0, to_m: -40.0, speed_mps: 12.0}
  - type: van
    color: white
    trajectory: {route: straight, direction: east, lane: 1, from_m: -30.0, to_m: 90.0, speed_mps: 11.0}
  - type: hatchback
    random_shape: true
    trajectory: {route: lane_change, direction: east, from_lane: 1, to_lane: 0, at_m: 0.0, from_m: -40.0,
                 to_m: 90.0, speed_mps: 14.0, start_s: 1.0}

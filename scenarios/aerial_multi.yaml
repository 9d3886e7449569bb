# The first paper's highway clip (Roberts et al. 2008, Fig. 3), over a city
# intersection: a low-resolution, near-top-down view from 90 m; up to a
# couple of dozen vehicles in view at once, streaming through on the east-west
# road and entering and leaving at both image edges; three dark, slow vehicles
# wait in the outer west-bound lane and only start moving halfway through.
name: aerial_multi
description: >-
  Near-top-down low-resolution view from 90 m over an intersection with buildings: at least a dozen
  vehicles in view at once, entering and leaving; three dark, slow ones start moving halfway through.
seed: 21
fps: 15
duration_s: 8.0
resolution: [320, 240]
camera:
  position: [0.0, -18.0, 90.0]
  look_at: [0.0, 0.0, 0.0]
  hfov_deg: 45.0
  motion:  # hovering: a small, smooth, seeded shake of the platform
    jitter: {position_m: 0.4, rotation_deg: 0.25, frequency_hz: 0.4}
road: {kind: intersection, lanes_per_direction: 2, length_m: 240.0, shoulder_m: 2.0}
occluders:
  - {kind: building, position: [-30.0, 27.0], width_m: 26.0, depth_m: 20.0, height_m: 18.0}
  - {kind: building, position: [30.0, 29.0], width_m: 22.0, depth_m: 24.0, height_m: 30.0, color: [0.55, 0.57, 0.62]}
  - {kind: building, position: [-29.0, -27.0], width_m: 24.0, depth_m: 18.0, height_m: 12.0, color: [0.80, 0.72, 0.62]}
  - {kind: building, position: [31.0, -30.0], width_m: 26.0, depth_m: 22.0, height_m: 22.0}
vehicles:
  # the dark, slow queue: at rest in west-bound lane 1 until t = 4 s, then 4 m/s
  - {id: 1, type: sedan, color: black, trajectory: {speed_mps: 4.0, accel_mps2: 1.0, waypoints: [{direction: west, lane: 1, at_m: 12.0, stop_s: 4.0}, {direction: west, lane: 1, at_m: -120.0}]}}
  - {id: 2, type: suv, color: dark_blue, trajectory: {speed_mps: 4.0, accel_mps2: 1.0, waypoints: [{direction: west, lane: 1, at_m: 19.0, stop_s: 4.0}, {direction: west, lane: 1, at_m: -120.0}]}}
  - {id: 3, type: hatchback, color: [0.08, 0.09, 0.08], trajectory: {speed_mps: 4.0, accel_mps2: 1.0, waypoints: [{direction: west, lane: 1, at_m: 26.0, stop_s: 4.0}, {direction: west, lane: 1, at_m: -120.0}]}}
  # the streams: east-bound lanes 0 and 1, west-bound lane 0, one speed per lane
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: 40.0, to_m: 120.0, speed_mps: 13.0, start_s: 0.00}}
  - {type: van, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: 22.0, to_m: 120.0, speed_mps: 13.0, start_s: 0.00}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: 4.0, to_m: 120.0, speed_mps: 13.0, start_s: 0.00}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -14.0, to_m: 120.0, speed_mps: 13.0, start_s: 0.00}}
  - {type: van, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -32.0, to_m: 120.0, speed_mps: 13.0, start_s: 0.00}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -50.0, to_m: 120.0, speed_mps: 13.0, start_s: 0.00}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -68.0, to_m: 120.0, speed_mps: 13.0, start_s: 0.00}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -86.0, to_m: 120.0, speed_mps: 13.0, start_s: 0.00}}
  - {type: van, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -104.0, to_m: 120.0, speed_mps: 13.0, start_s: 0.00}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -120.0, to_m: 120.0, speed_mps: 13.0, start_s: 0.15}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -120.0, to_m: 120.0, speed_mps: 13.0, start_s: 1.54}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -120.0, to_m: 120.0, speed_mps: 13.0, start_s: 2.92}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: 35.0, to_m: 120.0, speed_mps: 11.0, start_s: 0.00}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: 18.0, to_m: 120.0, speed_mps: 11.0, start_s: 0.00}}
  - {type: pickup, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: 1.0, to_m: 120.0, speed_mps: 11.0, start_s: 0.00}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -16.0, to_m: 120.0, speed_mps: 11.0, start_s: 0.00}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -33.0, to_m: 120.0, speed_mps: 11.0, start_s: 0.00}}
  - {type: van, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -50.0, to_m: 120.0, speed_mps: 11.0, start_s: 0.00}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -67.0, to_m: 120.0, speed_mps: 11.0, start_s: 0.00}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -84.0, to_m: 120.0, speed_mps: 11.0, start_s: 0.00}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -101.0, to_m: 120.0, speed_mps: 11.0, start_s: 0.00}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -118.0, to_m: 120.0, speed_mps: 11.0, start_s: 0.00}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -120.0, to_m: 120.0, speed_mps: 11.0, start_s: 1.36}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: -38.0, to_m: -120.0, speed_mps: 12.0, start_s: 0.00}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: -21.0, to_m: -120.0, speed_mps: 12.0, start_s: 0.00}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: -4.0, to_m: -120.0, speed_mps: 12.0, start_s: 0.00}}
  - {type: van, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 13.0, to_m: -120.0, speed_mps: 12.0, start_s: 0.00}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 30.0, to_m: -120.0, speed_mps: 12.0, start_s: 0.00}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 47.0, to_m: -120.0, speed_mps: 12.0, start_s: 0.00}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 64.0, to_m: -120.0, speed_mps: 12.0, start_s: 0.00}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 81.0, to_m: -120.0, speed_mps: 12.0, start_s: 0.00}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 98.0, to_m: -120.0, speed_mps: 12.0, start_s: 0.00}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 115.0, to_m: -120.0, speed_mps: 12.0, start_s: 0.00}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 120.0, to_m: -120.0, speed_mps: 12.0, start_s: 1.00}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 120.0, to_m: -120.0, speed_mps: 12.0, start_s: 2.42}}

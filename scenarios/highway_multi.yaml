# A three-lane-each-way highway from a 12 m pole: at least 12 vehicles in view
# at once, some on the road at the start, more entering from both ends and
# leaving at the other (one speed per lane, so no one catches up).
name: highway_multi
description: >-
  Three lanes each way seen from a 12 m pole; at least a dozen vehicles in view at
  once, entering and leaving at both ends.
seed: 7
duration_s: 8.0
camera:
  position: [-30.0, -16.0, 12.0]
  look_at: [40.0, 0.0, 0.0]
  hfov_deg: 60.0
road: {kind: straight, lanes_per_direction: 3, lane_width_m: 3.6, length_m: 300.0, shoulder_m: 2.5}
vehicles:
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -103.9, to_m: 150.0, speed_mps: 30.0, start_s: 0.0}}
  - {type: pickup, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -27.1, to_m: 150.0, speed_mps: 30.0, start_s: 0.0}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: 49.7, to_m: 150.0, speed_mps: 30.0, start_s: 0.0}}
  - {type: van, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -150.0, to_m: 150.0, speed_mps: 30.0, start_s: 0.94}}
  - {type: van, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -150.0, to_m: 150.0, speed_mps: 30.0, start_s: 3.69}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -150.0, to_m: 150.0, speed_mps: 30.0, start_s: 6.28}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -110.1, to_m: 150.0, speed_mps: 26.0, start_s: 0.0}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -43.5, to_m: 150.0, speed_mps: 26.0, start_s: 0.0}}
  - {type: bus, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: 23.1, to_m: 150.0, speed_mps: 26.0, start_s: 0.0}}
  - {type: van, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -150.0, to_m: 150.0, speed_mps: 26.0, start_s: 0.45}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -150.0, to_m: 150.0, speed_mps: 26.0, start_s: 2.41}}
  - {type: bus, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -150.0, to_m: 150.0, speed_mps: 26.0, start_s: 4.34}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: east, lane: 2, from_m: -116.2, to_m: 150.0, speed_mps: 22.0, start_s: 0.0}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: east, lane: 2, from_m: -59.9, to_m: 150.0, speed_mps: 22.0, start_s: 0.0}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: east, lane: 2, from_m: -3.6, to_m: 150.0, speed_mps: 22.0, start_s: 0.0}}
  - {type: pickup, random_shape: true, trajectory: {route: straight, direction: east, lane: 2, from_m: -150.0, to_m: 150.0, speed_mps: 22.0, start_s: 0.32}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: east, lane: 2, from_m: -150.0, to_m: 150.0, speed_mps: 22.0, start_s: 2.13}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: east, lane: 2, from_m: -150.0, to_m: 150.0, speed_mps: 22.0, start_s: 4.51}}
  - {type: minivan, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 105.5, to_m: -150.0, speed_mps: 29.0, start_s: 0.0}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 31.2, to_m: -150.0, speed_mps: 29.0, start_s: 0.0}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: -43.0, to_m: -150.0, speed_mps: 29.0, start_s: 0.0}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 150.0, to_m: -150.0, speed_mps: 29.0, start_s: 0.75}}
  - {type: van, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 150.0, to_m: -150.0, speed_mps: 29.0, start_s: 2.66}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 150.0, to_m: -150.0, speed_mps: 29.0, start_s: 4.28}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: west, lane: 1, from_m: 111.6, to_m: -150.0, speed_mps: 25.0, start_s: 0.0}}
  - {type: minivan, random_shape: true, trajectory: {route: straight, direction: west, lane: 1, from_m: 47.6, to_m: -150.0, speed_mps: 25.0, start_s: 0.0}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: west, lane: 1, from_m: -16.4, to_m: -150.0, speed_mps: 25.0, start_s: 0.0}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: west, lane: 1, from_m: 150.0, to_m: -150.0, speed_mps: 25.0, start_s: 0.4}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: west, lane: 1, from_m: 150.0, to_m: -150.0, speed_mps: 25.0, start_s: 3.13}}
  - {type: pickup, random_shape: true, trajectory: {route: straight, direction: west, lane: 1, from_m: 150.0, to_m: -150.0, speed_mps: 25.0, start_s: 5.38}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: west, lane: 2, from_m: 117.7, to_m: -150.0, speed_mps: 21.0, start_s: 0.0}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: west, lane: 2, from_m: 64.0, to_m: -150.0, speed_mps: 21.0, start_s: 0.0}}
  - {type: van, random_shape: true, trajectory: {route: straight, direction: west, lane: 2, from_m: 10.2, to_m: -150.0, speed_mps: 21.0, start_s: 0.0}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: west, lane: 2, from_m: 150.0, to_m: -150.0, speed_mps: 21.0, start_s: 0.54}}
  - {type: bus, random_shape: true, trajectory: {route: straight, direction: west, lane: 2, from_m: 150.0, to_m: -150.0, speed_mps: 21.0, start_s: 2.91}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: west, lane: 2, from_m: 150.0, to_m: -150.0, speed_mps: 21.0, start_s: 4.58}}

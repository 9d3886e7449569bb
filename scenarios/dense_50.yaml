# Fifty vehicles over the clip on a two-lane-each-way road: three per lane on
# the road at the start, the rest entering at short headways (one speed per
# lane, so no one catches up).
name: dense_50
description: >-
  Fifty vehicles over a 16 s clip on a two-lane-each-way road, at short headways.
seed: 8
duration_s: 16.0
camera:
  position: [-30.0, -13.0, 10.0]
  look_at: [30.0, 0.0, 0.0]
  hfov_deg: 60.0
road: {kind: straight, lanes_per_direction: 2, length_m: 200.0}
vehicles:
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -81.3, to_m: 100.0, speed_mps: 15.0, start_s: 0.0}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -50.1, to_m: 100.0, speed_mps: 15.0, start_s: 0.0}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -18.9, to_m: 100.0, speed_mps: 15.0, start_s: 0.0}}
  - {type: van, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -100.0, to_m: 100.0, speed_mps: 15.0, start_s: 0.33}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -100.0, to_m: 100.0, speed_mps: 15.0, start_s: 2.65}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -100.0, to_m: 100.0, speed_mps: 15.0, start_s: 4.29}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -100.0, to_m: 100.0, speed_mps: 15.0, start_s: 6.41}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -100.0, to_m: 100.0, speed_mps: 15.0, start_s: 8.61}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -100.0, to_m: 100.0, speed_mps: 15.0, start_s: 10.32}}
  - {type: pickup, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -100.0, to_m: 100.0, speed_mps: 15.0, start_s: 12.07}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -100.0, to_m: 100.0, speed_mps: 15.0, start_s: 13.76}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -100.0, to_m: 100.0, speed_mps: 15.0, start_s: 15.17}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -100.0, to_m: 100.0, speed_mps: 15.0, start_s: 16.97}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -85.0, to_m: 100.0, speed_mps: 12.0, start_s: 0.0}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -60.1, to_m: 100.0, speed_mps: 12.0, start_s: 0.0}}
  - {type: minivan, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -35.1, to_m: 100.0, speed_mps: 12.0, start_s: 0.0}}
  - {type: pickup, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -100.0, to_m: 100.0, speed_mps: 12.0, start_s: 0.02}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -100.0, to_m: 100.0, speed_mps: 12.0, start_s: 1.51}}
  - {type: truck, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -100.0, to_m: 100.0, speed_mps: 12.0, start_s: 3.22}}
  - {type: minivan, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -100.0, to_m: 100.0, speed_mps: 12.0, start_s: 4.93}}
  - {type: bus, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -100.0, to_m: 100.0, speed_mps: 12.0, start_s: 6.87}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -100.0, to_m: 100.0, speed_mps: 12.0, start_s: 8.64}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -100.0, to_m: 100.0, speed_mps: 12.0, start_s: 10.57}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -100.0, to_m: 100.0, speed_mps: 12.0, start_s: 12.1}}
  - {type: minivan, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -100.0, to_m: 100.0, speed_mps: 12.0, start_s: 13.54}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -100.0, to_m: 100.0, speed_mps: 12.0, start_s: 15.18}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 81.3, to_m: -100.0, speed_mps: 15.0, start_s: 0.0}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 50.1, to_m: -100.0, speed_mps: 15.0, start_s: 0.0}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 18.9, to_m: -100.0, speed_mps: 15.0, start_s: 0.0}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 100.0, to_m: -100.0, speed_mps: 15.0, start_s: 0.45}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 100.0, to_m: -100.0, speed_mps: 15.0, start_s: 2.04}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 100.0, to_m: -100.0, speed_mps: 15.0, start_s: 3.8}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 100.0, to_m: -100.0, speed_mps: 15.0, start_s: 5.63}}
  - {type: minivan, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 100.0, to_m: -100.0, speed_mps: 15.0, start_s: 7.52}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 100.0, to_m: -100.0, speed_mps: 15.0, start_s: 9.55}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 100.0, to_m: -100.0, speed_mps: 15.0, start_s: 11.11}}
  - {type: pickup, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 100.0, to_m: -100.0, speed_mps: 15.0, start_s: 13.06}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 100.0, to_m: -100.0, speed_mps: 15.0, start_s: 14.46}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 100.0, to_m: -100.0, speed_mps: 15.0, start_s: 16.39}}
  - {type: van, random_shape: true, trajectory: {route: straight, direction: west, lane: 1, from_m: 85.0, to_m: -100.0, speed_mps: 12.0, start_s: 0.0}}
  - {type: bus, random_shape: true, trajectory: {route: straight, direction: west, lane: 1, from_m: 60.1, to_m: -100.0, speed_mps: 12.0, start_s: 0.0}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: west, lane: 1, from_m: 35.1, to_m: -100.0, speed_mps: 12.0, start_s: 0.0}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: west, lane: 1, from_m: 100.0, to_m: -100.0, speed_mps: 12.0, start_s: 0.53}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: west, lane: 1, from_m: 100.0, to_m: -100.0, speed_mps: 12.0, start_s: 2.06}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: west, lane: 1, from_m: 100.0, to_m: -100.0, speed_mps: 12.0, start_s: 3.51}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: west, lane: 1, from_m: 100.0, to_m: -100.0, speed_mps: 12.0, start_s: 5.0}}
  - {type: pickup, random_shape: true, trajectory: {route: straight, direction: west, lane: 1, from_m: 100.0, to_m: -100.0, speed_mps: 12.0, start_s: 6.66}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: west, lane: 1, from_m: 100.0, to_m: -100.0, speed_mps: 12.0, start_s: 8.14}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: west, lane: 1, from_m: 100.0, to_m: -100.0, speed_mps: 12.0, start_s: 9.93}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: west, lane: 1, from_m: 100.0, to_m: -100.0, speed_mps: 12.0, start_s: 12.24}}

# Fifty vehicles over the clip on a three-lane-each-way road: three per lane on
# the road at the start, the rest entering at short headways (one speed per
# lane, so no one catches up).  Generated once with a seeded script; edit freely.
name: dense_50
description: >-
  Fifty vehicles over an 18 s clip on a three-lane-each-way road, at short headways.
seed: 8
duration_s: 18.0
camera:
  position: [-30.0, -16.0, 11.0]
  look_at: [30.0, 0.0, 0.0]
  hfov_deg: 60.0
road: {kind: straight, lanes_per_direction: 3, lane_width_m: 3.6, length_m: 200.0, shoulder_m: 2.5}
vehicles:
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -81.6, to_m: 100.0, speed_mps: 16.0, start_s: 0.0}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -50.8, to_m: 100.0, speed_mps: 16.0, start_s: 0.0}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -20.1, to_m: 100.0, speed_mps: 16.0, start_s: 0.0}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -100.0, to_m: 100.0, speed_mps: 16.0, start_s: 0.33}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -100.0, to_m: 100.0, speed_mps: 16.0, start_s: 1.88}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -100.0, to_m: 100.0, speed_mps: 16.0, start_s: 3.2}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -100.0, to_m: 100.0, speed_mps: 16.0, start_s: 4.68}}
  - {type: van, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -100.0, to_m: 100.0, speed_mps: 16.0, start_s: 6.19}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: east, lane: 0, from_m: -100.0, to_m: 100.0, speed_mps: 16.0, start_s: 7.53}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -83.9, to_m: 100.0, speed_mps: 14.0, start_s: 0.0}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -57.0, to_m: 100.0, speed_mps: 14.0, start_s: 0.0}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -30.1, to_m: 100.0, speed_mps: 14.0, start_s: 0.0}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -100.0, to_m: 100.0, speed_mps: 14.0, start_s: 0.26}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -100.0, to_m: 100.0, speed_mps: 14.0, start_s: 1.67}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -100.0, to_m: 100.0, speed_mps: 14.0, start_s: 3.09}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -100.0, to_m: 100.0, speed_mps: 14.0, start_s: 4.52}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -100.0, to_m: 100.0, speed_mps: 14.0, start_s: 6.05}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: east, lane: 1, from_m: -100.0, to_m: 100.0, speed_mps: 14.0, start_s: 7.3}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: east, lane: 2, from_m: -86.2, to_m: 100.0, speed_mps: 12.0, start_s: 0.0}}
  - {type: truck, random_shape: true, trajectory: {route: straight, direction: east, lane: 2, from_m: -63.1, to_m: 100.0, speed_mps: 12.0, start_s: 0.0}}
  - {type: minivan, random_shape: true, trajectory: {route: straight, direction: east, lane: 2, from_m: -40.1, to_m: 100.0, speed_mps: 12.0, start_s: 0.0}}
  - {type: bus, random_shape: true, trajectory: {route: straight, direction: east, lane: 2, from_m: -100.0, to_m: 100.0, speed_mps: 12.0, start_s: 0.13}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: east, lane: 2, from_m: -100.0, to_m: 100.0, speed_mps: 12.0, start_s: 1.45}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: east, lane: 2, from_m: -100.0, to_m: 100.0, speed_mps: 12.0, start_s: 2.69}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: east, lane: 2, from_m: -100.0, to_m: 100.0, speed_mps: 12.0, start_s: 4.02}}
  - {type: minivan, random_shape: true, trajectory: {route: straight, direction: east, lane: 2, from_m: -100.0, to_m: 100.0, speed_mps: 12.0, start_s: 5.38}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: east, lane: 2, from_m: -100.0, to_m: 100.0, speed_mps: 12.0, start_s: 6.84}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 81.6, to_m: -100.0, speed_mps: 16.0, start_s: 0.0}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 50.8, to_m: -100.0, speed_mps: 16.0, start_s: 0.0}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 20.1, to_m: -100.0, speed_mps: 16.0, start_s: 0.0}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 100.0, to_m: -100.0, speed_mps: 16.0, start_s: 0.45}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 100.0, to_m: -100.0, speed_mps: 16.0, start_s: 1.75}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 100.0, to_m: -100.0, speed_mps: 16.0, start_s: 3.11}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 100.0, to_m: -100.0, speed_mps: 16.0, start_s: 4.49}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 100.0, to_m: -100.0, speed_mps: 16.0, start_s: 5.9}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: west, lane: 0, from_m: 100.0, to_m: -100.0, speed_mps: 16.0, start_s: 7.35}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: west, lane: 1, from_m: 83.9, to_m: -100.0, speed_mps: 14.0, start_s: 0.0}}
  - {type: suv, random_shape: true, trajectory: {route: straight, direction: west, lane: 1, from_m: 57.0, to_m: -100.0, speed_mps: 14.0, start_s: 0.0}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: west, lane: 1, from_m: 30.1, to_m: -100.0, speed_mps: 14.0, start_s: 0.0}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: west, lane: 1, from_m: 100.0, to_m: -100.0, speed_mps: 14.0, start_s: 0.49}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: west, lane: 1, from_m: 100.0, to_m: -100.0, speed_mps: 14.0, start_s: 1.71}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: west, lane: 1, from_m: 100.0, to_m: -100.0, speed_mps: 14.0, start_s: 3.17}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: west, lane: 1, from_m: 100.0, to_m: -100.0, speed_mps: 14.0, start_s: 4.49}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: west, lane: 1, from_m: 100.0, to_m: -100.0, speed_mps: 14.0, start_s: 5.79}}
  - {type: truck, random_shape: true, trajectory: {route: straight, direction: west, lane: 1, from_m: 100.0, to_m: -100.0, speed_mps: 14.0, start_s: 7.31}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: west, lane: 2, from_m: 86.2, to_m: -100.0, speed_mps: 12.0, start_s: 0.0}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: west, lane: 2, from_m: 63.1, to_m: -100.0, speed_mps: 12.0, start_s: 0.0}}
  - {type: hatchback, random_shape: true, trajectory: {route: straight, direction: west, lane: 2, from_m: 40.1, to_m: -100.0, speed_mps: 12.0, start_s: 0.0}}
  - {type: pickup, random_shape: true, trajectory: {route: straight, direction: west, lane: 2, from_m: 100.0, to_m: -100.0, speed_mps: 12.0, start_s: 0.74}}
  - {type: sedan, random_shape: true, trajectory: {route: straight, direction: west, lane: 2, from_m: 100.0, to_m: -100.0, speed_mps: 12.0, start_s: 2.05}}

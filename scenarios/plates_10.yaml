# Ten vehicles with distinct plates toward a low, narrow-angle camera above the
# near lane's edge (a plate-reading setting): every front plate reaches at least
# 90 px in some frames.  One speed for all, 1.3 s apart.
name: plates_10
description: >-
  Ten vehicles with distinct plates drive toward a low narrow-angle camera above
  the lane edge; each front plate is at least 90 px long in some frames.
seed: 10
duration_s: 16.0
camera:
  position: [30.0, -7.6, 3.2]
  look_at: [16.0, -5.25, 0.6]
  hfov_deg: 18.0
road: {kind: straight, lanes_per_direction: 2}
vehicles:
  - {type: sedan, plate_style: eu, trajectory: {route: straight, direction: east, lane: 1, from_m: -15.0, to_m: 45.0, speed_mps: 10.0, start_s: 0.0}}
  - {type: hatchback, plate_style: uk_rear, trajectory: {route: straight, direction: east, lane: 1, from_m: -15.0, to_m: 45.0, speed_mps: 10.0, start_s: 1.3}}
  - {type: suv, plate_style: us, trajectory: {route: straight, direction: east, lane: 1, from_m: -15.0, to_m: 45.0, speed_mps: 10.0, start_s: 2.6}}
  - {type: minivan, plate_style: kr, trajectory: {route: straight, direction: east, lane: 1, from_m: -15.0, to_m: 45.0, speed_mps: 10.0, start_s: 3.9}}
  - {type: van, plate_style: kr_commercial, trajectory: {route: straight, direction: east, lane: 1, from_m: -15.0, to_m: 45.0, speed_mps: 10.0, start_s: 5.2}}
  - {type: pickup, plate_style: black, trajectory: {route: straight, direction: east, lane: 1, from_m: -15.0, to_m: 45.0, speed_mps: 10.0, start_s: 6.5}}
  - {type: sedan, plate_style: eu, trajectory: {route: straight, direction: east, lane: 1, from_m: -15.0, to_m: 45.0, speed_mps: 10.0, start_s: 7.8}}
  - {type: suv, plate_style: us, trajectory: {route: straight, direction: east, lane: 1, from_m: -15.0, to_m: 45.0, speed_mps: 10.0, start_s: 9.1}}
  - {type: hatchback, plate_style: kr, trajectory: {route: straight, direction: east, lane: 1, from_m: -15.0, to_m: 45.0, speed_mps: 10.0, start_s: 10.4}}
  - {type: minivan, plate_style: eu, trajectory: {route: straight, direction: east, lane: 1, from_m: -15.0, to_m: 45.0, speed_mps: 10.0, start_s: 11.7}}

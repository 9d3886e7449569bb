# A right turn at the intersection, seen from a pole on the south-west corner:
# a sedan comes up from the south, stops at the stop line, turns right (east);
# an SUV goes straight through eastwards; a hatchback turns left from the west.
name: turning
description: >-
  At an intersection a sedan from the south stops, then turns right into the
  east-bound lanes; an SUV drives straight through; a hatchback turns left.
seed: 5
duration_s: 10.0
camera:
  position: [-16.0, -16.0, 9.0]
  look_at: [6.0, 2.0, 0.0]
  hfov_deg: 65.0
road: {kind: intersection, lanes_per_direction: 2, length_m: 160.0}
occluders:
  - kind: building
    position: [-24.0, 24.0]
    width_m: 14.0
    depth_m: 12.0
    height_m: 10.0
vehicles:
  - id: 1
    type: sedan
    color: yellow
    trajectory: {route: right_turn, from: south, stop_s: 1.5, approach_m: 30.0, exit_m: 60.0, speed_mps: 9.0}
  - id: 2
    type: suv
    color: black
    trajectory: {route: straight, direction: east, lane: 0, from_m: -60.0, to_m: 70.0, speed_mps: 12.0, start_s: 1.0}
  - id: 3
    type: hatchback
    color: green
    trajectory: {route: left_turn, from: west, approach_m: 45.0, exit_m: 50.0, speed_mps: 10.0, start_s: 4.5}

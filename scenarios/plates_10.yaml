# Ten vehicles with distinct plates drive toward a low, narrow-angle camera beside
# the near lane (a plate-reading setting), at 10 m/s, 2.3-3.4 s apart (the most
# behind the van, so that the pickup after it is not hidden).  The camera is 3.0 m up
# (above the van's 2.55 m roof), hfov 15 deg, looking 6.25 deg down along the lane, so
# that each vehicle is seen whole from its start 60 m away (the van, cut by the top
# border farther off, from ~37 m) until ~13 m.  Figures of the 640x480 render's ground
# truth: every vehicle whole (all 16 model vertices inside the image) in 133-135
# frames (the van 64), whole with its box clear of the border and unoccluded
# ("normal") in 107-133 frames (the van 55); every front plate reaches 92-99 px
# unhidden (its longer edge, wholly in the image); the Table I views of docs/plates.md
# are 60-63 and 86-92 px long.  30 s, 900 frames at 30 fps.  Vehicle 04 is given its
# colour (blue): the grey drawn for it was the asphalt's, and the blob detector saw only
# its windscreen (docs/plates.md §7).
name: plates_10
description: >-
  Ten vehicles with distinct plates drive toward a low narrow-angle camera beside
  the near lane; each is whole and unoccluded in at least 45 frames, and each front
  plate is at least 90 px long in some frames.
seed: 10
duration_s: 30.0
camera:
  position: [30.0, -7.6, 3.0]
  look_at: [3.0, -3.55, 0.0]
  hfov_deg: 15.0
road: {kind: straight, lanes_per_direction: 2}
vehicles:
  - {type: sedan, plate_style: eu, trajectory: {route: straight, direction: east, lane: 1, from_m: -30.0, to_m: 45.0, speed_mps: 10.0, start_s: 0.0}}
  - {type: hatchback, plate_style: uk_rear, trajectory: {route: straight, direction: east, lane: 1, from_m: -30.0, to_m: 45.0, speed_mps: 10.0, start_s: 2.3}}
  - {type: suv, plate_style: us, trajectory: {route: straight, direction: east, lane: 1, from_m: -30.0, to_m: 45.0, speed_mps: 10.0, start_s: 4.6}}
  - {type: minivan, color: blue, plate_style: kr, trajectory: {route: straight, direction: east, lane: 1, from_m: -30.0, to_m: 45.0, speed_mps: 10.0, start_s: 7.2}}
  - {type: van, plate_style: kr_commercial, trajectory: {route: straight, direction: east, lane: 1, from_m: -30.0, to_m: 45.0, speed_mps: 10.0, start_s: 9.7}}
  - {type: pickup, plate_style: black, trajectory: {route: straight, direction: east, lane: 1, from_m: -30.0, to_m: 45.0, speed_mps: 10.0, start_s: 13.1}}
  - {type: sedan, plate_style: eu, trajectory: {route: straight, direction: east, lane: 1, from_m: -30.0, to_m: 45.0, speed_mps: 10.0, start_s: 16.0}}
  - {type: suv, plate_style: us, trajectory: {route: straight, direction: east, lane: 1, from_m: -30.0, to_m: 45.0, speed_mps: 10.0, start_s: 18.5}}
  - {type: hatchback, plate_style: kr, trajectory: {route: straight, direction: east, lane: 1, from_m: -30.0, to_m: 45.0, speed_mps: 10.0, start_s: 21.2}}
  - {type: minivan, plate_style: eu, trajectory: {route: straight, direction: east, lane: 1, from_m: -30.0, to_m: 45.0, speed_mps: 10.0, start_s: 23.7}}

# The second paper's setting: a low roadside camera facing oncoming traffic; a
# road sign on the shoulder hides an approaching car, which reappears closer to
# the camera with its front plate readable (re-identification by plate).
name: sign_occlusion
description: >-
  An approaching car disappears completely behind a roadside direction sign and reappears closer to a
  low camera, its front plate readable; a second car passes in the other lane.
seed: 4
duration_s: 8.0
camera:
  position: [40.0, -9.5, 3.2]
  look_at: [20.0, -5.94, 0.99]
  hfov_deg: 17.0
road: {kind: straight, lanes_per_direction: 2}
occluders:
  - kind: sign  # a 1.2 × 0.9 m direction sign, its top 2.65 m up, 14 m ahead: hides the car completely
    position: [26.0, -7.83]
    yaw_deg: 90.0
    width_m: 1.2
    panel_height_m: 0.9
    height_m: 2.65
vehicles:
  - id: 1
    type: sedan
    color: dark_blue
    plate: RS-2013
    plate_style: eu
    trajectory: {route: straight, direction: east, lane: 1, from_m: -45.0, to_m: 36.0, speed_mps: 10.0, start_s: 0.2}
  - id: 2
    type: minivan
    color: grey
    trajectory: {route: straight, direction: east, lane: 0, from_m: -60.0, to_m: 99.0, speed_mps: 14.0, start_s: 2.0}

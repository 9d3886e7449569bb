# The second paper's setting: a low roadside camera facing oncoming traffic; a
# road sign on the shoulder hides an approaching car, which reappears closer to
# the camera with its front plate readable (re-identification by plate).
# The camera (3.2 m up, 2.5 m off the road's edge, a 17 deg lens) looks down the
# near lane; the sign's panel, 14 m ahead, hides the sedan where the sight lines
# through it meet the lane, 34-41 m away.  Measured at 640x480 (synth render):
# the sedan appears at frame 6 (start_s: not in frame 0, where it would leave a
# ghost in a background model), 85 m away, and is wholly in view and unhidden
# in frames 6-54 (1.6 s; its box 53x35 -> 66x48 px); the panel covers it from
# frame 55 (visible 0.96 at frame 60, 0.55 at 100, 0.05 at 130) and hides it
# wholly in frames 137-159 (0.77 s; its box would be 118-150 px long); it comes
# out 33 m away, partly hidden until frame 192, wholly in view from 193, its
# front plate growing to ~67 px before its box reaches the image's right edge
# (frame ~209).  The minivan in the other lane appears beside it (frame 6),
# overtakes it partly behind the sign (frames 37-110, visible down to 0.42) and
# leaves the image (frame 161) before the sedan comes out.  At 320x240 every
# length is half (plate ~33 px: too small for plate evidence).
name: sign_occlusion
description: >-
  An approaching car disappears completely behind a roadside direction sign and reappears closer to a
  low camera, its front plate readable; a second car overtakes it in the other lane.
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
    trajectory: {route: straight, direction: east, lane: 0, from_m: -50.0, to_m: 99.0, speed_mps: 14.0, start_s: 0.2}

# Two look-alikes (same type, preset shape, colour and plate style; different
# plates), seen by a low telephoto camera at the kerb (2.2 m up, below the
# bus's roof; 37 m down the road from where car 1 stops, turned to the far
# lane: nearly head-on, so car 1 is whole in the image with its plate at
# 85-93 px).  Figures of the 640x480 render (ground truth).  Car 1 comes in at
# 8 m/s through the left border (cut until frame 135), slows and stops at
# x = 11 m, whole and unoccluded in frames 136-202 (front plate 68-80 px); a
# bus passing in the near lane covers it from frame 203 and hides it
# completely in frames 251-360.  Car 2, identical but for its plate, enters
# the world hidden behind the bus (frame 279), 15 m behind car 1, and appears
# at frame 351 (12 m behind), 10 frames before car 1 (361), creeping up at
# 1.5 m/s: cut by the left border until frame 403, its plate behind car 1
# until frame 491 (normal from 501, plate 76-80 px).  The bus's rear edge
# uncovers car 1 sideways (the camera is below the bus's roof), so its plate
# is wholly in view from frame 373, before the car is 90 % visible (374); car 1
# drives off as it reappears: normal and whole in frames 374-451, plate
# 85-93 px (90 px from ~430), then it leaves through the right border.
# Plates are half as long at 320x240: render at 640x480 for plate evidence
# (docs/plates.md).
name: lookalike
description: >-
  A car stops and is hidden by a passing bus while an identical car with another plate pulls in behind;
  both reappear together -- only the plate tells them apart.
seed: 11
duration_s: 18.0
camera:
  position: [48.0, -7.6, 2.2]
  look_at: [11.15, -1.75, 0.5]
  hfov_deg: 6.3
road: {kind: straight, lanes_per_direction: 2}
vehicles:
  - id: 1
    type: sedan
    color: silver
    plate: KD-4821
    plate_style: eu
    trajectory:
      speed_mps: 8.0
      waypoints:
        - {direction: east, lane: 0, at_m: -30.0}
        - {direction: east, lane: 0, at_m: 4.0, speed_mps: 3.0}
        - {direction: east, lane: 0, at_m: 10.0, speed_mps: 1.5}
        - {direction: east, lane: 0, at_m: 11.0, stop_s: 4.2}
        - {direction: east, lane: 0, at_m: 14.0, speed_mps: 4.0}
        - {direction: east, lane: 0, at_m: 60.0}
  - id: 2
    type: sedan
    color: silver
    plate: MT-7395
    plate_style: eu
    trajectory:
      speed_mps: 1.5
      start_s: 9.3
      waypoints:
        - {x: -4.0, y: -1.75}
        - {x: 60.0, y: -1.75}
  - id: 3
    type: bus
    color: yellow
    trajectory: {route: straight, direction: east, lane: 1, from_m: -26.7, to_m: 90.0, speed_mps: 6.0}

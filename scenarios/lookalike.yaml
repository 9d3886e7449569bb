# Two look-alikes (same type, preset shape, colour and plate style; different
# plates), seen by a low narrow-angle camera at the kerb (plates_10's position,
# turned to the far lane).  Car 1 approaches slowly in the far lane, its front
# plate ~60-77 px long at 640x480, and stops; a bus passing in the near lane
# hides it completely.  Behind the bus car 2, identical but for its plate,
# pulls in at the far lane's near end (it enters the world there, hidden by the
# bus) and waits; as the bus moves on car 2 appears (frame ~282) three frames
# before car 1 reappears (~285, plate 77 px, growing to ~90 px before it
# leaves the image) -- two candidates for the one lost track, told apart by
# the plate (motion says "less likely" for car 2, which stands 8 m behind the
# spot car 1 was lost at).  Plates are about half as long at 320x240: render at
# 640x480 for plate evidence (docs/plates.md).
name: lookalike
description: >-
  A car stops and is hidden by a passing bus while an identical car with another plate pulls in behind;
  both reappear together -- only the plate tells them apart.
seed: 11
duration_s: 18.0
camera:
  position: [30.0, -7.6, 3.2]
  look_at: [18.0, -3.0, 0.6]
  hfov_deg: 15.0
road: {kind: straight, lanes_per_direction: 2}
vehicles:
  - id: 1
    type: sedan
    color: silver
    plate: KD-4821
    plate_style: eu
    trajectory:
      speed_mps: 2.0
      waypoints:
        - {direction: east, lane: 0, at_m: 0.0}
        - {direction: east, lane: 0, at_m: 14.0, stop_s: 4.0}
        - {direction: east, lane: 0, at_m: 45.0, speed_mps: 3.0}
  - id: 2
    type: sedan
    color: silver
    plate: MT-7395
    plate_style: eu
    trajectory:
      speed_mps: 2.0
      start_s: 7.6
      waypoints:
        - {direction: east, lane: 0, at_m: 5.0}
        - {direction: east, lane: 0, at_m: 6.0, stop_s: 4.0}
        - {direction: east, lane: 0, at_m: 45.0, speed_mps: 3.0}
  - id: 3
    type: bus
    color: yellow
    trajectory: {route: straight, direction: east, lane: 1, from_m: -25.0, to_m: 45.0, speed_mps: 6.0}

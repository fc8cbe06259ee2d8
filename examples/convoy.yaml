# A convoy: five robots 3 m apart (1 m between footprints) on one lane, all
# driving 60 m east and leaving the lane at its end, in the same order. They
# share the whole lane in the same direction, so every pair has a following
# zone with a headway band: each robot may follow the one ahead at a
# distance, and no robot can pass another. v in [0, 2] m/s, a in [-1.5, 1].
# Model: the real floor's (docs/model.md): the robots stand in line before
# they start (at_start: present) and drive off the lane at its end
# (at_goal: leave); the drift grows with the distance driven (noise:
# distance, sigma 0.1 m^(1/2)), so a robot that waits behind another keeps
# the error it had. (Parked 3 m apart at the end, they could not stay: after
# 60 m each has a drift of about 0.77 m, and two parked robots 1 m apart
# would be in contact with probability about 0.17, forever.)
version: 1
name: convoy
defaults:
  length: 2.0
  width: 1.0
  v_min: 0.0
  v_max: 2.0
  a_min: -1.5
  a_max: 1.0
  v_start: 0.0
  v_goal: null
  sigma: 0.1
  t_start: 0.0
  at_start: present
  at_goal: leave
  noise: distance
  speed_limits: []
  turn_speed: 1.0
  turn_angle: 30.0
safety:
  p_eps: 0.01
  cover: safe
  zones: geometric
robots:
- id: c1
  path: [[12.0, 0.0], [72.0, 0.0]]
- id: c2
  path: [[9.0, 0.0], [69.0, 0.0]]
- id: c3
  path: [[6.0, 0.0], [66.0, 0.0]]
- id: c4
  path: [[3.0, 0.0], [63.0, 0.0]]
- id: c5
  path: [[0.0, 0.0], [60.0, 0.0]]
obstacles: []

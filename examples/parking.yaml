# A robot parks at a crossing that another robot crosses later. 'a' drives
# 30 m east and parks at (30, 0); 'b' starts at t = 20 s, 30 m south of the
# crossing, and drives north through (30, 0).
# Model: the real floor's (docs/model.md): 'a' stays at its goal (at_goal:
# stay), so once parked it stands on b's path for ever. Alone it would park
# at 11.25 s; here it must hold back (it waits at its start, where it stands
# before it leaves: at_start: present) until b has cleared the crossing, and
# parks after that. Under the paper's model (at_goal: leave) 'a' would vanish
# on arrival and b would drive through the place where a stands. b's drift
# grows with the distance it drives (noise: distance, sigma 0.3 m^(1/2)).
# Give 'a' at_goal: leave to see the paper's answer.
version: 1
name: parking
defaults:
  length: 2.0
  width: 1.0
  v_min: 0.0
  v_max: 3.0
  a_min: -3.0
  a_max: 2.0
  v_start: 0.0
  v_goal: null
  sigma: 0.3
  t_start: 0.0
  at_start: present
  at_goal: stay
  noise: distance
  speed_limits: []
  turn_speed: 1.0
  turn_angle: 30.0
safety:
  p_eps: 0.01
  cover: safe
  zones: geometric
robots:
- id: a
  path: [[0.0, 0.0], [30.0, 0.0]]
- id: b
  path: [[30.0, -30.0], [30.0, 30.0]]
  t_start: 20.0
obstacles: []

# Two robots crossing at right angles at (30, 30), the middle of both paths,
# and a known obstacle on r1's path (p in [40, 43] m during t in [8, 15] s),
# past the crossing: how r1 deals with the obstacle changes when it can take
# the crossing, and so what r2 has to do.
# Model: the real floor's defaults (docs/model.md): both robots stand at their
# start and park at their goal (r1 at (60, 30), r2 at (30, 0), away from the
# other's path), and their drift grows with the distance driven (noise:
# distance, sigma 0.1 m^(1/2)), so waiting for the obstacle costs no extra
# margin.
version: 1
name: obstacle_crossing
defaults:
  length: 2.0
  width: 1.0
  v_min: 0.0
  v_max: 3.0
  a_min: -3.0
  a_max: 2.0
  v_goal: null
  sigma: 0.1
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
horizon: 300.0
robots:
- id: r1
  path: [[0.0, 30.0], [60.0, 30.0]]
  v_start: 0.0
- id: r2
  path: [[30.0, 60.0], [30.0, 0.0]]
  v_start: 1.5
obstacles:
- robot: r1
  p: [40.0, 43.0]
  t: [8.0, 15.0]

# An area of the floor closed from t = 15 s until further notice (t ends at
# .inf): the square x in [25, 35], y in [-5, 5], given in the floor's frame.
# 'r1' drives along y = 0 right through it, so it must be past the square
# (its footprint clear of it) before 15 s, widened by its noise, or it can
# never pass; 'r2' crosses r1's lane at x = 10, before the square, and can
# hold r1 up. 'r3' drives along y = 20 and never meets the square. The
# polygon becomes one path-time box per robot whose footprint can touch it
# (here r1's p in [24, 36] m from 15 s on).
# Model: the real floor's defaults (docs/model.md): present at the start,
# parked at the goal, drift growing with the distance driven (noise:
# distance, sigma 0.1 m^(1/2)).
version: 1
name: closed_area
defaults:
  length: 2.0
  width: 1.0
  v_min: 0.0
  v_max: 3.0
  a_min: -3.0
  a_max: 2.0
  v_start: 0.0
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
robots:
- id: r1
  path: [[0.0, 0.0], [60.0, 0.0]]
- id: r2
  path: [[10.0, -20.0], [10.0, 20.0]]
  v_start: 1.0
- id: r3
  path: [[0.0, 20.0], [60.0, 20.0]]
obstacles:
- polygon: [[25.0, -5.0], [35.0, -5.0], [35.0, 5.0], [25.0, 5.0]]
  t: [15.0, .inf]

# A speed limit on a stretch, and a turn. 'r1' drives 40 m east, turns left
# at (40, 0) and drives 30 m north; between p = 10 and 25 m (a pedestrian
# crossing, say) it may drive at most 1 m/s, and around the corner the turn
# speed applies: 1 m/s over one footprint length (2 m) centred on it, since
# it turns by 90 degrees, more than turn_angle. 'r2' crosses the slow
# stretch from the south at x = 20 (r1's p = 20), so the slower r1 holds it
# up there longer.
# Model: the real floor's defaults (docs/model.md): present at the start,
# parked at the goal, drift growing with the distance driven (noise:
# distance, sigma 0.1 m^(1/2)).
version: 1
name: slow_zone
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
  path: [[0.0, 0.0], [40.0, 0.0], [40.0, 30.0]]
  speed_limits:
  - {p: [10.0, 25.0], v_max: 1.0}
- id: r2
  path: [[20.0, -20.0], [20.0, 20.0]]
obstacles: []

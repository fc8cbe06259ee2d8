# Two lanes that merge and split again: 'ramp' joins 'main' at (20, 0), shares
# its lane up to (40, 0), then leaves. Their swept areas overlap in one long
# piece (the approach, the shared 20 m and the split), so the pair has one long
# zone; the paper's zone model falls back to it, having no single crossing
# point. 'cross' drives north through (30, 0), in the middle of the shared
# stretch, meeting both.
# Model: the real floor's defaults (docs/model.md): present at the start,
# parked at the goal, drift growing with the distance driven (noise: distance,
# sigma 0.1 m^(1/2)); 'ramp' turns by 39 degrees where it joins and by 45 where
# it leaves, so it slows to the 1 m/s turn speed there. The shared stretch is a
# following zone: 'ramp' may follow 'main' at a distance.
version: 1
name: merge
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
robots:
- id: main
  path: [[0.0, 0.0], [70.0, 0.0]]
  v_start: 2.0
- id: ramp
  path: [[0.0, 16.0], [20.0, 0.0], [40.0, 0.0], [56.0, 16.0]]
  v_start: 1.0
- id: cross
  path: [[30.0, -20.0], [30.0, 20.0]]
  v_start: 0.0
obstacles: []

# Crossings at angles other than 90 degrees. 'east' drives along y = 0;
# 'diag45' crosses it at 45 degrees at (20, 0) and 'shallow20' at 20 degrees at
# (40, 0); 'corner' comes down x = 30, crossing 'diag45' at (30, 10), turns
# left at (30, 6) (a 90 degree corner) and crosses 'shallow20' at 20 degrees
# near (56.5, 6) on its second leg. Geometric
# zones: half-width l/2 + (w/2)/sin(theta) + (w/2)/tan(theta), i.e. 2.21 m at
# 45 degrees and 3.84 m at 20 degrees for 2 m x 1 m robots.
# Model: the real floor's defaults (docs/model.md): every robot stands at its
# start before it leaves and parks at its goal, its drift grows with the
# distance it drives (noise: distance, sigma 0.1 m^(1/2): 0.45 m after 20 m),
# and 'corner' slows to the 1 m/s turn speed over 2 m around its corner. The
# file is about geometry, and these are the settings a real floor would have.
version: 1
name: angled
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
- id: east
  path: [[0.0, 0.0], [60.0, 0.0]]
  v_start: 1.0
- id: diag45
  path: [[2.3223, -17.6777], [37.6777, 17.6777]]
  v_start: 0.0
- id: shallow20
  path: [[11.8092, -10.2606], [68.1908, 10.2606]]
  v_start: 2.0
- id: corner
  path: [[30.0, 22.0], [30.0, 6.0], [70.0, 6.0]]
  v_start: 0.5
obstacles: []

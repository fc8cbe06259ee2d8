# A merge where robots queue: two robots on the main lane (y = 0) and two on
# a ramp that joins it at (20, 0) at 37 degrees; all four drive on to the end
# of the lane at (60, 0), where they leave the floor (onto a lift, say). On
# the merged 40 m they follow one another, so at the merge they must take
# turns: whoever comes second waits, and the others queue behind it.
# Model: present at the start (the queue stands there before it moves:
# at_start: present), gone at the end of the lane (at_goal: leave, since all
# four leave at the same point), drift growing with the distance driven
# (noise: distance, sigma 0.1 m^(1/2)); the ramp robots slow to the 1 m/s
# turn speed over 2 m around the merge point (turn_speed 1.0, turn_angle 30).
version: 1
name: merge_queue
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
- id: m1
  path: [[0.0, 0.0], [60.0, 0.0]]
- id: m2
  path: [[-4.0, 0.0], [60.0, 0.0]]
- id: q1
  path: [[0.0, 15.0], [20.0, 0.0], [60.0, 0.0]]
- id: q2
  path: [[-3.2, 17.4], [0.0, 15.0], [20.0, 0.0], [60.0, 0.0]]
obstacles: []

# One robot on a 70 m lane and one known obstacle occupying p in [20, 23] m
# during t in [5, 12] s. Even at full acceleration the robot is only at
# p = 12.75 m at t = 5 s, so it cannot pass before the obstacle: it must hold
# back and pass after it (p(12) <= 20 m, less the noise margin for sigma 0.2).
# Model: the paper's (Section 4.3, eq. 4-8), since this is its known-obstacle
# case: the robot appears at its start and drives off at its goal, its drift
# grows with the elapsed time (noise: time, sigma 0.2 m/sqrt(s)), also while
# it waits for the obstacle, which is what widens the box.
version: 1
name: single_obstacle
defaults:
  length: 2.0
  width: 1.0
  v_min: 0.0
  v_max: 3.0
  a_min: -3.0
  a_max: 2.0
  v_start: 0.0
  v_goal: null
  sigma: 0.2
  t_start: 0.0
  at_start: absent
  at_goal: leave
  noise: time
  speed_limits: []
  turn_speed: null
  turn_angle: 30.0
safety:
  p_eps: 0.01
  cover: safe
  zones: geometric
horizon: 300.0
robots:
- id: r1
  path: [[0.0, 0.0], [70.0, 0.0]]
obstacles:
- robot: r1
  p: [20.0, 23.0]
  t: [5.0, 12.0]

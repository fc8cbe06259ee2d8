version: 1
name: warehouse-4x3-2lane-n8-s0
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
  at_start: station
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
- id: r1
  path: [[4.0, 15.25], [8.75, 15.25], [8.75, 20.0]]
- id: r2
  path: [[0.0, 7.25], [16.75, 7.25], [16.75, 24.0]]
- id: r3
  path: [[0.0, -0.75], [8.75, -0.75], [8.75, 4.0]]
- id: r4
  path: [[16.75, 4.0], [16.75, 24.75], [8.0, 24.75]]
- id: r5
  path: [[4.0, -0.75], [8.75, -0.75], [8.75, 8.75], [4.0, 8.75]]
- id: r6
  path: [[16.0, 24.75], [7.25, 24.75], [7.25, 12.0]]
- id: r7
  path: [[8.75, 0.0], [8.75, 8.0]]
- id: r8
  path: [[0.75, 12.0], [0.75, 15.25], [12.0, 15.25]]
obstacles: []
roadmap:
  nodes:
    r0c0: [0.0, 0.0]
    r0c0e: [4.0, 0.0]
    r0c0n: [0.0, 4.0]
    r0c1: [8.0, 0.0]
    r0c1e: [12.0, 0.0]
    r0c1n: [8.0, 4.0]
    r0c2: [16.0, 0.0]
    r0c2n: [16.0, 4.0]
    r1c0: [0.0, 8.0]
    r1c0e: [4.0, 8.0]
    r1c0n: [0.0, 12.0]
    r1c1: [8.0, 8.0]
    r1c1e: [12.0, 8.0]
    r1c1n: [8.0, 12.0]
    r1c2: [16.0, 8.0]
    r1c2n: [16.0, 12.0]
    r2c0: [0.0, 16.0]
    r2c0e: [4.0, 16.0]
    r2c0n: [0.0, 20.0]
    r2c1: [8.0, 16.0]
    r2c1e: [12.0, 16.0]
    r2c1n: [8.0, 20.0]
    r2c2: [16.0, 16.0]
    r2c2n: [16.0, 20.0]
    r3c0: [0.0, 24.0]
    r3c0e: [4.0, 24.0]
    r3c1: [8.0, 24.0]
    r3c1e: [12.0, 24.0]
    r3c2: [16.0, 24.0]
  edges: [[r0c0, r0c0e], [r0c0e, r0c1], [r0c0, r0c0n], [r0c0n, r1c0], [r0c1, r0c1e], [r0c1e, r0c2], [
      r0c1, r0c1n], [r0c1n, r1c1], [r0c2, r0c2n], [r0c2n, r1c2], [r1c0, r1c0e], [r1c0e, r1c1], [r1c0,
      r1c0n], [r1c0n, r2c0], [r1c1, r1c1e], [r1c1e, r1c2], [r1c1, r1c1n], [r1c1n, r2c1], [r1c2, r1c2n],
    [r1c2n, r2c2], [r2c0, r2c0e], [r2c0e, r2c1], [r2c0, r2c0n], [r2c0n, r3c0], [r2c1, r2c1e], [r2c1e,
      r2c2], [r2c1, r2c1n], [r2c1n, r3c1], [r2c2, r2c2n], [r2c2n, r3c2], [r3c0, r3c0e], [r3c0e, r3c1],
    [r3c1, r3c1e], [r3c1e, r3c2]]
  lanes: 2
  lane_offset: 0.75

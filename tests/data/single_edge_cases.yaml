# Hard edge cases of the single-robot planner, with answers worked out by hand.
#
# Each case: name, length (m), limits {v_min, v_max, a_min, a_max}, v_start
# (number or [lo, hi]), v_goal ([lo, hi] or null = any), t_start (default 0),
# boxes [[t_lo, t_hi, p_lo, p_hi], ...] (open boxes in the path-time plane;
# .inf allowed), horizon (latest arrival time, s; default null = none), and
# expected: the earliest arrival time (s) or "infeasible".
#
# Unless a case says otherwise the limits are v_min 0, v_max 2, a_min -1,
# a_max 1 ("unit limits"). Free motion from rest under them: 2 s and 2 m to
# reach v_max, so p(t) = t^2/2 for t <= 2 and 2 + 2 (t - 2) after; 10 m takes 6 s.
#
# Boxes are read on the robot's own span [t_start, arrival] (see
# tests/reference/feasibility.py), as for a robot that leaves at its goal and
# appears at its start (the defaults). Optional keys: at_goal (leave | stay),
# at_start (absent | present) and speed_limits [[p_lo, p_hi, v_max], ...]
# (docs/model.md); a robot that stays brakes to rest and stands at its goal
# from its arrival on.

defaults:
  limits: {v_min: 0.0, v_max: 2.0, a_min: -1.0, a_max: 1.0}
  v_start: 0.0
  v_goal: null
  t_start: 0.0
  horizon: null

cases:
  - name: free_from_rest
    # 2 s accelerating (2 m), 8 m at 2 m/s (4 s).
    length: 10.0
    boxes: []
    expected: 6.0

  - name: free_stop_at_goal
    # accelerate 2 s (2 m), cruise 6 m (3 s), brake 2 s (2 m).
    length: 10.0
    v_goal: [0.0, 0.0]
    boxes: []
    expected: 7.0

  - name: short_path_triangle_profile
    # v_max never reached: accelerate 0.5 m to v = 1 (1 s), brake 0.5 m (1 s).
    length: 1.0
    v_goal: [0.0, 0.0]
    boxes: []
    expected: 2.0

  - name: start_speed_interval_takes_top
    # start at 2 m/s (the top of the interval) and cruise 10 m.
    length: 10.0
    v_start: [0.0, 2.0]
    boxes: []
    expected: 5.0

  - name: start_speed_interval_limited_by_braking
    # stopping within 1 m allows v0 <= sqrt(2 * 1 * 1); from v0 = sqrt(2) brake
    # the whole way: t = sqrt(2) / 1.
    length: 1.0
    v_start: [1.0, 2.0]
    v_goal: [0.0, 0.0]
    boxes: []
    expected: 1.4142135623730951

  - name: start_too_fast_to_stop
    # from 2 m/s stopping needs 2 m > 1 m.
    length: 1.0
    v_start: 2.0
    v_goal: [0.0, 0.0]
    boxes: []
    expected: infeasible

  - name: goal_speed_unreachable
    # from rest over 1 m the top speed is sqrt(2) < 2.
    length: 1.0
    v_goal: [2.0, 2.0]
    boxes: []
    expected: infeasible

  - name: goal_speed_interval
    # accelerate 2 s (2 m), cruise 6.5 m (3.25 s), brake 2 -> 1 m/s (1 s, 1.5 m).
    length: 10.0
    v_goal: [0.5, 1.0]
    boxes: []
    expected: 6.25

  - name: box_at_start_touching_from_below
    # (0,3)x(0,1) is open: p = 0 is on its edge, so waiting at p = 0 until t = 3
    # is allowed (after: p(3) <= 0); then 6 s of free motion.
    length: 10.0
    boxes: [[0.0, 3.0, 0.0, 1.0]]
    expected: 9.0

  - name: box_covers_start
    # p = 0 lies strictly inside (0,3)x(-0.5,1) right after the start.
    length: 10.0
    boxes: [[0.0, 3.0, -0.5, 1.0]]
    expected: infeasible

  - name: touching_upper_left_corner
    # the free motion has p(4) = 6 exactly: before holds with equality.
    length: 10.0
    boxes: [[4.0, 10.0, 2.0, 6.0]]
    expected: 6.0

  - name: touching_lower_right_corner
    # the free motion has p(4) = 6 exactly: after holds with equality.
    length: 10.0
    boxes: [[1.0, 4.0, 6.0, 8.0]]
    expected: 6.0

  - name: before_needs_full_acceleration
    # p(2) >= 2 only at full acceleration from rest, which is the free motion.
    length: 10.0
    boxes: [[2.0, 10.0, -1.0, 2.0]]
    expected: 6.0

  - name: pass_corner_at_top_speed
    # after (2,8)x(1,10): p(8) <= 1. Best: reach p = 1 at t = 8 with the most
    # speed, accelerating from rest over the last metre: v = sqrt(2). Then
    # accelerate to 2 ((2 - sqrt 2) s, 1 m) and cruise 8 m (4 s):
    # 8 + 2 - sqrt(2) + 4 = 14 - sqrt(2).
    length: 10.0
    boxes: [[2.0, 8.0, 1.0, 10.0]]
    expected: 12.585786437626904

  - name: forced_stop_and_wait
    # before (1,3)x(-1,0.5) needs p(1) >= 0.5: full acceleration, v(1) = 1.
    # after (2,8)x(1,10) needs p <= 1 until t = 8: braking from 1 m/s takes
    # 0.5 m, so the robot stops exactly at p = 1 at t = 2 and waits at v = 0
    # until t = 8; then 9 m from rest: 2 s + 3.5 s.
    length: 10.0
    boxes: [[1.0, 3.0, -1.0, 0.5], [2.0, 8.0, 1.0, 10.0]]
    expected: 13.5

  - name: vmin_positive_cannot_wait
    # v >= 1 gives p(5) >= 5 > 3, and p(1) <= 2 < 6: neither after nor before.
    length: 10.0
    limits: {v_min: 1.0, v_max: 2.0, a_min: -1.0, a_max: 1.0}
    v_start: 1.0
    boxes: [[1.0, 5.0, 3.0, 6.0]]
    expected: infeasible

  - name: vmin_positive_forced_before
    # with v >= 1 "after" needs p(20) <= 2, impossible; "before" p(3) >= 4 holds
    # on the free motion (from 1 m/s: 1 s and 1.5 m to 2 m/s, p(3) = 5.5), so
    # the answer is the free one: 1 s + 8.5 m / 2 = 5.25.
    length: 10.0
    limits: {v_min: 1.0, v_max: 2.0, a_min: -1.0, a_max: 1.0}
    v_start: 1.0
    boxes: [[3.0, 20.0, 2.0, 4.0]]
    expected: 5.25

  - name: vmin_positive_slow_then_fast
    # after (1,5)x(3,6): p(5) <= 3 with v >= 0.5. Cruise at 0.5, then full
    # acceleration for s seconds: p(5) = 2.5 + s^2/2 = 3 gives s = 1 and
    # v(5) = 1.5. Then 0.5 s to 2 m/s (0.875 m), 6.125 m at 2 m/s (3.0625 s).
    length: 10.0
    limits: {v_min: 0.5, v_max: 2.0, a_min: -1.0, a_max: 1.0}
    v_start: 0.5
    boxes: [[1.0, 5.0, 3.0, 6.0]]
    expected: 8.5625

  - name: zero_width_channel
    # after (0,4)x(3,20): p(4) <= 3; before (5,20)x(-1,5): p(5) >= 5. Covering
    # 2 m in 1 s needs v = 2 throughout, so the robot passes (4,3) at 2 m/s
    # (start at 1.5 s: 2 s accelerating, 0.5 s cruising) and then cruises:
    # 4 + 7 m / 2 = 7.5.
    length: 10.0
    boxes: [[0.0, 4.0, 3.0, 20.0], [5.0, 20.0, -1.0, 5.0]]
    expected: 7.5

  - name: channel_too_narrow
    # as above but p(5) >= 5.01 > 3 + 2 * 1.
    length: 10.0
    boxes: [[0.0, 4.0, 3.0, 20.0], [5.0, 20.0, -1.0, 5.01]]
    expected: infeasible

  - name: stacked_boxes_gap_forces_stop
    # same window (3,6): before the lower box needs p(3) >= 4 (exactly full
    # acceleration, v(3) = 2); after the upper box needs p(6) <= 6. Braking from
    # 2 m/s takes exactly those 2 m, so the robot stops at p = 6 at t = 5 and
    # waits; then 4 m from rest: 2 s + 1 s. Passing after the lower box
    # (waiting at p = 0 until t = 6) would take until t = 12.
    length: 10.0
    boxes: [[3.0, 6.0, 0.0, 4.0], [3.0, 6.0, 6.0, 10.0]]
    expected: 9.0

  - name: box_straddling_goal
    # (0,9)x(8,12): p <= 8 until t = 9. The most speed at (9,8) is 2 m/s (start
    # at t = 4: 2 s, 2 m accelerating, 6 m cruising); then 2 m in 1 s.
    length: 10.0
    boxes: [[0.0, 9.0, 8.0, 12.0]]
    expected: 10.0

  - name: box_starts_at_arrival
    # the free motion arrives at t = 6 = t_lo, at p = 10 = p_hi: before holds
    # with equality, whatever happens after arrival.
    length: 10.0
    boxes: [[6.0, 8.0, 9.0, 10.0]]
    expected: 6.0

  - name: late_start_box_already_active
    # t_start = 5, (0,7)x(0.5,3): p(7) <= 0.5. Reach p = 0.5 at t = 7 with
    # v = 1 (1 s of full acceleration), then 1 s to 2 m/s (1.5 m) and 8 m at
    # 2 m/s: 7 + 1 + 4 = 12.
    length: 10.0
    t_start: 5.0
    boxes: [[0.0, 7.0, 0.5, 3.0]]
    expected: 12.0

  - name: box_over_before_start
    # (0,4)x(0,10) has ended when the robot starts at t = 5.
    length: 10.0
    t_start: 5.0
    boxes: [[0.0, 4.0, 0.0, 10.0]]
    expected: 11.0

  - name: empty_boxes_are_ignored
    # zero duration and zero height: open boxes with no interior.
    length: 10.0
    boxes: [[2.0, 2.0, 0.0, 10.0], [1.0, 9.0, 3.0, 3.0]]
    expected: 6.0

  - name: box_beyond_goal_is_ignored
    # p_lo = 10 = length: the robot is never strictly inside.
    length: 10.0
    boxes: [[0.0, 30.0, 10.0, 12.0]]
    expected: 6.0

  - name: endless_box_passed_before_touching
    # (4,inf)x(-1,6) never ends, so only before works: p(4) >= 6, which the
    # free motion meets with equality.
    length: 10.0
    boxes: [[4.0, .inf, -1.0, 6.0]]
    expected: 6.0

  - name: endless_box_blocks
    # (2,inf)x(3,4): p(2) <= 2 < 4, and it never ends.
    length: 10.0
    boxes: [[2.0, .inf, 3.0, 4.0]]
    expected: infeasible

  - name: horizon_equal_to_optimum
    # the free motion arrives at exactly the horizon.
    length: 10.0
    horizon: 6.0
    boxes: []
    expected: 6.0

  - name: horizon_just_short
    length: 10.0
    horizon: 5.99
    boxes: []
    expected: infeasible

  - name: horizon_forbids_waiting_out_a_box
    # as pass_corner_at_top_speed (optimum 14 - sqrt 2 = 12.59) and "before" is
    # impossible, so a horizon of 12.5 leaves nothing.
    length: 10.0
    horizon: 12.5
    boxes: [[2.0, 8.0, 1.0, 10.0]]
    expected: infeasible

  - name: horizon_with_late_start
    # the horizon is an absolute time: start at 5, free arrival at 11.
    length: 10.0
    t_start: 5.0
    horizon: 11.0
    boxes: []
    expected: 11.0

  # ---- presence (docs/model.md section 2)

  - name: stay_waits_until_goal_is_free
    # (0,9)x(9.5,10.5) covers the goal: a parked robot must be at p <= 9.5 at
    # t = 9, at most at 1 m/s to stop within the last 0.5 m (sqrt(2 * 1 * 0.5)),
    # which it can: then 1 s of braking.
    length: 10.0
    at_goal: stay
    boxes: [[0.0, 9.0, 9.5, 10.5]]
    expected: 10.0

  - name: leave_passes_the_same_box_at_speed
    # the robot that leaves only needs p(9) <= 9.5 (the box is clipped to the
    # path): 2 m/s there, then 0.5 m in 0.25 s.
    length: 10.0
    boxes: [[0.0, 9.0, 9.5, 10.5]]
    expected: 9.25

  - name: stay_box_after_free_arrival
    # the free stop arrives at 7 s, but parked at p = 10 it would be inside
    # (10,12)x(9,11): it must be at p <= 9 at t = 12, at most at sqrt(2) m/s to
    # stop within 1 m: 12 + sqrt(2).
    length: 10.0
    at_goal: stay
    boxes: [[10.0, 12.0, 9.0, 11.0]]
    expected: 13.414213562373096

  - name: leave_ignores_box_after_arrival
    # the same box begins after a robot that leaves has gone: the free stop.
    length: 10.0
    v_goal: [0.0, 0.0]
    boxes: [[10.0, 12.0, 9.0, 11.0]]
    expected: 7.0

  - name: stay_goal_blocked_forever
    length: 10.0
    at_goal: stay
    boxes: [[20.0, .inf, 9.0, 11.0]]
    expected: infeasible

  - name: present_inside_box_before_start
    # standing at p = 0 before t_start = 5, inside (0,4)x(-1,1).
    length: 10.0
    t_start: 5.0
    at_start: present
    boxes: [[0.0, 4.0, -1.0, 1.0]]
    expected: infeasible

  - name: absent_before_start_ignores_box
    # the same box, the robot not there yet: free motion from t = 5.
    length: 10.0
    t_start: 5.0
    boxes: [[0.0, 4.0, -1.0, 1.0]]
    expected: 11.0

  # ---- speed limits (docs/model.md section 5)

  - name: slow_zone_on_free_motion
    # 1 m/s on [3, 6]: from rest x = v^2 = 2p meets the braking ramp into the
    # zone, 1 + 2 (3 - p), at p = 1.75 (v = sqrt(3.5) < 2): up sqrt(3.5) s, down
    # to 1 m/s (sqrt(3.5) - 1 s), 3 m at 1 m/s, up to 2 m/s (1 s, 1.5 m), 2.5 m
    # at 2 m/s: 2 sqrt(3.5) - 1 + 3 + 1 + 1.25.
    length: 10.0
    speed_limits: [[3.0, 6.0, 1.0]]
    boxes: []
    expected: 7.991657386773942

  - name: slow_zone_at_goal_stay
    # 1 m/s on [8, 10] and a stop: up (2 s, 2 m), cruise to 6.5 (2.25 s), down
    # to 1 m/s (1 s, 1.5 m), 1.5 m at 1 m/s, then 1 s braking over the last 0.5 m.
    length: 10.0
    at_goal: stay
    speed_limits: [[8.0, 10.0, 1.0]]
    boxes: []
    expected: 7.75

  - name: slow_zone_with_box_inside
    # as slow_zone_on_free_motion, but (3.5, 5) x (3.5, 4.5) lies in the zone:
    # at 1 m/s the robot is at p = 3.76 at t = 3.5, and before (p(3.5) >= 4.5)
    # is out of reach, so after: p(5) <= 3.5 at 1 m/s, 2.5 m to the zone's end,
    # 1 s up to 2 m/s, 2.5 m at 2 m/s.
    length: 10.0
    speed_limits: [[3.0, 6.0, 1.0]]
    boxes: [[3.5, 5.0, 3.5, 4.5]]
    expected: 9.75

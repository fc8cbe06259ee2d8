# A depot on a hand-written roadmap (docs/formats.md, "Roadmaps and routes").
#
#   dock_a ---> north ---> dock_b        one lane, one-way (a ring to the docks)
#     ^           ||          |
#     |           ||  1.5 m/s v
#   west ====== centre ====== east       two lanes (one per direction, right-hand traffic)
#
# Robots give a route (node ids) or a start and a goal (routed by the shortest
# route); r5 gives a plain path that crosses the main road off the roadmap.
# Every path is computed once, when the file is read: `pvtplan plan` plans
# the polylines, and figures draw the roadmap's lanes under them.
version: 1
name: roadmap
defaults: {sigma: 0.1, at_start: absent, at_goal: leave}   # robots come and go through the depot's gates
safety: {p_eps: 0.01}
roadmap:
  nodes:
    west: [0, 0]
    centre: [20, 0]
    east: [40, 0]
    north: [20, 20]
    dock_a: [0, 20]
    dock_b: [40, 20]
  edges:
    - [west, centre, {lanes: 2}]
    - [centre, east, {lanes: 2}]
    - [centre, north, {lanes: 2, speed: 1.5}]
    - [west, dock_a, {one_way: true}]
    - [dock_a, north, {one_way: true}]
    - [north, dock_b, {one_way: true}]
    - [dock_b, east, {one_way: true}]
robots:
  - {id: r1, route: [west, centre, east]}
  - {id: r2, route: [east, centre, north]}
  - {id: r3, start: dock_a, goal: east}     # 60 m either way; the ring turns once, the road twice
  - {id: r4, start: north, goal: west}      # the ring is one-way: back down the spur
  - {id: r5, path: [[10, -10], [10, 10]]}

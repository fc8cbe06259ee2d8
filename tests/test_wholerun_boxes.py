"""The follower's boxes (risk.follower_box) for a robot that starts inside
the zone: it may pass before the other robot arrives (found on a warehouse
where two robots each start in the other's path; with only the 'after' side
the pair had no order in whole-run mode though the fleet was solvable)."""

from __future__ import annotations

import pytest

from pvtplan import Limits
from pvtplan.errors import Infeasible
from pvtplan.risk import RobotModel, follower_box, zone_whole_run
from pvtplan.simulate import wilson
from pvtplan.single import plan_motion

from test_wholerun import mc_pair

LIM = Limits(v_min=0.0, v_max=3.0, a_min=-3.0, a_max=2.0)
DIST = RobotModel("distance", "absent", "leave")


@pytest.mark.parametrize("sigma,share", [(0.1, 4e-4), (0.3, 1e-3)])
def test_a_robot_starting_in_the_zone_may_leave_it_before_the_other_arrives(sigma: float, share: float) -> None:
    # i drives 40 m and reaches its zone [31.2, 33.2] after about 11 s; j starts inside its zone [-0.75, 2.25]
    tr_i = plan_motion(40.0, LIM, [])
    zone_i, zone_j = (31.2, 33.2), (-0.75, 2.25)
    cert = follower_box(tr_i, sigma, zone_i, zone_j, sigma, 0.0, 50.0, LIM.v_max, share, model_i=DIST,
                        model_j=DIST)
    assert cert.before <= share, "passing before i arrives is certified"
    assert all(b.t_lo > 0.0 for b in cert.boxes if b.p_lo <= 0.0 <= b.p_hi), "j's start at t = 0 is free"
    j = plan_motion(50.0, LIM, list(cert.boxes))  # it may drive off at once
    assert j.arrival_time == pytest.approx(plan_motion(50.0, LIM, []).arrival_time)
    bound = cert.bound_for(j)
    assert bound is not None and bound <= share
    real = zone_whole_run(tr_i, sigma, zone_i, j, sigma, zone_j, model_a=DIST, model_b=DIST).bound
    assert real <= share * (1 + 1e-9)
    k, n = mc_pair(tr_i, sigma, DIST, zone_i, j, sigma, DIST, zone_j, 4000, seed=3)
    assert wilson(k, n, 0.95)[0] <= share


def test_a_robot_starting_in_the_zone_cannot_wait_there() -> None:
    # i arrives at once (its zone is 1 m ahead): j, standing in its zone, must let it pass...
    tr_i = plan_motion(40.0, LIM, [])
    cert = follower_box(tr_i, 0.1, (1.0, 3.0), (-0.75, 2.25), 0.1, 0.0, 50.0, LIM.v_max, 1e-3, model_i=DIST,
                        model_j=DIST)
    # ...which it cannot from inside (no 'after' side), and it cannot get clear
    # of the zone before i arrives (t ~ 1 s): no motion passes the boxes
    assert cert.after == 1.0 and cert.before <= 1e-3
    with pytest.raises(Infeasible):
        plan_motion(50.0, LIM, list(cert.boxes))

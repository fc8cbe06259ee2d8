"""Core data: Trajectory evaluation and its before/after conventions."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from pvtplan import InvalidInput, Segment, Trajectory


def test_at_matches_segment_ends_and_is_vectorised() -> None:
    tr = Trajectory((Segment(0.0, 0.0, 0.0, 2.0, 1.5), Segment(1.5, 2.25, 3.0, 0.0, 2.0)))
    p, v, a = tr.at(np.array([0.0, 0.75, 1.5, 2.5, 3.5]))
    assert p == pytest.approx([0.0, 0.5625, 2.25, 5.25, 8.25])
    assert v == pytest.approx([0.0, 1.5, 3.0, 3.0, 3.0])
    assert tr.arrival_time == 3.5 and tr.path_length == pytest.approx(8.25)
    assert tr.at(2.0)[0].shape == ()


def test_before_start_and_after_arrival() -> None:
    waits = Trajectory((Segment(1.0, 0.0, 0.0, 1.0, 2.0),))
    moves = Trajectory((Segment(1.0, 0.0, 1.0, -0.5, 2.0),))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no inf * 0 anywhere
        p, v, a = waits.at([-math.inf, 0.0, 5.0, math.inf])
        assert list(p) == [0.0, 0.0, 2.0 + 2.0 * 2.0, math.inf]
        assert list(v) == [0.0, 0.0, 2.0, 2.0] and list(a) == [0.0, 0.0, 0.0, 0.0]
        p, v, _ = moves.at([-math.inf, 0.0, 3.0, math.inf])
        # comes in at its start speed; stops at the goal (arrival speed 0) and stays
        assert list(p) == [-math.inf, -1.0, 1.0, 1.0]
        assert list(v) == [1.0, 1.0, 0.0, 0.0]


def test_empty_trajectory_is_rejected() -> None:
    with pytest.raises(InvalidInput, match="at least one segment"):
        Trajectory(())

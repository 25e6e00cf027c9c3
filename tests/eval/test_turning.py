"""The turn response: a moving character aimed at points at set bearings."""

import math

import pytest

from padl.eval.turning import turn_radius_m, turn_response


def test_the_turn_a_bearing_asks_for():
    assert turn_radius_m(3.0, 30.0) == pytest.approx(3.0)
    assert turn_radius_m(3.0, -90.0) == pytest.approx(1.5) == turn_radius_m(3.0, 90.0)
    assert turn_radius_m(3.0, 0.0) == math.inf


def test_the_shipped_location_policy_reaches_a_point_ahead_and_one_a_gentle_turn_off():
    from padl.control.play import default_policies_dir

    rows = turn_response(default_policies_dir(), "location", bearings_deg=(0, -15, 150), seconds=3.0)
    assert [r["bearing_deg"] for r in rows] == [0.0, -15.0, 150.0]
    ahead, gentle, behind = rows
    assert ahead["reached_s"] is not None and ahead["closest_m"] < 1.0  # 3 m at ~1.1 m/s
    assert gentle["reached_s"] is not None and gentle["reached_s"] >= ahead["reached_s"] - 0.2
    assert behind["reached_s"] is None and behind["closest_m"] > 2.0  # it cannot turn round in 3 s
    assert all(r["closest_m"] <= 3.0 + 0.5 for r in rows)  # aimed 3 m from where each stood


def test_turn_response_refuses_a_task_without_a_target_point(policies_dir):
    with pytest.raises(ValueError, match="location or strike"):
        turn_response(policies_dir, "facing")

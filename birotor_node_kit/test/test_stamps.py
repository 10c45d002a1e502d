"""birotor_node_kit.stamps: nanosecond conversions and the plausibility rule of received stamps.

Plain pytest (no rclpy): the rule every node applies before a stamp may drive its stepping.
"""

import pytest

from birotor_node_kit.stamps import NS_PER_S, join_nanoseconds, stamp_problem

PERIOD_NS = 10_000_000
LEAD_NS = 250_000_000
LAG_NS = NS_PER_S
MAX_SEC = 2**31 - 1


@pytest.mark.parametrize(('stamp_ns', 'clock_ns'), [
    (0, 0),                                   # the first state, before the first /clock tick
    (53 * NS_PER_S, 0),                       # a node started late: its first state, no tick
    (PERIOD_NS, 0),                           # a state published just before its tick
    (5 * PERIOD_NS, 3 * PERIOD_NS),           # a heartbeat two periods ahead
    (3 * PERIOD_NS, 5 * PERIOD_NS),           # a queued sample, the clock ran ahead of it
    (12 * NS_PER_S + LEAD_NS, 12 * NS_PER_S),  # exactly at the lead limit
    (11 * NS_PER_S, 12 * NS_PER_S),           # exactly at the lag limit
])
def test_the_graphs_own_traffic_is_plausible(stamp_ns, clock_ns):
    assert stamp_problem(stamp_ns, clock_ns, LEAD_NS, LAG_NS) is None


@pytest.mark.parametrize(('stamp_ns', 'clock_ns', 'words'), [
    (101 * NS_PER_S, NS_PER_S, '100.000 s ahead'),
    (join_nanoseconds(MAX_SEC, 0), NS_PER_S, 'ahead'),
    (12 * NS_PER_S + LEAD_NS + 1, 12 * NS_PER_S, 'ahead'),
    (0, 50 * NS_PER_S, '50.000 s behind'),
    (join_nanoseconds(-5, 0), 0, 'behind'),            # int32 sec may be negative
    (11 * NS_PER_S - 1, 12 * NS_PER_S, 'behind'),
])
def test_a_stamp_far_off_the_clock_is_refused_with_the_reason(stamp_ns, clock_ns, words):
    problem = stamp_problem(stamp_ns, clock_ns, LEAD_NS, LAG_NS, 'odometry')
    assert problem is not None and words in problem
    assert problem.startswith('odometry stamped t = ')


def test_a_zero_lead_refuses_anything_ahead():
    assert stamp_problem(NS_PER_S + 1, NS_PER_S, 0, LAG_NS) is not None
    assert stamp_problem(NS_PER_S, NS_PER_S, 0, LAG_NS) is None


def test_before_the_first_tick_only_a_negative_stamp_is_refused():
    """A sim-time clock reads 0 until its first /clock tick: nothing to compare with."""
    assert stamp_problem(join_nanoseconds(MAX_SEC, 999_999_999), 0, LEAD_NS, LAG_NS) is None
    assert 'behind' in stamp_problem(join_nanoseconds(-5, 0), 0, LEAD_NS, LAG_NS)

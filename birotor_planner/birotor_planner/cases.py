"""
The emergency-landing references of the paper's case studies (Lippiello et al. 2014, IV-B).

The printed coordinates are used as ``odom`` coordinates (z up, metres), as the project does;
in the paper's own z-down frame they would lie below the landing point.

* A: "starts ... from the point p_b = [1 1 1] m ... and reaches the origin ... in 20 s",
  rest-to-rest seventh-order polynomial, then 10 s of steady state.
* B: the same reference as A (B adds measurement noise and a 4 deg initial roll/pitch, which
  belong to the simulator, not to the planner).
* C: "a semi-circle is planned to avoid [the] obstacle, then a vertical straight line towards
  the origin. The semi-circle starts at p1 = [0.5 0.5 1] m and passes through
  p2 = [0.5 0.5 0.5] m and p3 = [0.5 0.5 0] m", 20 s, seventh-order arclength law, rest at
  both ends; the straight line 25 s; then 5 s steady state. The printed points are collinear:
  p1-p3 is the diameter, p2 the centre (the obstacle, Fig. 6's asterisk). The plane is chosen
  by ``bulge_direction`` (default: horizontal, away from the landing point,
  (1, 1, 0) / sqrt 2 for the defaults); see paths.semicircle_through. The line then runs from
  p3 to the landing point (the origin); with the printed numbers it is horizontal at z = 0,
  not vertical as the text says.

Steady state: ``steady_state_s`` appends a hold of that length (default 0: ``duration_s`` is
then the end of the motion; every trajectory holds its end point afterwards anyway). The
paper's values are CASE_A_STEADY_STATE_S and CASE_C_STEADY_STATE_S.
"""

from numpy.typing import ArrayLike

from birotor_planner.landing import DEFAULT_LANDING_POINT
from birotor_planner.paths import ArclengthTrajectory, LinePath, semicircle_through
from birotor_planner.polynomial import PolynomialSegment
from birotor_planner.trajectory import (
    HoldTrajectory,
    PiecewiseTrajectory,
    Trajectory,
    check_duration,
)

CASE_A_START = (1.0, 1.0, 1.0)
CASE_A_DURATION_S = 20.0
CASE_A_STEADY_STATE_S = 10.0

CASE_C_P1 = (0.5, 0.5, 1.0)
CASE_C_P2 = (0.5, 0.5, 0.5)
CASE_C_P3 = (0.5, 0.5, 0.0)
#: The obstacle of case C sits at p2, the centre of the semicircle (Fig. 6).
CASE_C_OBSTACLE = CASE_C_P2
CASE_C_ARC_DURATION_S = 20.0
CASE_C_LINE_DURATION_S = 25.0
CASE_C_STEADY_STATE_S = 5.0


def _with_steady_state(pieces: list[Trajectory], steady_state_s: float) -> Trajectory:
    if check_duration(steady_state_s, 'steady_state_s', allow_zero=True) > 0.0:
        pieces.append(HoldTrajectory(pieces[-1].end_position, steady_state_s))
    return pieces[0] if len(pieces) == 1 else PiecewiseTrajectory(pieces)


def case_a_trajectory(
    start: ArrayLike = CASE_A_START,
    landing_point: ArrayLike = DEFAULT_LANDING_POINT,
    duration_s: float = CASE_A_DURATION_S,
    steady_state_s: float = 0.0,
) -> Trajectory:
    """Case A: rest-to-rest seventh-order segment [1 1 1] m -> origin in 20 s (odom)."""
    segment = PolynomialSegment.rest_to_rest(start, landing_point, duration_s)
    return _with_steady_state([segment], steady_state_s)


def case_b_trajectory(
    start: ArrayLike = CASE_A_START,
    landing_point: ArrayLike = DEFAULT_LANDING_POINT,
    duration_s: float = CASE_A_DURATION_S,
    steady_state_s: float = 0.0,
) -> Trajectory:
    """Case B: the reference of case A (the noise is the simulator's)."""
    return case_a_trajectory(start, landing_point, duration_s, steady_state_s)


def case_c_trajectory(
    p1: ArrayLike = CASE_C_P1,
    p2: ArrayLike = CASE_C_P2,
    p3: ArrayLike = CASE_C_P3,
    landing_point: ArrayLike = DEFAULT_LANDING_POINT,
    bulge_direction: ArrayLike | None = None,
    arc_duration_s: float = CASE_C_ARC_DURATION_S,
    line_duration_s: float = CASE_C_LINE_DURATION_S,
    steady_state_s: float = 0.0,
) -> PiecewiseTrajectory:
    """
    Case C: semicircle p1 -> p3 around the obstacle p2 (20 s), then p3 -> landing (25 s).

    Each piece has its own rest-to-rest seventh-order arclength law, so the vehicle stops at
    p3 (the paper's "initial and final linear velocity and acceleration set to zero").
    ``bulge_direction``: see semicircle_through. Positions in odom [m], durations [s].
    """
    arc = semicircle_through(p1, p2, p3, bulge_direction, landing_point)
    pieces: list[Trajectory] = [
        ArclengthTrajectory(arc, arc_duration_s),
        ArclengthTrajectory(LinePath(arc.end, landing_point), line_duration_s),
    ]
    trajectory = _with_steady_state(pieces, steady_state_s)
    assert isinstance(trajectory, PiecewiseTrajectory)
    return trajectory

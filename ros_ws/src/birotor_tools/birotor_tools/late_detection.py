"""A propeller lost in flight and announced late, flown by the in-process engine.

Scenario mappings built in code from ros_ws/scenarios/demo_late_detection.yaml (consistent
gyroscopic term, momentum-aware LQR, RECOVERY on, landing at the origin within 10 cm at
<= 0.3 m/s) for the tests and the table (ros_ws/tools/late_detection_table.py):

* start 'hover': hovering at (0, 0, height_m); the fault at 3 s.
* start 'forward': a rest-to-rest leg along +x at height_m, from (-2, 0, h) to (2, 0, h) in
  8.75 s, whose peak speed, reached half-way at the origin, is 1 m/s (a seventh-order leg
  peaks at 35/16 of its mean speed); the fault half-way.

The motor lag (the simulator's motor_time_constant_s) is also given to both laws' designs
(NominalGains and LqrWeights.motor_time_constant_s). ``late_detection_row`` reduces a run to
the table's numbers.
"""

from __future__ import annotations

import copy
import math
from pathlib import Path

import numpy as np
import yaml

from birotor_control.mode_manager import FlightModeId
from birotor_tools import metrics
from birotor_tools.engine import EngineRun, run_scenario
from birotor_tools.scenario import Scenario, build_scenario, repo_root

BASE_SCENARIO = Path('ros_ws/scenarios/demo_late_detection.yaml')
HOVER_ONSET_S = 3.0
FORWARD_LEG_M = 4.0
FORWARD_PEAK_SPEED_MPS = 1.0
SEVENTH_ORDER_PEAK_OVER_MEAN = 35.0 / 16.0
_MODE_EMERGENCY_LANDING = int(FlightModeId.EMERGENCY_LANDING)
_MODE_RECOVERY = int(FlightModeId.RECOVERY)


def late_detection_scenario(latency_s: float, start: str = 'hover', height_m: float = 1.5,
                            motor: int = 2, motor_lag_s: float = 0.0, recovery: bool = True,
                            duration_s: float = 25.0) -> Scenario:
    """The scenario of one cell (module docstring); ValueError for an unknown start."""
    root = repo_root()
    data = copy.deepcopy(yaml.safe_load((root / BASE_SCENARIO).read_text()))
    data['name'] = f'late_{start}_{latency_s * 1e3:g}ms_lag{motor_lag_s * 1e3:g}ms_m{motor}'
    data['duration_s'] = duration_s
    data['physics']['motor_time_constant_s'] = motor_lag_s
    if start == 'hover':
        point = [0.0, 0.0, height_m]
        data['initial']['position_m'] = point
        data['mission'] = {'waypoints_m': [point]}
        onset = HOVER_ONSET_S
    elif start == 'forward':
        half = FORWARD_LEG_M / 2.0
        leg_s = SEVENTH_ORDER_PEAK_OVER_MEAN * FORWARD_LEG_M / FORWARD_PEAK_SPEED_MPS
        data['initial']['position_m'] = [-half, 0.0, height_m]
        data['mission'] = {'waypoints_m': [[-half, 0.0, height_m], [half, 0.0, height_m]],
                           'segment_duration_s': leg_s, 'dwell_s': 0.0}
        onset = leg_s / 2.0
    else:
        raise ValueError(f"start must be 'hover' or 'forward', got {start!r}")
    data['fault'].update({'motor': motor, 'onset_time_s': onset,
                          'detection_latency_s': latency_s})
    data['mode_manager'] = {'recovery.enabled': recovery}
    data['controller']['nominal'] = {'motor_time_constant_s': motor_lag_s}
    data['controller']['momentum'] = {'motor_time_constant_s': motor_lag_s}
    return build_scenario(data, Path(f"{data['name']}.yaml"), root)


def late_detection_row(run: EngineRun) -> dict:
    """The table's numbers of a run flown with keep_run_data: landed (within the scenario's
    tolerance), landing_error_m, touchdown_speed_mps, max_tilt_deg, altitude_lost_m (the
    height of the failure's detection minus the lowest height before the landing is
    planned), time_to_recover_s (detection -> landing planned; nan without a recovery or
    when the vehicle hit the ground in it), recovery_end (the reason RECOVERY ended:
    'RECOVERED', 'RECOVERY_TIMEOUT', 'TOUCHDOWN'; '' without a recovery)."""
    s, data = run.summary, run.run_data
    modes = data.modes
    detected = next((t for t, m, _r, _d in modes if m == 1), math.nan)
    recovery = [i for i, (_t, m, _r, _d) in enumerate(modes) if m == _MODE_RECOVERY]
    planned, reason, ended = math.nan, '', math.nan
    if recovery and recovery[0] + 1 < len(modes):
        after = modes[recovery[0] + 1]
        ended, reason = after[0], metrics.REASON_NAMES.get(after[2], str(after[2]))
        if after[1] == _MODE_EMERGENCY_LANDING:
            planned = ended
    t, z = data.odom['t'], data.odom['position'][:, 2]
    window = (t >= detected) & (t <= (ended if math.isfinite(ended) else detected))
    lost = float(z[t >= detected][0] - np.min(z[window])) if window.any() else math.nan

    def number(key: str) -> float:
        value = s.get(key)
        return math.nan if value is None else float(value)

    return {'landed': bool(s.get('landed_within_tolerance')),
            'landing_error_m': number('landing_error_m'),
            'touchdown_speed_mps': number('touchdown_speed_mps'),
            'max_tilt_deg': number('max_tilt_deg'), 'altitude_lost_m': lost,
            'time_to_recover_s': planned - detected, 'recovery_end': reason}


def fly_late_detection(*args, **kwargs) -> tuple[dict, EngineRun]:
    """(late_detection_row, the EngineRun) of late_detection_scenario(*args, **kwargs)."""
    run = run_scenario(late_detection_scenario(*args, **kwargs), keep_run_data=True)
    return late_detection_row(run), run

"""
The late-detection table: a propeller lost in flight and announced late, flown by the
in-process engine with the flight software's cores (birotor_tools.late_detection: mode
manager with the RECOVERY phase, planner, controller with the nominal law and the
momentum-aware LQR, simulator on the consistent gyroscopic term), in the graph's timing.

Rows: detection latency x start (hover 1.5 m, hover 3 m, 1 m/s forward flight 2 m up) x motor
lag (the simulator's motor_time_constant_s, also given to both laws' designs). Columns:
landed within 10 cm at <= 0.3 m/s, landing error, touchdown speed, altitude lost (switch to
lowest point before the recovery ends), max tilt, time to recover (detection -> landing
planned), what ended the recovery (RECOVERED, RECOVERY_TIMEOUT, or TOUCHDOWN: it hit the
ground first). Prints a Markdown table.

    python ros_ws/tools/late_detection_table.py [--motor 2] [--latency-ms 50 ...]
"""

import argparse
import itertools
import math

from birotor_tools.late_detection import fly_late_detection

STARTS = {'hover 1.5 m': ('hover', 1.5), 'hover 3 m': ('hover', 3.0),
          '1 m/s, 2 m': ('forward', 2.0)}


def main() -> int:
    """Print the late-detection table; the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--motor', type=int, default=2)
    parser.add_argument('--latency-ms', type=float, nargs='+',
                        default=[0, 10, 20, 30, 50, 70, 100, 150, 200])
    parser.add_argument('--lag-ms', type=float, nargs='+', default=[0, 10, 30])
    parser.add_argument('--start', nargs='+', default=list(STARTS), choices=list(STARTS))
    args = parser.parse_args()
    print('| latency [ms] | start | lag [ms] | landed | error [m] | touchdown [m/s] | '
          'altitude lost [m] | max tilt [deg] | recover [s] | recovery ended by |')
    print('| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |')
    for lag, start, latency in itertools.product(args.lag_ms, args.start, args.latency_ms):
        kind, height = STARTS[start]
        # latency 0: announced at the onset (the step of the onset itself)
        r, _run = fly_late_detection(latency * 1e-3, start=kind, height_m=height,
                                     motor=args.motor, motor_lag_s=lag * 1e-3)

        def num(v, digits=2):
            return '-' if not math.isfinite(v) else f'{v:.{digits}f}'

        print(f"| {latency:g} | {start} | {lag:g} | {'yes' if r['landed'] else 'NO'} | "
              f"{num(r['landing_error_m'], 3)} | {num(r['touchdown_speed_mps'])} | "
              f"{num(r['altitude_lost_m'])} | {r['max_tilt_deg']:.0f} | "
              f"{num(r['time_to_recover_s'])} | {r['recovery_end'] or '-'} |", flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

"""
Benchmark of the simulator core (a script, not a test).

A 30 s flight of the birotor hovering with motors 2 and 4 off at the two-rotor hover speed, at
the default 1 kHz physics step, advanced in 10 ms control periods (as the ROS node does) and in
one call. Prints physics steps per second and the real-time factor for the jitted path and for
the pure-Python path (a child process with NUMBA_DISABLE_JIT=1), and the first-call latency of
the JIT with a cold and a warm numba cache.

Run from the repository root, after `source ros_ws/env.sh`:

    python birotor_sim/benchmark/bench_core.py
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

FLIGHT_S = 30.0
CONTROL_PERIOD_S = 0.01


def _birotor_hover(flight_s: float, period_s: float, repeats: int) -> dict:
    from birotor_sim.simulator import InitialState, MotorFault, Simulator
    from birotor_sim.vehicle import VehicleParams

    vehicle = VehicleParams()
    w = vehicle.hover_rotor_speed_rad_s(2)
    best = float('inf')
    steps = 0
    for _ in range(repeats):
        sim = Simulator(vehicle, initial=InitialState(rotor_speeds_rad_s=(w, 0.0, w, 0.0)))
        sim.add_fault(MotorFault(2, 0.0, 0.0))
        sim.add_fault(MotorFault(4, 0.0, 0.0))
        n_calls = round(flight_s / period_s)
        t0 = time.perf_counter()
        for _ in range(n_calls):
            sim.set_rotor_command((w, 0.0, w, 0.0))
            sim.advance(period_s)
        best = min(best, time.perf_counter() - t0)
        steps = round(sim.time_s / sim.config.physics_dt_s)
        truth = sim.truth()
    return {'steps_per_s': steps / best, 'rtf': flight_s / best, 'wall_s': best,
            'yaw_rate': float(truth.angular_velocity_rad_s[2]),
            'z': float(truth.position_m[2])}


def _child(mode: str) -> None:
    """Run one measurement and print it as JSON (used through subprocess)."""
    if mode == 'latency':
        t0 = time.perf_counter()
        from birotor_sim.simulator import Simulator
        t1 = time.perf_counter()
        Simulator()
        t2 = time.perf_counter()
        print(json.dumps({'import_s': t1 - t0, 'first_simulator_s': t2 - t1}))
        return
    jit = os.environ.get('NUMBA_DISABLE_JIT') != '1'
    flight = FLIGHT_S if jit else 3.0  # the pure path is slow: time 3 s and scale
    out = {'control_period': _birotor_hover(flight, CONTROL_PERIOD_S, 3 if jit else 1),
           'one_call': _birotor_hover(flight, flight, 3 if jit else 1)}
    print(json.dumps(out))


def _run_child(mode: str, env_extra: dict) -> dict:
    env = dict(os.environ, **env_extra)
    result = subprocess.run([sys.executable, __file__, '--child', mode], env=env,
                            capture_output=True, text=True, check=True)
    return json.loads(result.stdout.strip().splitlines()[-1])


def main() -> None:
    """Print the physics core's step rates."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--child', choices=['latency', 'flight'], help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        _child(args.child)
        return
    with tempfile.TemporaryDirectory() as cache:
        cold = _run_child('latency', {'NUMBA_CACHE_DIR': cache})
        warm = _run_child('latency', {'NUMBA_CACHE_DIR': cache})
    print('JIT first-call latency (Simulator() after import; compiles or loads the cache):')
    print(f'  cold cache: {cold["first_simulator_s"]:.2f} s   warm cache: '
          f'{warm["first_simulator_s"]:.3f} s   (import birotor_sim.simulator: '
          f'{warm["import_s"]:.2f} s)')
    print(f'Birotor hover, motors 2 and 4 off, {FLIGHT_S:.0f} s flight, 1 kHz RK4:')
    for label, env in (('jitted', {}), ('pure Python', {'NUMBA_DISABLE_JIT': '1'})):
        res = _run_child('flight', env)
        for how, r in res.items():
            what = (f'advance({CONTROL_PERIOD_S}) per control period' if how == 'control_period'
                    else 'one advance() call')
            print(f'  {label:12s} {what:38s}: {r["steps_per_s"]:12,.0f} steps/s  '
                  f'RTF {r["rtf"]:8.1f}x   (yaw rate {r["yaw_rate"]:+.3f} rad/s, '
                  f'z {r["z"]:.6f} m)')


if __name__ == '__main__':
    main()

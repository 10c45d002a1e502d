"""
The failure detector's campaign in closed loop (no ROS): false alarms and latencies.

Fault-free part: flights of ``--flight-s`` each along random waypoints flown at the fastest
legs the limits allow (2 m/s, 3 m/s^2), with the paper's case-B sensor noise, gust-like rotor
thrust fluctuations (2 % per rotor, 5 % together, 0.2 s correlation) and a vehicle whose mass
(+-10 %) and inertia (+-20 %, each axis) differ from the flight software's model; every
flight its own seed. Counted: simulated hours, decisions (false alarms, split into failures
and partial losses) and the largest score the detector reached (its margin to the
threshold).

Fault part (``--faults N``): complete losses of each motor in hover and forward flight at a
seeded phase inside the control period, case-B noise; latency p50 / p95 / max and the motor
named. Partial losses: the smallest loss detected within 1 s in hover, on a grid.

    python ros_ws/tools/detector_campaign.py --hours 10 --jobs 1
    python ros_ws/tools/detector_campaign.py --hours 0 --faults 50
    python ros_ws/tools/detector_campaign.py --hours 0 --engine-runs 20

``--engine-runs N``: the main demo's scenario without its fault, with case-B noise, flown N
times (seeds 0..N-1) by the in-process engine (birotor_tools.engine.run_scenario: every
core of the graph, the planner's mission and the mode manager's detector); its
summary's false_alarms are counted.

Prints one line per finished flight and a summary; ``--json PATH`` writes the summary.
Stops at ``--budget-s`` of wall time (and says how many hours it flew by then).
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
import json
import math
from pathlib import Path
import time

import numpy as np

from birotor_control.failure_detector import Decision  # noqa: E402
from birotor_sim.simulator import MotorFault, NoiseConfig  # noqa: E402
from birotor_tools.detector_loop import (
    Disturbance,
    fastest_legs,
    fly,
    forward_flight,
    hover,
    mismatched_vehicle,
)

GUSTS = Disturbance(thrust_sigma=0.02, common_sigma=0.05, correlation_s=0.2)


def fault_free_flight(seed: int, flight_s: float) -> dict:
    """One fault-free flight; its hours, alarms and the largest score."""
    rng = np.random.default_rng(seed)
    vehicle = mismatched_vehicle(rng)
    legs = max(4, int(flight_s / 2.0))
    trajectory = fastest_legs(rng, n_legs=legs)
    duration = min(flight_s, trajectory.duration_s)
    result = fly(trajectory, duration, noise=NoiseConfig.paper_case_b(), seed=seed,
                 vehicle=vehicle, disturbance=GUSTS, stop_at_decision=False)
    live = [s for s in result.statuses if s.decision != Decision.WAITING]
    scores = np.array([s.score for s in live])
    # the loss estimate of the best-scoring motor (the margin to min_loss)
    loss = max((s.loss_estimate[int(np.argmax(s.score))] for s in live), default=math.nan)
    latched = [s for s in result.statuses if s.new_decision]
    return {'seed': seed, 'flown_s': float(result.time_s[-1] + 0.01),
            'max_speed_mps': result.max_speed_mps,
            'max_score': float(np.nanmax(scores)) if scores.size else math.nan,
            'max_loss_estimate': float(loss),
            'alarms': [{'t_s': s.time_s, 'decision': s.decision.name, 'motor': s.motor,
                        'effectiveness': s.effectiveness} for s in latched],
            'mass_kg': vehicle.mass_kg, 'inertia_kg_m2': list(vehicle.inertia_kg_m2)}


def fault_flight(state: str, motor: int, seed: int, effectiveness: float = 0.0) -> dict:
    """One fault; its latency and the motor named (NaN / 0 when missed)."""
    phase = float(np.random.default_rng(10_000 + seed).uniform(0.0, 0.01))
    base = 1.0 if state == 'hover' else 2.5
    onset = base + phase
    trajectory = hover() if state == 'hover' else forward_flight()
    result = fly(trajectory, base + 1.0, noise=NoiseConfig.paper_case_b(), seed=seed,
                 fault=MotorFault(motor, effectiveness, onset))
    d = result.decision
    return {'state': state, 'motor': motor, 'seed': seed, 'effectiveness': effectiveness,
            'latency_s': (d.time_s - onset) if d else math.nan,
            'named': d.motor if d else 0, 'decision': d.decision.name if d else 'NONE'}


def engine_fault_free(seed: int) -> dict:
    """The main demo's mission without its fault, case-B noise, through the engine."""
    import yaml

    from birotor_tools.engine import run_scenario
    from birotor_tools.scenario import build_scenario
    root = Path(__file__).resolve().parents[2]
    path = root / 'ros_ws/scenarios/demo_inflight_failure.yaml'
    data = yaml.safe_load(path.read_text())
    data.pop('fault')
    data.update(name=f'fault_free_{seed}', seed=seed, noise='paper_case_b')
    run = run_scenario(build_scenario(data, path, root))
    return {'seed': seed, 'sim_time_s': run.sim_time_s,
            'false_alarms': run.summary['false_alarms'],
            'final_mode': run.summary['final_mode']}


def main() -> int:
    """Print the false-alarm and detection tables; the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--hours', type=float, default=1.0, help='fault-free hours to fly')
    parser.add_argument('--flight-s', type=float, default=60.0)
    parser.add_argument('--faults', type=int, default=0, help='seeds per motor and state')
    parser.add_argument('--engine-runs', type=int, default=0,
                        help='fault-free runs of the main demo through the engine')
    parser.add_argument('--jobs', type=int, default=1)
    parser.add_argument('--budget-s', type=float, default=math.inf, help='wall-time budget')
    parser.add_argument('--first-seed', type=int, default=0)
    parser.add_argument('--json', type=Path)
    args = parser.parse_args()
    started = time.monotonic()
    summary: dict = {}
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        if args.faults:
            jobs = [pool.submit(fault_flight, s, m, seed) for s in ('hover', 'forward')
                    for m in (1, 2, 3, 4) for seed in range(args.faults)]
            rows = [j.result() for j in jobs]
            lat = np.array([r['latency_s'] for r in rows])
            wrong = sum(1 for r in rows if r['named'] != r['motor'])
            summary['complete_losses'] = {
                'runs': len(rows), 'missed_or_wrong': wrong,
                'latency_p50_ms': float(np.nanpercentile(lat, 50) * 1e3),
                'latency_p95_ms': float(np.nanpercentile(lat, 95) * 1e3),
                'latency_max_ms': float(np.nanmax(lat) * 1e3)}
            for state in ('hover', 'forward'):
                sub = np.array([r['latency_s'] for r in rows if r['state'] == state])
                summary['complete_losses'][f'{state}_p95_ms'] = float(
                    np.nanpercentile(sub, 95) * 1e3)
            grid = (0.95, 0.92, 0.9, 0.88, 0.85, 0.8, 0.7, 0.6)
            partial = [pool.submit(fault_flight, 'hover', m, seed, e) for e in grid
                       for m in (1, 2, 3, 4) for seed in range(3)]
            prow = [j.result() for j in partial]
            table = {}
            for e in grid:
                sel = [r for r in prow if r['effectiveness'] == e]
                hits = [r for r in sel if r['named'] == r['motor']]
                table[f'{e:.2f}'] = {
                    'detected': f'{len(hits)}/{len(sel)}',
                    'latency_ms_max': max((r['latency_s'] * 1e3 for r in hits),
                                          default=math.nan)}
            summary['partial_losses'] = table
            print(json.dumps(summary, indent=1), flush=True)
        if args.engine_runs:
            rows = list(pool.map(engine_fault_free, range(args.engine_runs)))
            summary['engine_fault_free'] = {
                'runs': len(rows), 'hours': sum(r['sim_time_s'] for r in rows) / 3600.0,
                'false_alarms': sum(r['false_alarms'] or 0 for r in rows),
                'final_modes': sorted({r['final_mode'] for r in rows})}
            print(json.dumps(summary['engine_fault_free']), flush=True)
        n_flights = int(math.ceil(args.hours * 3600.0 / args.flight_s))
        flown = 0.0
        alarms: list = []
        max_score = -math.inf
        max_loss = -math.inf
        done = 0
        pending = []
        seed = args.first_seed
        while (done < n_flights) and time.monotonic() - started < args.budget_s:
            while len(pending) < args.jobs and seed < args.first_seed + n_flights:
                pending.append(pool.submit(fault_free_flight, seed, args.flight_s))
                seed += 1
            if not pending:
                break
            row = pending.pop(0).result()
            done += 1
            flown += row['flown_s']
            max_score = max(max_score, row['max_score'])
            max_loss = max(max_loss, row['max_loss_estimate'])
            alarms += [dict(a, seed=row['seed']) for a in row['alarms']]
            print(f"flight {row['seed']}: {row['flown_s']:.0f} s, top speed "
                  f"{row['max_speed_mps']:.2f} m/s, max score {row['max_score']:.2f}, max loss "
                  f"estimate {row['max_loss_estimate']:.3f}, alarms "
                  f"{len(row['alarms'])}; total {flown / 3600:.3f} h, {len(alarms)} alarms",
                  flush=True)
        for job in pending:
            job.cancel()
        if done:
            summary['fault_free'] = {'flights': done, 'hours': flown / 3600.0,
                                     'false_alarms': len(alarms), 'alarms': alarms,
                                     'max_score': max_score,
                                     'max_loss_estimate': max_loss,
                                     'wall_s': time.monotonic() - started}
    print(json.dumps(summary, indent=1))
    if args.json:
        args.json.write_text(json.dumps(summary, indent=1))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

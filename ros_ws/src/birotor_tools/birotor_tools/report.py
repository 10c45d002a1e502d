"""``report``: figures like the paper's Figs. 4-6 and a summary table from a recorded run.

    ros2 run birotor_tools report BAG [--out DIR] [--title TEXT]

Reads ``controller/state``, ``odometry/ground_truth`` (else ``odometry``),
``trajectory/setpoint``, ``trajectory/path``, ``flight_mode``, ``touchdown`` and
``fault/injected``; writes to DIR (default ``reports/<bag name>``):

* ``overview.png``: all panels (a)-(h) as in the paper's Fig. 4, with the flight-mode
  transitions (and the fault onset) as labelled vertical lines;
* one PNG per panel: ``a_position_error.png``, ``b_angle_error.png``, ``c_yaw_rate.png``,
  ``d_roll.png``, ``e_rotor_speeds.png``, ``f_path_3d.png``, ``g_alpha.png``,
  ``h_lyapunov_derivative.png``;
* ``summary.json`` and ``summary.md`` (metrics.compute_summary), also printed.

Exit code 0; 1 if the bag cannot be read (the message names the file); a truncated bag is
reported up to its last complete chunk with a warning.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
import json
import math
import os
import sys
from typing import TYPE_CHECKING

import numpy as np

from birotor_tools import metrics
from birotor_tools.bag_reader import BagError, cli_warnings

if TYPE_CHECKING:
    from matplotlib.axes import Axes

MOTOR_COLORS = ('tab:blue', 'tab:green', 'tab:red', 'tab:orange')  # paper: 1 blue, 3 red
MODE_COLORS = {0: '0.5', 1: 'tab:orange', 2: 'tab:red', 3: 'tab:green', 4: 'k'}


# ------------------------------------------------------------------------------------------
# Panels
# ------------------------------------------------------------------------------------------

def _events(ax: Axes, run: metrics.RunData, label: bool = True) -> None:
    """Vertical lines at the fault onset and at each flight-mode transition."""
    ymax = 0.98
    lines = []
    if run.fault is not None:
        lines.append((run.fault['t'], f'fault (motor {run.fault["motor"]})', 'tab:purple', ':'))
    for t, mode, _reason, _detail in run.modes[1:] if run.modes else []:
        lines.append((t, metrics.MODE_NAMES.get(mode, str(mode)),
                      MODE_COLORS.get(mode, 'k'), '--'))
    for i, (t, text, color, style) in enumerate(lines):
        ax.axvline(t, color=color, linestyle=style, linewidth=1.0, alpha=0.8)
        if label:
            ax.text(t, ymax - 0.12 * (i % 3), ' ' + text, transform=ax.get_xaxis_transform(),
                    fontsize=7, color=color, va='top', ha='left', rotation=0,
                    bbox={'facecolor': 'white', 'alpha': 0.6, 'edgecolor': 'none', 'pad': 0.5})


def _no_data(ax: Axes, what: str) -> None:
    ax.text(0.5, 0.5, f'no {what} in the bag', transform=ax.transAxes, ha='center',
            va='center', color='0.4')


def _series(ax: Axes, run: metrics.RunData, key: str, title: str, ylabel: str,
            scale: float = 1.0, label: bool = True) -> None:
    ax.set_title(title, fontsize=10)
    ax.set_xlabel('time [s]')
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    if not run.has('controller'):
        _no_data(ax, 'controller/state')
        return
    ax.plot(run.controller['t'], run.controller[key] * scale, color='tab:blue', linewidth=1.0)
    _events(ax, run, label)


def panel_position_error(ax: Axes, run: metrics.RunData, label: bool = True) -> None:
    """(a) The norm of the position error |e_p|, m."""
    _series(ax, run, 'position_error_norm', '(a) position error norm', '|e_p| [m]',
            label=label)


def panel_angle_error(ax: Axes, run: metrics.RunData, label: bool = True) -> None:
    """(b) The error of the controlled angle (pitch or roll), deg."""
    axis = 'pitch'
    if run.has('controller') and len(run.controller['controlled_axis']):
        axes = run.controller['controlled_axis']
        if np.any(axes == 2) and not np.any(axes == 1):
            axis = 'roll'
    _series(ax, run, 'angle_error', f'(b) controlled-angle ({axis}) error', 'e [deg]',
            scale=180.0 / math.pi, label=label)


def panel_yaw_rate(ax: Axes, run: metrics.RunData, label: bool = True) -> None:
    """(c) The yaw rate (uncontrolled), rad/s."""
    _series(ax, run, 'yaw_rate', '(c) yaw rate (uncontrolled)', 'psi_dot [rad/s]', label=label)


def panel_roll(ax: Axes, run: metrics.RunData, label: bool = True) -> None:
    """(d) The roll, deg."""
    _series(ax, run, 'roll', '(d) roll', 'phi [deg]', scale=180.0 / math.pi, label=label)


def _per_motor(ax: Axes, run: metrics.RunData, source: str, topic: str, key: str, title: str,
               ylabel: str, linewidth: float = 1.0,
               clip: tuple[float, float] | None = None) -> bool:
    """One line per motor of run.<source>[key] (N, 4); False (and said) without data."""
    ax.set_title(title, fontsize=10)
    ax.set_xlabel('time [s]')
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    if not run.has(source):
        _no_data(ax, topic)
        return False
    data = getattr(run, source)
    values = data[key] if clip is None else np.clip(data[key], *clip)
    for i in range(min(4, values.shape[1] if values.ndim == 2 else 0)):
        ax.plot(data['t'], values[:, i], color=MOTOR_COLORS[i], linewidth=linewidth,
                label=f'motor {i + 1}')
    return True


def panel_rotor_speeds(ax: Axes, run: metrics.RunData, label: bool = True) -> None:
    """(e) The commanded rotor speeds per motor, rad/s."""
    if not _per_motor(ax, run, 'controller', 'controller/state', 'rotor_speed_command',
                      '(e) commanded rotor speeds', 'w [rad/s]'):
        return
    ax.legend(fontsize=7, loc='center right', ncol=2)
    _events(ax, run, label)


# birotor_msgs/ControllerState.law of the momentum-aware LQR law
LAW_BIROTOR_LQR = 3


def panel_failure_detector(ax: Axes, run: metrics.RunData, label: bool = True) -> None:
    """Each motor's detector score ((loss - band) / sigma) and the detector's decision."""
    if not _per_motor(ax, run, 'detector', 'failure_detector/state', 'score',
                      '(i) failure detector: score per motor', 'score [sigma]',
                      linewidth=0.8, clip=(-10.0, 40.0)):
        return
    d = run.detector
    latched = np.flatnonzero(np.isin(d['decision'], (metrics.DECISION_PARTIAL_LOSS,
                                                      metrics.DECISION_FAILURE)))
    if latched.size:
        i = latched[0]
        what = metrics.DECISION_NAMES.get(int(d['decision'][i]), '?')
        ax.axvline(d['decision_t'][i], color='k', linewidth=1.2)
        ax.text(d['decision_t'][i], 0.5, f' detector: {what} motor {int(d["motor"][i])}',
                transform=ax.get_xaxis_transform(), fontsize=7)
    ax.legend(fontsize=7, loc='upper left', ncol=4)
    _events(ax, run, label)


def flies_momentum_law(run: metrics.RunData) -> bool:
    """True if the momentum-aware LQR law flew part of the run (panels (g), (h) differ)."""
    return run.has('controller') and bool(np.any(run.controller['law'] == LAW_BIROTOR_LQR))


def panel_alpha(ax: Axes, run: metrics.RunData, label: bool = True) -> None:
    """(g) The planar virtual input alpha (the thrust when the momentum law flies)."""
    if flies_momentum_law(run):
        # The LQR law has no planar virtual input: the thrust it commands takes the panel.
        _series(ax, run, 'thrust', '(g) total thrust u (the momentum law has no alpha)',
                'u [N]', label=label)
        return
    _series(ax, run, 'alpha', '(g) planar virtual input alpha', 'alpha [m/s^2]', label=label)


def panel_lyapunov(ax: Axes, run: metrics.RunData, label: bool = True) -> None:
    """(h) The Lyapunov derivative (the LQR cost decrease when the momentum law flies)."""
    if flies_momentum_law(run):
        _series(ax, run, 'lyapunov_derivative',
                '(h) LQR cost decrease -x^T (Q + K^T R K) x / T', 'dV/dt [1/s, cost units]',
                label=label)
        return
    _series(ax, run, 'lyapunov_derivative', '(h) Lyapunov derivative dV/dt', 'dV/dt [m^2/s]',
            label=label)


def panel_path(ax: Axes, run: metrics.RunData, label: bool = True) -> None:
    """(f) The planned and the flown path."""
    ax.set_title('(f) planned vs flown path', fontsize=10)
    planned = run.path if run.path.size else (run.setpoint['position']
                                              if run.has('setpoint') else np.zeros((0, 3)))
    drawn = False
    if len(planned):
        ax.plot(planned[:, 0], planned[:, 1], planned[:, 2], color='tab:blue', linewidth=1.5,
                label='planned')
        drawn = True
    if run.has('odom'):
        p = run.odom['position']
        ax.plot(p[:, 0], p[:, 1], p[:, 2], color='tab:red', linewidth=1.0, label='flown')
        ax.scatter([p[0, 0]], [p[0, 1]], [p[0, 2]], color='tab:red', marker='o', s=15)
        drawn = True
    if run.touchdown is not None:
        q = run.touchdown['position']
        ax.scatter([q[0]], [q[1]], [q[2]], color='k', marker='x', s=40, label='touchdown')
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.set_zlabel('z [m]')
    if drawn:
        _equal_3d(ax, [planned] + ([run.odom['position']] if run.has('odom') else []))
        ax.legend(fontsize=7, loc='upper left')
    else:
        ax.text2D(0.5, 0.5, 'no path in the bag', transform=ax.transAxes, ha='center')


def _equal_3d(ax: Axes, arrays: Sequence[np.ndarray]) -> None:
    pts = np.vstack([a for a in arrays if len(a)])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    center, half = (lo + hi) / 2, max(float(np.max(hi - lo)) / 2, 0.5)
    ax.set_xlim(center[0] - half, center[0] + half)
    ax.set_ylim(center[1] - half, center[1] + half)
    ax.set_zlim(max(0.0, center[2] - half) if lo[2] >= 0 else center[2] - half,
                center[2] + half)


PANELS = [
    ('a_position_error', panel_position_error, False),
    ('b_angle_error', panel_angle_error, False),
    ('c_yaw_rate', panel_yaw_rate, False),
    ('d_roll', panel_roll, False),
    ('e_rotor_speeds', panel_rotor_speeds, False),
    ('f_path_3d', panel_path, True),
    ('g_alpha', panel_alpha, False),
    ('h_lyapunov_derivative', panel_lyapunov, False),
    ('i_failure_detector', panel_failure_detector, False),
]


# ------------------------------------------------------------------------------------------
# Summary table
# ------------------------------------------------------------------------------------------

_ROWS = [
    ('landed', 'landed', None),
    ('landing_error_m', 'landing error (xy, touchdown vs final setpoint)', 'm'),
    ('touchdown_speed_mps', 'touchdown speed', 'm/s'),
    ('touchdown_vertical_speed_mps', 'touchdown vertical speed', 'm/s'),
    ('max_tilt_deg', 'max tilt (to touchdown)', 'deg'),
    ('max_abs_roll_deg', 'max abs(roll)', 'deg'),
    ('rms_tracking_error_m', 'RMS tracking error', 'm'),
    ('max_tracking_error_m', 'max tracking error', 'm'),
    ('rms_hold_error_m', 'RMS error in final hold', 'm'),
    ('max_hold_error_m', 'max error in final hold', 'm'),
    ('saturation_fraction', 'saturation fraction', None),
    ('tracking_window', 'window of the tracking metrics', None),
    ('fault_time_s', 'fault onset', 's'),
    ('detection_time_s', 'first mode change', 's'),
    ('detection_latency_s', 'detector: decision - onset', 's'),
    ('detected_motor', 'detector: motor named', None),
    ('detector_decision', 'detector: decision', None),
    ('switch_latency_s', 'mode switch - onset', 's'),
    ('false_alarms', 'detector: false alarms', None),
    ('landing_time_s', 'touchdown', 's'),
    ('sim_time_s', 'recorded (sim) time', 's'),
    ('final_mode', 'final flight mode', None),
]


def _fmt(value: object) -> str:
    if value is None:
        return 'n/a'
    if isinstance(value, bool):
        return 'yes' if value else 'no'
    if isinstance(value, float):
        return f'{value:.4g}'
    return str(value)


def summary_markdown(summary: dict, title: str) -> str:
    """The summary as a Markdown table."""
    lines = [f'# {title}', '', '| metric | value | unit |', '| --- | ---: | --- |']
    for key, label, unit in _ROWS:
        lines.append(f'| {label} | {_fmt(summary.get(key))} | {unit or ""} |')
    if summary.get('mode_transitions'):
        lines += ['', '| t [s] | flight mode | reason | detail |', '| ---: | --- | --- | --- |']
        for m in summary['mode_transitions']:
            detail = str(m.get('detail', '')).replace('|', '/')
            lines.append(f'| {m["t"]:.3f} | {m["mode"]} | {m["reason"]} | {detail} |')
    return '\n'.join(lines) + '\n'


# ------------------------------------------------------------------------------------------
# Report
# ------------------------------------------------------------------------------------------

def make_report(bag: str, out_dir: str, title: str | None = None) -> dict:
    """Load the run, write the figures and summaries to ``out_dir``; returns the summary."""
    run = metrics.load_run(bag)
    return write_report(run, out_dir, title or os.path.basename(os.path.normpath(bag)),
                        os.path.abspath(bag))


def write_report(run: metrics.RunData, out_dir: str, title: str, bag: str = '') -> dict:
    """The figures and summaries of a run (from a bag, or flown in-process) in ``out_dir``;
    returns the summary."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    summary = metrics.compute_summary(run)
    os.makedirs(out_dir, exist_ok=True)

    rows = (len(PANELS) + 1) // 2
    fig = plt.figure(figsize=(14, 4 * rows), constrained_layout=True)
    fig.suptitle(f'{title}: emergency landing', fontsize=13)
    for i, (_name, draw, is3d) in enumerate(PANELS):
        ax = fig.add_subplot(rows, 2, i + 1, projection='3d' if is3d else None)
        draw(ax, run, label=True)
    overview = os.path.join(out_dir, 'overview.png')
    fig.savefig(overview, dpi=90)
    plt.close(fig)
    files = [overview]
    for name, draw, is3d in PANELS:
        fig = plt.figure(figsize=(7, 5.5 if is3d else 4), constrained_layout=True)
        ax = fig.add_subplot(1, 1, 1, projection='3d' if is3d else None)
        draw(ax, run, label=True)
        path = os.path.join(out_dir, f'{name}.png')
        fig.savefig(path, dpi=110)
        plt.close(fig)
        files.append(path)

    summary['bag'] = bag
    summary['figures'] = [os.path.basename(f) for f in files]
    with open(os.path.join(out_dir, 'summary.json'), 'w', encoding='utf-8') as f:
        json.dump(summary, f, indent=2, default=_json_default)
        f.write('\n')
    with open(os.path.join(out_dir, 'summary.md'), 'w', encoding='utf-8') as f:
        f.write(summary_markdown(summary, title))
    return summary


def _json_default(value: object) -> object:
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f'not JSON serializable: {type(value).__name__}')


def main(args: list[str] | None = None) -> int:
    """``ros2 run birotor_tools report BAG``: write the figures and summary; the exit code."""
    argv = sys.argv[1:] if args is None else list(args)
    try:  # tolerate ROS arguments from `ros2 run ... --ros-args ...`
        argv = argv[:argv.index('--ros-args')]
    except ValueError:
        pass
    parser = argparse.ArgumentParser(prog='report', description=__doc__.split('\n\n')[0])
    parser.add_argument('bag', help='bag directory (metadata.yaml + .mcap) or .mcap file')
    parser.add_argument('--out', help='output directory (default reports/<bag name>)')
    parser.add_argument('--title', help='figure and table title (default: the bag name)')
    ns = parser.parse_args(argv)
    cli_warnings('report')
    out = ns.out or os.path.join('reports', os.path.basename(os.path.normpath(ns.bag)))
    try:
        summary = make_report(ns.bag, out, ns.title)
    except BagError as exc:
        print(f'report: error: {exc}', file=sys.stderr)
        return 1
    except OSError as exc:
        print(f'report: error: {exc.filename or out}: {exc.strerror or exc}', file=sys.stderr)
        return 1
    print(summary_markdown(summary, ns.title or os.path.basename(os.path.normpath(ns.bag))))
    print(f'report: figures and summary in {os.path.abspath(out)}')
    return 0


if __name__ == '__main__':
    sys.exit(main())

"""Report and metrics on a synthetic run (no DDS): figures, summary, errors."""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from birotor_tools import metrics, report
from birotor_tools.bag_format import qos_dict
from birotor_tools.bag_reader import BagError
from birotor_tools.bag_writer import BagWriter

PKG_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

T_START_NS = 0  # sim time of the first sample (the graph's clock starts at 0)
FAULT_T = 2.0
DETECT_T = 2.1
SWITCH_T = 2.2
TOUCHDOWN_T = 10.5
FINAL_SP = np.array([2.0, 2.0, 0.05])
TOUCHDOWN_POS = np.array([2.06, 1.92, 0.05])


def _stamp(msg_header, t):
    ns = T_START_NS + int(round(t * 1e9))
    msg_header.stamp.sec = ns // 1_000_000_000
    msg_header.stamp.nanosec = ns % 1_000_000_000
    return ns


def make_synthetic_run(bag_dir, rate_hz=100.0, duration=12.0):
    """A bag like a scenario run: hover, motor-2 fault, birotor landing, touchdown."""
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Odometry, Path
    from rclpy.serialization import serialize_message

    from birotor_msgs.msg import (
        ControllerState,
        FlightMode,
        MotorFault,
        Touchdown,
        TrajectorySetpoint,
    )

    w = BagWriter(bag_dir, chunk_size=64 * 1024)
    rel = qos_dict(history='unknown', depth=0)
    latched = qos_dict(history='unknown', depth=0, durability='transient_local')
    for name, typ, q in [
            ('/controller/state', 'birotor_msgs/msg/ControllerState', rel),
            ('/odometry/ground_truth', 'nav_msgs/msg/Odometry', rel),
            ('/trajectory/setpoint', 'birotor_msgs/msg/TrajectorySetpoint', rel),
            ('/trajectory/path', 'nav_msgs/msg/Path', latched),
            ('/flight_mode', 'birotor_msgs/msg/FlightMode', latched),
            ('/touchdown', 'birotor_msgs/msg/Touchdown', latched),
            ('/fault/injected', 'birotor_msgs/msg/MotorFault', latched)]:
        w.add_topic(name, typ, [q])

    start = np.array([0.0, 0.0, 3.0])

    def planned(t):
        if t < SWITCH_T:
            return start.copy(), 0
        s = min(1.0, (t - SWITCH_T) / (TOUCHDOWN_T - 0.5 - SWITCH_T))
        s = s * s * (3 - 2 * s)
        return start + s * (FINAL_SP - start), (2 if s >= 1.0 else 1)

    path = Path()
    path.header.frame_id = 'odom'
    for k in range(50):
        p, _ = planned(SWITCH_T + k / 49 * (TOUCHDOWN_T - 0.5 - SWITCH_T))
        ps = PoseStamped()
        ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = map(float, p)
        path.poses.append(ps)
    ns = _stamp(path.header, SWITCH_T)
    w.write('/trajectory/path', serialize_message(path), ns)

    mode = 0
    n = int(duration * rate_hz)
    for i in range(n):
        t = i / rate_hz
        if t >= FAULT_T and mode == 0 and i == int(FAULT_T * rate_hz):
            f = MotorFault(motor=2, effectiveness=0.0)
            ns = _stamp(f.header, t)
            f.onset.sec, f.onset.nanosec = ns // 1_000_000_000, ns % 1_000_000_000
            w.write('/fault/injected', serialize_message(f), ns)
        new_mode = (0 if t < DETECT_T else 1 if t < SWITCH_T else 2 if t < TOUCHDOWN_T
                    else 3 if t < TOUCHDOWN_T + 1.0 else 4)
        fm = FlightMode(mode=new_mode, failed_motor=2 if new_mode else 0,
                        reason=[0, 1, 2, 3, 4][new_mode])
        if new_mode:  # the heartbeat carries the time of the last transition
            t_tr = [0, DETECT_T, SWITCH_T, TOUCHDOWN_T, TOUCHDOWN_T + 1.0][new_mode] - 0.004
            tr_ns = T_START_NS + int(round(t_tr * 1e9))
            fm.transition_stamp.sec = tr_ns // 1_000_000_000
            fm.transition_stamp.nanosec = tr_ns % 1_000_000_000
        ns = _stamp(fm.header, t)
        w.write('/flight_mode', serialize_message(fm), ns)
        mode = new_mode

        sp_pos, phase = planned(t)
        sp = TrajectorySetpoint(phase=phase)
        sp.header.frame_id = 'odom'
        sp.position.x, sp.position.y, sp.position.z = map(float, sp_pos)
        ns = _stamp(sp.header, t)
        w.write('/trajectory/setpoint', serialize_message(sp), ns)

        birotor = t >= SWITCH_T
        osc = 0.05 * math.exp(-0.3 * max(0.0, t - SWITCH_T)) if birotor else 0.0
        err_vec = np.array([osc * math.cos(9 * t), osc * math.sin(9 * t), 0.3 * osc])
        if t >= TOUCHDOWN_T:
            pos = TOUCHDOWN_POS.copy()
        else:
            pos = sp_pos - err_vec
        od = Odometry()
        od.header.frame_id = 'odom'
        od.pose.pose.position.x, od.pose.pose.position.y, od.pose.pose.position.z = map(
            float, pos)
        tilt = math.radians(8.0) * (1 - math.exp(-(t - SWITCH_T))) if birotor else 0.0
        if t >= TOUCHDOWN_T:
            tilt = math.radians(3.0)
        od.pose.pose.orientation.x = math.sin(tilt / 2)
        od.pose.pose.orientation.w = math.cos(tilt / 2)
        ns = _stamp(od.header, t)
        w.write('/odometry/ground_truth', serialize_message(od), ns)

        cs = ControllerState(law=2 if birotor else 1, controlled_axis=1 if birotor else 0)
        cs.position_error.x, cs.position_error.y, cs.position_error.z = map(float, err_vec)
        cs.position_error_norm = float(np.linalg.norm(err_vec))
        cs.angle_error = math.radians(2.0) * math.sin(9 * t) * (osc / 0.05 if birotor else 0)
        cs.roll = math.radians(5.0) * math.sin(3 * t) if birotor else 0.0
        cs.yaw_rate = -20.0 * (1 - math.exp(-(t - SWITCH_T))) if birotor else 0.0
        cs.alpha = 0.5 * math.sin(2 * t) if birotor else 0.0
        cs.lyapunov_derivative = -abs(0.1 * math.sin(9 * t)) * osc if birotor else 0.0
        w13 = 700.0 + 30 * math.sin(9 * t)
        cs.rotor_speed_command = ([w13, 0.0, w13 + 20, 0.0] if birotor
                                  else [500.0, 500.0, 500.0, 500.0])
        sat = birotor and (i % 20 == 0)
        cs.saturated = [sat, False, False, False]
        cs.any_saturated = sat
        ns = _stamp(cs.header, t)
        w.write('/controller/state', serialize_message(cs), ns)

        if abs(t - TOUCHDOWN_T) < 0.5 / rate_hz:
            td = Touchdown(vertical_speed=0.4, horizontal_speed=0.3, tilt=math.radians(3.0))
            td.position.x, td.position.y, td.position.z = map(float, TOUCHDOWN_POS)
            ns = _stamp(td.header, t)
            w.write('/touchdown', serialize_message(td), ns)
    return w.close()


@pytest.fixture(scope='module')
def synthetic_bag(tmp_path_factory):
    bag = str(tmp_path_factory.mktemp('report') / 'synthetic_run')
    make_synthetic_run(bag)
    return bag


def test_load_run_and_summary(synthetic_bag):
    run = metrics.load_run(synthetic_bag)
    assert run.has('controller') and run.has('odom') and run.has('setpoint')
    assert len(run.controller['t']) == 1200
    assert [metrics.MODE_NAMES[m[1]] for m in run.modes] == [
        'NOMINAL', 'FAILURE_DETECTED', 'EMERGENCY_LANDING', 'LANDED', 'DISARMED']
    # transitions at the heartbeats' transition_stamp (4 ms before the heartbeat here)
    assert [round(m[0], 6) for m in run.modes] == [
        0.0, DETECT_T - 0.004, SWITCH_T - 0.004, TOUCHDOWN_T - 0.004, TOUCHDOWN_T + 0.996]
    s = metrics.compute_summary(run)
    for key in ('landed', 'landing_error_m', 'touchdown_speed_mps', 'max_tilt_deg',
                'rms_tracking_error_m', 'max_tracking_error_m', 'saturation_fraction',
                'sim_time_s'):
        assert key in s
    assert s['landed'] is True
    assert s['landing_error_m'] == pytest.approx(math.hypot(0.06, 0.08), abs=1e-9)
    assert s['touchdown_speed_mps'] == pytest.approx(0.5, abs=1e-9)
    assert s['fault_time_s'] == pytest.approx(FAULT_T, abs=1e-6)
    assert s['landing_time_s'] == pytest.approx(TOUCHDOWN_T, abs=0.011)
    assert s['tracking_window'] == 'emergency_landing'
    # window: 2.2 <= t < 10.5; the oscillation amplitude is 0.05*1.044 at its largest
    assert 0.0 < s['rms_tracking_error_m'] < s['max_tracking_error_m'] <= 0.0523
    assert s['saturation_fraction'] == pytest.approx(1 / 20, abs=0.01)
    assert s['max_tilt_deg'] == pytest.approx(8.0 * (1 - math.exp(-8.3)), abs=0.05)
    assert s['max_abs_roll_deg'] == pytest.approx(5.0, abs=0.05)
    assert s['rms_hold_error_m'] is not None  # the plan ends before touchdown: a hold
    assert s['sim_time_s'] == pytest.approx(11.99, abs=0.011)
    assert s['final_mode'] == 'DISARMED'


def test_report_cli_writes_figures_and_tables(synthetic_bag, tmp_path, capsys):
    out = tmp_path / 'rep'
    assert report.main([synthetic_bag, '--out', str(out)]) == 0
    printed = capsys.readouterr().out
    assert 'RMS tracking error' in printed and 'landing error' in printed
    names = {p.name for p in out.iterdir()}
    for name, _draw, _3d in report.PANELS:
        assert f'{name}.png' in names
    assert {'overview.png', 'summary.json', 'summary.md'} <= names
    for png in out.glob('*.png'):
        assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n' and png.stat().st_size > 10_000
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['landed'] is True and summary['landing_error_m'] == pytest.approx(0.1)


def test_panels_g_and_h_follow_the_law(synthetic_bag):
    """Under the momentum-aware LQR law there is no alpha: (g) shows the thrust, (h) the
    LQR cost decrease; under the paper's law they are the paper's alpha and dV/dt."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    run = metrics.load_run(synthetic_bag)
    titles = {}
    for case in ('paper', 'lqr'):
        if case == 'lqr':
            run.controller['law'] = np.where(run.controller['law'] == 2,
                                             report.LAW_BIROTOR_LQR, run.controller['law'])
        figure, (g, h) = plt.subplots(1, 2)
        report.panel_alpha(g, run)
        report.panel_lyapunov(h, run)
        titles[case] = (g.get_title(), h.get_title(), g.get_lines()[0].get_ydata().copy())
        plt.close(figure)
    assert 'alpha' in titles['paper'][0] and 'dV/dt' in titles['paper'][1]
    assert 'thrust' in titles['lqr'][0] and 'LQR' in titles['lqr'][1]
    np.testing.assert_allclose(titles['paper'][2], run.controller['alpha'])
    np.testing.assert_allclose(titles['lqr'][2], run.controller['thrust'])


def test_tracking_window_ends_at_touchdown(synthetic_bag):
    """Samples after the touchdown (on the ground until the run is cut) are not flight: the
    window statistics do not change with them, with or without an emergency landing mode."""
    import dataclasses

    run = metrics.load_run(synthetic_bag)
    ground = run.controller['t'] >= TOUCHDOWN_T + 0.05
    controller = {k: np.array(v, copy=True) for k, v in run.controller.items()}
    controller['position_error_norm'][ground] = 5.0
    controller['any_saturated'][ground] = True
    no_emergency = [(t, 5 if m == 2 else m, r, d) for t, m, r, d in run.modes]  # RECOVERY
    for modes in (run.modes, no_emergency):
        plain = metrics.compute_summary(dataclasses.replace(run, modes=modes))
        spoiled = metrics.compute_summary(
            dataclasses.replace(run, modes=modes, controller=controller))
        for key in ('rms_tracking_error_m', 'max_tracking_error_m', 'saturation_fraction'):
            assert spoiled[key] == plain[key], key
    assert plain['tracking_window'] == 'all' and plain['max_tracking_error_m'] < 0.06


def test_summary_of_a_bag_without_controller_state(tmp_path):
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message

    bag = str(tmp_path / 'odom_only')
    w = BagWriter(bag)
    w.add_topic('/odometry', 'nav_msgs/msg/Odometry', [])
    for i in range(10):
        w.write('/odometry', serialize_message(Odometry()), 1_000 + i)
    w.close()
    s = metrics.compute_summary(metrics.load_run(bag))
    assert s['landed'] is False and s['rms_tracking_error_m'] is None
    assert s['max_tilt_deg'] == 0.0


def _run_cli(args, cwd):
    env = dict(os.environ)
    env['PYTHONPATH'] = PKG_DIR + os.pathsep + env.get('PYTHONPATH', '')
    return subprocess.run([sys.executable, '-m', 'birotor_tools.report', *args], cwd=cwd,
                          env=env, capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize('kind', ['garbage', 'truncated_head', 'missing', 'empty'])
def test_report_unreadable_bag_is_a_clear_error(tmp_path, synthetic_bag, kind):
    bad = tmp_path / 'bad.mcap'
    if kind == 'garbage':
        bad.write_bytes(os.urandom(4096))
    elif kind == 'truncated_head':
        src = os.path.join(synthetic_bag, 'synthetic_run_0.mcap')
        with open(src, 'rb') as f:
            bad.write_bytes(f.read(200))
    elif kind == 'empty':
        bad.write_bytes(b'')
    proc = _run_cli([str(bad), '--out', str(tmp_path / 'out')], tmp_path)
    assert proc.returncode == 1, proc.stderr
    assert str(bad) in proc.stderr and 'report: error:' in proc.stderr
    assert 'Traceback' not in proc.stderr
    with pytest.raises(BagError):
        metrics.load_run(str(bad))


def test_report_on_truncated_bag_warns_and_reports(tmp_path, synthetic_bag):
    src = os.path.join(synthetic_bag, 'synthetic_run_0.mcap')
    data = open(src, 'rb').read()
    bad = tmp_path / 'cut.mcap'
    bad.write_bytes(data[:int(len(data) * 0.7)])
    proc = _run_cli([str(bad), '--out', str(tmp_path / 'out')], tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert 'truncated' in proc.stderr and str(bad) in proc.stderr
    assert 'Traceback' not in proc.stderr
    assert (tmp_path / 'out' / 'overview.png').exists()

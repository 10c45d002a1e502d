"""bench_floor.py (the graph's message pattern with no work in it) runs and reports."""

from pathlib import Path
import re
import subprocess
import sys

from birotor_testing import child_environment

SCRIPT = Path(__file__).resolve().parents[3] / 'tools' / 'bench_floor.py'


def test_floor_runs_lock_step_and_prints_a_row():
    result = subprocess.run(
        [sys.executable, str(SCRIPT), '--steps', '100', '--messages', 'raw', '--layout',
         'composed', '--cpu-placement', 'auto'], env=child_environment(), capture_output=True,
        text=True, timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
    rows = [line for line in result.stdout.splitlines() if line.startswith('| raw |')]
    assert len(rows) == 1, result.stdout
    cells = [cell.strip() for cell in rows[0].strip('|').split('|')]
    assert cells[1:3] == ['composed', 'auto'], rows
    assert float(cells[3]) > 0.0 and float(cells[4]) > 0.0, rows
    assert re.search(r'controller\+mode_manager\+planner \d+', cells[5]), cells[5]
    # every role process stopped on SIGINT and said how often it woke
    assert result.stderr.count('wake-ups') == 3, result.stderr[-2000:]


def test_floor_refuses_too_few_steps():
    result = subprocess.run([sys.executable, str(SCRIPT), '--steps', '10'],
                            env=child_environment(), capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and '--steps must be at least 100' in result.stderr

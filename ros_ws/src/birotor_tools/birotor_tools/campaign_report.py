"""A campaign's report: recovery-rate figures, the landing-error distribution, worst samples.

Plain Python with matplotlib (Agg, no display). From the rows of results.parquet it writes
into report/:

* ``recovery_<key>.png``: the recovery rate over each varied or grid key (per value, or per
  equal-width bin of a continuous key), with its 95 % Wilson interval;
* ``heatmap_<key1>__<key2>.png``: the recovery rate over each pair of keys;
* ``landing_error.png``: the distribution of the landing error of the samples that landed;
* ``worst_samples.md``: the samples that did not recover and the largest landing errors.

A campaign without a fault (a false-alarm campaign: fault-free flight, nothing to recover
from) gets, instead of the recovery figures:

* ``detector_max_score.png``: the distribution of the largest score the failure detector
  reached per run, against its flag threshold, with the false alarms and the hours flown;
* ``false_alarms.md``: the same numbers and the runs that alarmed, if any.
"""

from __future__ import annotations

from pathlib import Path
import re

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from birotor_control.failure_detector import FailureDetectorConfig  # noqa: E402
from birotor_tools.campaign import (  # noqa: E402
    Campaign,
    false_alarm_stats,
    groups,
    rate_table,
    recovered,
)

WORST = 20


def _file_key(key: str) -> str:
    return re.sub(r'[^A-Za-z0-9_]+', '_', key).strip('_')


def _rate_plot(path: Path, key: str, rows: list[dict]) -> None:
    labels, rates, low, high = [], [], [], []
    for entry in rate_table(rows, key, n_bins=8):
        if not entry['runs']:
            continue
        rate = entry['recovery_rate']
        a, b = entry['recovery_rate_ci95']
        labels.append(f"{entry['value']}\nn={entry['runs']}")
        rates.append(100 * rate)
        low.append(max(0.0, 100 * (rate - a)))
        high.append(max(0.0, 100 * (b - rate)))
    fig, ax = plt.subplots(figsize=(7, 3.6))
    x = np.arange(len(labels))
    ax.bar(x, rates, yerr=[low, high], capsize=3, color='tab:blue', alpha=0.8)
    ax.set_xticks(x, labels, rotation=30, ha='right', fontsize=8)
    ax.set_ylim(0, 105)
    ax.set_ylabel('recovered (%)')
    ax.set_xlabel(key)
    ax.set_title(f'recovery rate over {key} (95 % Wilson interval)')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _heatmap(path: Path, key_x: str, key_y: str, rows: list[dict]) -> None:
    gx = groups([r.get(key_x) for r in rows], n_bins=6)
    gy = groups([r.get(key_y) for r in rows], n_bins=6)
    rate = np.full((len(gy), len(gx)), np.nan)
    count = np.zeros((len(gy), len(gx)), dtype=int)
    for j, (_lx, mx) in enumerate(gx):
        for i, (_ly, my) in enumerate(gy):
            chosen = [r for r in rows if mx(r.get(key_x)) and my(r.get(key_y))]
            count[i, j] = len(chosen)
            if chosen:
                rate[i, j] = 100 * sum(recovered(r) for r in chosen) / len(chosen)
    fig, ax = plt.subplots(figsize=(6.5, 4.8))
    image = ax.imshow(rate, origin='lower', vmin=0, vmax=100, cmap='RdYlGn', aspect='auto')
    for i in range(rate.shape[0]):
        for j in range(rate.shape[1]):
            if count[i, j]:
                ax.text(j, i, f'{rate[i, j]:.0f}\nn={count[i, j]}', ha='center', va='center',
                        fontsize=7)
    ax.set_xticks(range(len(gx)), [label for label, _ in gx], rotation=30, ha='right',
                  fontsize=7)
    ax.set_yticks(range(len(gy)), [label for label, _ in gy], fontsize=7)
    ax.set_xlabel(key_x)
    ax.set_ylabel(key_y)
    fig.colorbar(image, ax=ax, label='recovered (%)')
    ax.set_title('recovery rate')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _landing_error(path: Path, rows: list[dict]) -> None:
    errors = np.array([r['landing_error_m'] for r in rows
                       if r.get('landing_error_m') is not None])
    fig, ax = plt.subplots(figsize=(6.5, 3.6))
    if errors.size:
        ax.hist(errors, bins=min(50, max(5, errors.size // 5)), color='tab:blue', alpha=0.8)
        for q, style in ((50, '--'), (95, ':')):
            value = float(np.percentile(errors, q))
            ax.axvline(value, color='k', linestyle=style, label=f'{q}th percentile {value:.3f} m')
        ax.legend(fontsize=8)
    else:
        ax.text(0.5, 0.5, 'no sample landed', ha='center', transform=ax.transAxes)
    ax.set_xlabel('landing error (m, horizontal, touchdown to the planned point)')
    ax.set_ylabel('samples')
    ax.set_title(f'landing error of the {errors.size} samples that touched down')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _worst(path: Path, campaign: Campaign, rows: list[dict]) -> None:
    keys = campaign.keys

    def badness(row: dict) -> tuple:
        error = row.get('landing_error_m')
        return (recovered(row), -(error if error is not None else np.inf))

    worst = sorted(rows, key=badness)[:WORST]
    head = ['sample_id', *keys, 'landed', 'landing_error_m', 'touchdown_speed_mps',
            'max_tilt_deg', 'error']
    lines = [f'# {campaign.name}: the {len(worst)} worst samples', '',
             'Not recovered first, then by landing error. Fly one through the graph with '
             '`ros2 run birotor_tools scenario failing/<sample_id>.yaml`.', '',
             '| ' + ' | '.join(head) + ' |', '|' + ' --- |' * len(head)]
    for row in worst:
        cells = []
        for name in head:
            value = row.get(name)
            if name == 'error':
                value = value.strip().splitlines()[-1][:80] if value else ''
            elif isinstance(value, float):
                value = f'{value:.4g}'
            cells.append(str(value).replace('|', '/'))
        lines.append('| ' + ' | '.join(cells) + ' |')
    path.write_text('\n'.join(lines) + '\n')


def _false_alarm_report(folder: Path, campaign: Campaign, rows: list[dict]) -> list[Path]:
    """detector_max_score.png and false_alarms.md of a campaign without a fault."""
    stats = false_alarm_stats(rows)
    threshold = FailureDetectorConfig().threshold_sigma
    scores = np.array([r['detector_max_score'] for r in rows
                       if r.get('detector_max_score') is not None])
    heading = (f"{stats['false_alarms']} false alarms in {len(rows)} runs, "
               f"{stats['flight_hours']:.2f} h of fault-free flight")
    fig, ax = plt.subplots(figsize=(6.5, 3.6))
    if scores.size:
        ax.hist(scores, bins=min(50, max(5, scores.size // 5)), color='tab:blue', alpha=0.8)
    ax.axvline(threshold, color='tab:red', linestyle='--', label=f'flag threshold {threshold:g}')
    ax.legend(fontsize=8)
    ax.set_xlabel('largest detector score of the run ((loss - band) / sigma)')
    ax.set_ylabel(f'runs ({scores.size} with a score)')
    ax.set_title(heading, fontsize=9)
    fig.tight_layout()
    fig.savefig(folder / 'detector_max_score.png', dpi=110)
    plt.close(fig)
    alarmed = [r for r in rows if r.get('false_alarms') or r.get('error')]
    lines = [f'# {campaign.name}: false alarms', '', heading + '.', '',
             f"Runs with a false alarm: {stats['runs_with_false_alarms']}; runs that raised: "
             f"{sum(bool(r.get('error')) for r in rows)}; largest detector score: "
             + (f'{scores.max():.2f}' if scores.size else '-')
             + f' (flag threshold {threshold:g}; a flag also needs the loss estimate >= the '
             'floor, the signature to explain the residual, and the dwell).', '']
    if alarmed:
        lines += ['| sample_id | false_alarms | detected_motor | detector_decision | error |',
                  '| --- | --- | --- | --- | --- |']
        for row in alarmed:
            error = (row.get('error') or '').strip().splitlines()
            lines.append(f"| {row['sample_id']} | {row.get('false_alarms')} | "
                         f"{row.get('detected_motor')} | {row.get('detector_decision')} | "
                         f"{error[-1][:80] if error else ''} |")
        lines.append('')
        lines.append('Fly one through the graph with '
                     '`ros2 run birotor_tools scenario failing/<sample_id>.yaml`.')
    (folder / 'false_alarms.md').write_text('\n'.join(lines) + '\n')
    return [folder / 'detector_max_score.png', folder / 'false_alarms.md']


def write_report(folder: Path, campaign: Campaign, rows: list[dict]) -> list[Path]:
    """Write the figures and the worst-samples table; returns the files written."""
    folder.mkdir(parents=True, exist_ok=True)
    if campaign.sample(0).data.get('fault') is None:
        return _false_alarm_report(folder, campaign, rows)
    written = []
    keys = campaign.keys
    for key in keys:
        path = folder / f'recovery_{_file_key(key)}.png'
        _rate_plot(path, key, rows)
        written.append(path)
    for i, key_x in enumerate(keys):
        for key_y in keys[i + 1:]:
            path = folder / f'heatmap_{_file_key(key_x)}__{_file_key(key_y)}.png'
            _heatmap(path, key_x, key_y, rows)
            written.append(path)
    _landing_error(folder / 'landing_error.png', rows)
    _worst(folder / 'worst_samples.md', campaign, rows)
    written += [folder / 'landing_error.png', folder / 'worst_samples.md']
    return written

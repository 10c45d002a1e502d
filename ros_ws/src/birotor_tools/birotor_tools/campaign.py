"""Campaigns: many failures flown by the in-process engine, on a process pool or Dask.

Plain Python (no ROS). A campaign file (YAML, shipped in ros_ws/campaigns/) names a base
scenario, a seed, a number of samples and what varies, by dotted scenario key with optional
list indices (``initial.position_m[2]``, ``mission.waypoints_m[1][2]``)::

    name: latency_envelope
    base: demo_inflight_failure     # a shipped scenario's name, or a path
    seed: 1
    samples: 100                    # per grid cell when there is a grid
    set:                            # fixed overrides of the base (optional)
      success.landing_tolerance_m: 0.2
    vary:                           # drawn per sample, in the order written
      fault.detection_latency_s: {uniform: [0.0, 0.3]}
      fault.motor: {choice: [1, 2, 3, 4]}
      seed: {integers: [0, 1000000]}
    grid:                           # optional full-factorial keys
      controller.emergency_law: [paper, momentum]

A key may name several scenario keys, separated by commas, that take the same value
(``initial.position_m[2], mission.waypoints_m[0][2]``: start and hold at the drawn altitude).
Distributions: ``uniform: [low, high]``, ``loguniform: [low, high]`` (low > 0), ``normal:
[mean, std]``, ``integers: [low, high]`` (high exclusive, as numpy's), ``choice: [v, ...]``.
Unknown keys and bad ranges are errors naming the key.

Reproducible samples: sample ``i`` (0-based over grid cells x samples; its id ``s000042``)
is draw ``k = i mod samples`` of grid cell ``i div samples``; it draws its values from
``numpy.random.SeedSequence(seed, spawn_key=(k,))`` (the k-th child of the campaign seed), so a
sample id and the file give its scenario, whatever ran it and in which order. Every grid cell
sees the same draws (common random numbers): two cells differ only in their grid keys, which
makes comparisons between them (e.g. two laws on the same 100 noise seeds) paired. A
sample's run id adds a hash of its scenario, so a resumed campaign never mixes two files.

Running (python-adaptive's runner shape): one executor seam, `ensure_executor`, takes a
concurrent.futures.Executor or a distributed.Client; at most 2 x cores samples are in flight;
a sample that raises is a row with its traceback, not a dead campaign. Rows are written by this
(parent) process as they finish: each row at once as one JSON line of a journal
(``results.journal.jsonl``, flushed per row), and at least every second the rows of the
journal as one Parquet batch into ``results.parquet/`` with pyarrow.dataset.write_dataset
(append: a fresh basename per batch), the journal then emptied; on Ctrl-C or SIGTERM the
batch is written at once. A kill (SIGKILL, a crash) so loses only the samples in flight: the
next run moves the journal's rows into a batch first. Resuming is a set difference: the ids
already on disk are skipped, the rest submitted.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Mapping
import concurrent.futures as cf
import copy
import dataclasses
from dataclasses import dataclass, field
import datetime as _dt
import hashlib
import importlib.metadata
import itertools
import json
import math
import os
from pathlib import Path
import platform
import re
import shutil
import signal
import sys
import time
import traceback
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml

if TYPE_CHECKING:  # imported where used: a campaign without results needs no pyarrow
    from types import FrameType

    import pyarrow as pa
    from tqdm import tqdm

    from birotor_tools.engine import EngineRun

from birotor_tools.scenario import (
    SCHEMA,
    Scenario,
    ScenarioError,
    build_scenario,
    find_scenario,
    resolve_hover,
)

__all__ = ['Campaign', 'CampaignError', 'Sample', 'ensure_executor', 'format_tables',
           'load_campaign', 'make_executor', 'run_campaign', 'run_sample', 'wilson_interval']


class CampaignError(ValueError):
    """A campaign file or output directory that cannot run; the message names the key."""


TOP_KEYS = ('name', 'description', 'base', 'seed', 'samples', 'set', 'vary', 'grid')
DISTRIBUTIONS = ('uniform', 'loguniform', 'normal', 'integers', 'choice')
# The row's metric columns, in this order, then any further scalar summary keys.
METRICS = ('landed', 'landed_within_tolerance', 'landing_error_m', 'touchdown_speed_mps',
           'max_tilt_deg', 'max_tracking_error_m', 'detection_time_s', 'min_altitude_m')
#: Columns that measure the machine, not the flight: they differ between runs of a sample.
TIMING_COLUMNS = ('wall_time_s', 'cpu_time_s', 'real_time_factor')
RESULTS_DIR = 'results.parquet'
JOURNAL = 'results.journal.jsonl'
FLUSH_PERIOD_S = 1.0
#: Dask settings of `--dask local`. A sample is one long task that holds the GIL, so the
#: worker's statistical profiler (a stack sample every 10 ms, taken in the event-loop thread)
#: and the event-loop health tick (every 20 ms in the worker, the nanny and the scheduler)
#: only take the GIL and CPU from the samples; the tick still warns of a loop blocked 3 s.
LOCAL_CLUSTER_CONFIG = {'distributed.worker.profile.enabled': False,
                        'distributed.admin.tick.interval': '1s'}

_PART = re.compile(r'([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$')
_INDEX = re.compile(r'\[(\d+)\]')


# ------------------------------------------------------------------------------ keys
def parse_key(key: str) -> list[str | int]:
    """``'initial.position_m[2]'`` -> ``['initial', 'position_m', 2]``; CampaignError if bad."""
    if not isinstance(key, str) or not key:
        raise CampaignError(f'{key!r}: a key is a dotted scenario key such as initial.roll_rad')
    path: list[str | int] = []
    for part in key.split('.'):
        match = _PART.fullmatch(part)
        if match is None:
            raise CampaignError(f'{key}: not a dotted scenario key (e.g. initial.position_m[2])')
        path.append(match.group(1))
        path.extend(int(i) for i in _INDEX.findall(match.group(2)))
    return path


def targets(key: str) -> list[str]:
    """The scenario keys a campaign key sets: one, or several separated by commas."""
    return [part.strip() for part in key.split(',')] if isinstance(key, str) else [key]


def check_key(key: str) -> None:
    """Check a campaign key (one or several dotted keys) against the scenario SCHEMA."""
    for target in targets(key):
        _check_one_key(target)


def _check_one_key(key: str) -> list[str | int]:
    path = parse_key(key)
    spec: Any = SCHEMA
    for i, part in enumerate(path):
        if isinstance(part, int):
            spec = None  # inside a list: the scenario's own check decides
            continue
        if isinstance(spec, dict):
            if part not in spec:
                where = '.'.join(str(p) for p in path[:i]) or 'the scenario'
                raise CampaignError(f'{key}: unknown scenario key {part!r} in {where} (known: '
                                    f'{", ".join(spec)})')
            spec = spec[part]
        # below a key the schema does not detail (dict, _ANY): the scenario checks the value
        elif spec is not None and not isinstance(spec, dict):
            spec = None
    return path


def set_key(data: dict, key: str, value: Any) -> None:
    """Set a dotted key in a scenario mapping in place; mappings on the way are created."""
    path = parse_key(key)
    node: Any = data
    for i, part in enumerate(path[:-1]):
        nxt = path[i + 1]
        if isinstance(part, int):
            node = _list_item(node, part, key, path[:i])
            continue
        if not isinstance(node, dict):
            raise CampaignError(f'{key}: {_name(path[:i])} is not a mapping')
        if part not in node or node[part] is None:
            if isinstance(nxt, int):
                raise CampaignError(f'{key}: the base scenario has no list {_name(path[:i + 1])}'
                                    ' (give one under set:)')
            node[part] = {}
        node = node[part]
    last = path[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or not 0 <= last < len(node):
            raise CampaignError(f'{key}: index {last} is outside {_name(path[:-1])}')
        node[last] = value
    else:
        if not isinstance(node, dict):
            raise CampaignError(f'{key}: {_name(path[:-1])} is not a mapping')
        node[last] = value


def _list_item(node: Any, index: int, key: str, path: list) -> Any:
    if not isinstance(node, list) or not 0 <= index < len(node):
        raise CampaignError(f'{key}: index {index} is outside {_name(path)}')
    return node[index]


def _name(path: list) -> str:
    text = ''
    for part in path:
        text += f'[{part}]' if isinstance(part, int) else (f'.{part}' if text else part)
    return text


# ---------------------------------------------------------------------- distributions
@dataclass(frozen=True)
class Distribution:
    """One varied key: kind (uniform, loguniform, normal, integers, choice) and its args."""

    key: str
    kind: str
    args: tuple

    def draw(self, rng: np.random.Generator) -> Any:
        """One value (a plain Python number or a choice's own value)."""
        a = self.args
        if self.kind == 'uniform':
            return float(rng.uniform(a[0], a[1]))
        if self.kind == 'loguniform':
            return float(math.exp(rng.uniform(math.log(a[0]), math.log(a[1]))))
        if self.kind == 'normal':
            return float(rng.normal(a[0], a[1]))
        if self.kind == 'integers':
            return int(rng.integers(a[0], a[1]))
        return copy.deepcopy(a[int(rng.integers(len(a)))])

    def extremes(self) -> list[Any]:
        """Values to try at load time (ends of the range, each choice)."""
        a = self.args
        if self.kind == 'normal':
            return [a[0]]
        if self.kind == 'integers':
            return [a[0], a[1] - 1]
        return list(a)


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(
        value)


def parse_distribution(key: str, spec: Any) -> Distribution:
    """``{uniform: [lo, hi]}`` etc. -> Distribution; CampaignError naming the key if bad."""
    where = f'vary.{key}'
    if not isinstance(spec, Mapping) or len(spec) != 1:
        raise CampaignError(f'{where}: one of {", ".join(DISTRIBUTIONS)} with its arguments, '
                            f'e.g. {{uniform: [0.0, 1.0]}}, got {spec!r}')
    (kind, args), = spec.items()
    if kind not in DISTRIBUTIONS:
        raise CampaignError(f'{where}: unknown distribution {kind!r} (known: '
                            f'{", ".join(DISTRIBUTIONS)})')
    if not isinstance(args, list) or not args:
        raise CampaignError(f'{where}.{kind}: a list of arguments, got {args!r}')
    if kind == 'choice':
        return Distribution(key, kind, tuple(args))
    if len(args) != 2 or not all(_number(v) for v in args):
        raise CampaignError(f'{where}.{kind}: two finite numbers, got {args!r}')
    lo, hi = args
    if kind == 'uniform' and not lo <= hi:
        raise CampaignError(f'{where}.uniform: low {lo} > high {hi}')
    if kind == 'loguniform' and not 0 < lo <= hi:
        raise CampaignError(f'{where}.loguniform: needs 0 < low <= high, got {args!r}')
    if kind == 'normal' and hi < 0:
        raise CampaignError(f'{where}.normal: std {hi} < 0')
    if kind == 'integers':
        if not (isinstance(lo, int) and isinstance(hi, int)) or lo >= hi:
            raise CampaignError(f'{where}.integers: integers low < high (high exclusive), '
                                f'got {args!r}')
    return Distribution(key, kind, (lo, hi))


# --------------------------------------------------------------------------- campaign
@dataclass(frozen=True)
class Sample:
    """One sample: its index, id, the values of the varied and grid keys, its scenario."""

    index: int
    sample_id: str
    values: dict
    data: dict
    run_id: str


@dataclass(frozen=True)
class Campaign:
    """A validated campaign file (see the module docstring)."""

    name: str
    path: Path
    text: str
    base_path: Path
    base_data: dict
    seed: int
    samples: int
    fixed: dict = field(default_factory=dict)
    vary: tuple[Distribution, ...] = ()
    grid: tuple[tuple[str, tuple], ...] = ()
    repo_root: Path = Path('.')

    @property
    def cells(self) -> list[dict]:
        """The grid's cells (full factorial), [{}] without a grid."""
        keys = [k for k, _ in self.grid]
        return [dict(zip(keys, combo, strict=True))
                for combo in itertools.product(*(v for _, v in self.grid))]

    @property
    def size(self) -> int:
        """Total number of samples: samples per cell x cells."""
        return self.samples * len(self.cells)

    @property
    def keys(self) -> list[str]:
        """The row's value columns: the grid keys then the varied keys (the first scenario
        key of a key that names several)."""
        return [targets(k)[0] for k, _ in self.grid] + [targets(d.key)[0] for d in self.vary]

    @property
    def digest(self) -> str:
        """Hash of what decides the samples (file text, base scenario, samples per cell)."""
        blob = json.dumps([self.text, self.base_data, self.samples], sort_keys=True,
                          default=str)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    def sample(self, index: int) -> Sample:
        """Sample `index` (0 <= index < size): the same values for the same file and index."""
        if not 0 <= index < self.size:
            raise IndexError(f'sample {index} is outside 0..{self.size - 1}')
        cell = self.cells[index // self.samples]
        draw = index % self.samples
        rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(draw,)))
        values = dict(cell)
        for dist in self.vary:
            values[dist.key] = dist.draw(rng)
        sample_id = f's{index:06d}'
        data = self.scenario_data(values, sample_id)
        blob = json.dumps(data, sort_keys=True, default=str).encode()
        run_id = f'{sample_id}-{hashlib.sha256(blob).hexdigest()[:12]}'
        return Sample(index, sample_id, values, data, run_id)

    def scenario_data(self, values: Mapping[str, Any], sample_id: str = 'check') -> dict:
        """The base scenario with `set`, then `values` applied; name <campaign>-<sample_id>."""
        data = copy.deepcopy(self.base_data)
        for key, value in [*self.fixed.items(), *values.items()]:
            for target in targets(key):
                set_key(data, target, copy.deepcopy(value))
        data['name'] = f'{self.name}-{sample_id}'
        return data


def find_base(base: str, campaign_path: Path, repo_root: Path) -> Path:
    """A path relative to the campaign file, or what scenario.find_scenario finds (a path,
    or a shipped scenario's name)."""
    beside = campaign_path.parent / base
    if beside.is_file():
        return beside.resolve()
    try:
        path = find_scenario(base, repo_root)
    except ScenarioError as error:
        raise CampaignError(f'base: {error}') from None
    if not path.is_file():
        raise CampaignError(f'base: {base!r} is neither a shipped scenario nor a file')
    return path.resolve()


def load_campaign(path: str | Path, repo_root: str | Path) -> Campaign:
    """Read and validate a campaign file; CampaignError names the offending key."""
    path = Path(path)
    try:
        text = path.read_text()
        data = yaml.safe_load(text)
    except OSError as error:
        raise CampaignError(f'cannot read campaign {path}: {error}') from None
    except yaml.YAMLError as error:
        raise CampaignError(f'{path}: not valid YAML: {error}') from None
    try:
        return parse_campaign(data, text, path, Path(repo_root))
    except (CampaignError, ScenarioError) as error:
        raise CampaignError(f'{path}: {error}') from None


def parse_campaign(data: Any, text: str, path: Path, repo_root: Path) -> Campaign:
    """Validate a campaign mapping (see load_campaign)."""
    if not isinstance(data, dict):
        raise CampaignError('a campaign is a mapping of keys')
    for key in data:
        if key not in TOP_KEYS:
            raise CampaignError(f'{key}: unknown key (known: {", ".join(TOP_KEYS)})')
    for required in ('name', 'base', 'samples'):
        if required not in data:
            raise CampaignError(f'{required}: missing (required)')
    name = data['name']
    if not isinstance(name, str) or not re.fullmatch(r'[A-Za-z0-9_-]+', name):
        raise CampaignError(f'name: {name!r} may hold only letters, digits, - and _')
    seed = data.get('seed', 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise CampaignError(f'seed: an integer >= 0, got {seed!r}')
    samples = data['samples']
    if not isinstance(samples, int) or isinstance(samples, bool) or samples < 1:
        raise CampaignError(f'samples: an integer >= 1, got {samples!r}')
    if not isinstance(data['base'], str):
        raise CampaignError(f"base: a scenario name or path, got {data['base']!r}")
    base_path = find_base(data['base'], path, repo_root)
    base_data = yaml.safe_load(base_path.read_text())
    if not isinstance(base_data, dict):
        raise CampaignError(f'base: {base_path} is not a scenario mapping')

    sections = {}
    for section in ('set', 'vary', 'grid'):
        value = data.get(section) or {}
        if not isinstance(value, dict):
            raise CampaignError(f'{section}: a mapping of dotted scenario keys')
        for key in value:
            try:
                check_key(key)
            except CampaignError as error:
                raise CampaignError(f'{section}.{error}') from None
        sections[section] = value
    repeated = (set(sections['vary']) & set(sections['grid'])) | (
        set(sections['set']) & (set(sections['vary']) | set(sections['grid'])))
    if repeated:
        raise CampaignError(f'{sorted(repeated)[0]}: given in more than one of set, vary, grid')
    vary = tuple(parse_distribution(k, v) for k, v in sections['vary'].items())
    grid = []
    for key, values in sections['grid'].items():
        if not isinstance(values, list) or not values:
            raise CampaignError(f'grid.{key}: a non-empty list of values, got {values!r}')
        grid.append((key, tuple(values)))
    campaign = Campaign(name=name, path=path.resolve(), text=text, base_path=base_path,
                        base_data=base_data, seed=seed, samples=samples,
                        fixed=dict(sections['set']), vary=vary, grid=tuple(grid),
                        repo_root=repo_root)
    _check_values(campaign)
    return campaign


def _check_values(campaign: Campaign) -> None:
    """Build the scenario at each range end and choice of every key: a bad range names it."""
    base_values = {d.key: d.extremes()[0] for d in campaign.vary}
    base_values.update(campaign.cells[0])
    trials: list[tuple[str, str, Any]] = [('set', '', None)]
    trials += [('vary', d.key, v) for d in campaign.vary for v in d.extremes()]
    trials += [('grid', k, v) for k, values in campaign.grid for v in values]
    for section, key, value in trials:
        values = dict(base_values)
        if key:
            values[key] = value
        try:
            scenario = build_scenario(campaign.scenario_data(values), campaign.base_path,
                                      campaign.repo_root)
            resolve_hover(scenario)
        except (ScenarioError, CampaignError, ValueError) as error:
            if not key:
                raise CampaignError(f'set: the base with these overrides cannot run: {error}'
                                    ) from None
            raise CampaignError(f'{section}.{key}: the value {value!r} cannot run: {error}'
                                ) from None


# ----------------------------------------------------------------------------- worker
def _default_runner(scenario: Scenario) -> EngineRun:
    from birotor_tools.engine import run_scenario  # imported in the worker process
    return run_scenario(scenario)


def run_sample(task: tuple, runner: Callable | None = None) -> dict:
    """
    Fly one sample in this process (a top-level function, so pools can pickle it).

    task = (run_id, sample_id, scenario data, base path, repo root). Returns the row: the
    engine's scalar summary keys, sim_time_s, wall_time_s, cpu_time_s, and error (None, or
    the traceback when the run raised: a failure is data). Floating-point errors raise
    (np.seterr) instead of producing NaNs that would pass for results; an underflow (a
    result too small for a double, rounded to a subnormal or 0, never a NaN) does not, as in
    the graph's nodes.
    """
    run_id, sample_id, data, base_path, repo_root = task
    np.seterr(all='raise', under='ignore')
    start, cpu_start = time.perf_counter(), time.process_time()
    row: dict[str, Any] = {'run_id': run_id, 'sample_id': sample_id, 'error': None}
    try:
        scenario = build_scenario(data, Path(base_path), Path(repo_root))
        resolve_hover(scenario)
        result = (runner or _default_runner)(scenario)
        summary = dict(result.summary)
        for key, value in summary.items():
            if value is None or isinstance(value, (bool, int, float, str)):
                row[key] = value
        row['sim_time_s'] = float(result.sim_time_s)
    except Exception:  # noqa: BLE001 - a failed sample is a row, the campaign goes on
        row['error'] = traceback.format_exc(limit=8)[-4000:]
        row['landed'] = False
        row['landed_within_tolerance'] = False
    row['wall_time_s'] = time.perf_counter() - start
    row['cpu_time_s'] = time.process_time() - cpu_start  # the worker's CPU, whatever the load
    return row


# -------------------------------------------------------------------------- executors
def _is_dask_client(obj: Any) -> bool:
    module = type(obj).__module__
    return module.startswith('distributed') and type(obj).__name__ == 'Client'


def ensure_executor(executor: Any, workers: int | None = None) -> tuple[cf.Executor, bool]:
    """
    The one executor seam: (executor, owned) from None, an Executor or a distributed.Client.

    None builds a local process pool of `workers` (owned: shut down when the campaign ends);
    a distributed.Client becomes its concurrent.futures executor; anything else is TypeError.
    """
    if executor is None:
        return cf.ProcessPoolExecutor(max_workers=workers or os.cpu_count() or 1), True
    if isinstance(executor, cf.Executor):
        return executor, False
    if _is_dask_client(executor):
        return executor.get_executor(pure=False), False
    raise TypeError(f'executor must be a concurrent.futures.Executor or a distributed.Client, '
                    f'got {type(executor).__name__}')


def executor_cores(executor: Any) -> int:
    """How many samples the executor runs at once (to bound the work in flight)."""
    if _is_dask_client(executor):
        return max(1, sum(executor.nthreads().values()))
    client = getattr(executor, '_client', None)
    if client is not None and _is_dask_client(client):
        return executor_cores(client)
    return max(1, int(getattr(executor, '_max_workers', None) or os.cpu_count() or 1))


@dataclass
class ExecutorHandle:
    """What make_executor built: the executor passed to run_campaign, and how to close it."""

    executor: Any
    description: str
    close: Callable[[], None] = lambda: None


def make_executor(workers: int | None = None, dask: str | None = None) -> ExecutorHandle:
    """
    The executor of the command line: None -> a local process pool (the default),
    'local' -> a Dask LocalCluster on 127.0.0.1 (no dashboard, LOCAL_CLUSTER_CONFIG), else
    a scheduler address (its workers keep the settings they were started with).

    The only place that imports dask.
    """
    workers = workers or os.cpu_count() or 1
    if dask is None:
        pool = cf.ProcessPoolExecutor(max_workers=workers)
        return ExecutorHandle(pool, f'process pool, {workers} workers',
                              lambda: pool.shutdown(cancel_futures=True))
    from dask import config as dask_config
    from distributed import Client, LocalCluster
    if dask == 'local':
        # the scheduler and nannies read the settings here; each nanny hands them to its worker
        with dask_config.set(LOCAL_CLUSTER_CONFIG):
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   host='127.0.0.1', dashboard_address=None,
                                   scheduler_port=0, silence_logs=40)
        client = Client(cluster)

        def close() -> None:
            client.close()
            cluster.close()
        return ExecutorHandle(client, f'dask LocalCluster, {workers} workers', close)
    client = Client(dask)
    cores = sum(client.nthreads().values())
    return ExecutorHandle(client, f'dask scheduler {dask}, {cores} threads', client.close)


# ----------------------------------------------------------------------------- storage
def read_rows(out_dir: Path) -> list[dict]:
    """Every row written so far (all batch files), as dicts; [] when there are none."""
    files = sorted((out_dir / RESULTS_DIR).glob('*.parquet'))
    if not files:
        return []
    import pyarrow.parquet as pq
    rows: list[dict] = []
    for file in files:
        rows.extend(pq.read_table(file).to_pylist())
    return rows


def read_table(out_dir: Path) -> pa.Table:
    """The results as one pyarrow Table (schemas of the batch files unified)."""
    import pyarrow as pa
    import pyarrow.dataset as ds
    files = sorted(str(f) for f in (out_dir / RESULTS_DIR).glob('*.parquet'))
    if not files:
        return pa.table({})
    schema = pa.unify_schemas([ds.dataset(f, format='parquet').schema for f in files],
                              promote_options='permissive')
    return ds.dataset(files, schema=schema, format='parquet').to_table()


def _column_type(values: list[Any]) -> pa.DataType:
    import pyarrow as pa
    seen = {type(v) for v in values if v is not None}
    if not seen:  # no value in this batch: another batch's file gives the type
        return pa.null()
    if seen == {bool}:
        return pa.bool_()
    if seen <= {int}:
        return pa.int64()
    if seen <= {int, float}:
        return pa.float64()
    return pa.string()


def _schema(rows: list[dict], keys: list[str]) -> pa.Schema:
    """Column order and types: ids, values, seed, metrics, extra summary keys, times, error."""
    import pyarrow as pa
    names: list[str] = list(dict.fromkeys(['sample_id', *keys, 'seed', *METRICS]))
    for row in rows:
        names += [k for k in row if k not in names]
    fixed = {'sample_id': pa.string(), 'run_id': pa.string(), 'error': pa.string(),
             'landed': pa.bool_(), 'landed_within_tolerance': pa.bool_(),
             'seed': pa.int64(), 'wall_time_s': pa.float64(), 'cpu_time_s': pa.float64(),
             'sim_time_s': pa.float64()}
    fixed.update({m: pa.float64() for m in METRICS if m not in fixed})
    return pa.schema([(n, fixed.get(n) or _column_type([r.get(n) for r in rows]))
                      for n in names])


def write_batch(out_dir: Path, rows: list[dict], keys: list[str], batch: int) -> None:
    """
    Append one batch as a new Parquet file (write_dataset, a fresh basename per batch).

    The file is written under .incoming/ and renamed into results.parquet/ once complete, so a
    kill while writing leaves no partial file among the results.
    """
    if not rows:
        return
    import pyarrow as pa
    import pyarrow.dataset as ds
    schema = _schema(rows, keys)
    columns = {}
    for name in schema.names:
        values = [r.get(name) for r in rows]
        if pa.types.is_string(schema.field(name).type):
            values = [None if v is None else (v if isinstance(v, str) else json.dumps(v))
                      for v in values]
        columns[name] = values
    table = pa.table(columns, schema=schema)
    stamp = f'{time.time_ns()}-{os.getpid()}-{batch:05d}'
    incoming = out_dir / '.incoming' / stamp
    ds.write_dataset(table, incoming, format='parquet',
                     basename_template=f'part-{stamp}-{{i}}.parquet',
                     existing_data_behavior='overwrite_or_ignore')
    (out_dir / RESULTS_DIR).mkdir(exist_ok=True)
    for part in incoming.glob('*.parquet'):
        part.rename(out_dir / RESULTS_DIR / part.name)
    incoming.rmdir()


def _json_value(value: Any) -> Any:
    """A numpy scalar as its Python value (json.dumps refuses it)."""
    if hasattr(value, 'item'):
        return value.item()
    raise TypeError(f'{type(value).__name__} is not a result value')


class Journal:
    """The finished rows not yet in a Parquet batch: one JSON line each, flushed as it comes,
    so a kill loses no finished row (module docstring)."""

    def __init__(self, out_dir: Path) -> None:
        self._file = (out_dir / JOURNAL).open('a', encoding='utf-8')

    def append(self, row: dict) -> None:
        """Write one row (flushed to the OS, which keeps it when this process dies)."""
        self._file.write(json.dumps(row, default=_json_value) + '\n')
        self._file.flush()

    def clear(self) -> None:
        """Forget the rows: call once their batch is on disk."""
        self._file.truncate(0)

    def close(self) -> None:
        """Close the file; an empty journal is removed."""
        self._file.close()
        path = Path(self._file.name)
        if path.is_file() and path.stat().st_size == 0:
            path.unlink()


def recover_journal(out_dir: Path, keys: list[str], done: set[str]) -> list[dict]:
    """The rows a killed run left in its journal (those not already in a batch, and not the
    line the kill cut short), written as one batch; the journal is then removed."""
    path = out_dir / JOURNAL
    if not path.is_file():
        return []
    rows: list[dict] = []
    for line in path.read_text(encoding='utf-8').splitlines():
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            continue  # the last line, cut short by the kill
        if row.get('sample_id') not in done:
            done.add(row['sample_id'])
            rows.append(row)
    write_batch(out_dir, rows, keys, 0)
    path.unlink()
    return rows


# ----------------------------------------------------------------------------- summary
def wilson_interval(successes: int, n: int, z: float = 1.959963984540054) -> list[float]:
    """Wilson score interval [low, high] of a binomial proportion (95 % by default)."""
    if n <= 0:
        return [0.0, 1.0]
    p = successes / n
    denominator = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4 * n * n)) / denominator
    return [max(0.0, centre - half), min(1.0, centre + half)]


def recovered(row: Mapping[str, Any]) -> bool:
    """A sample recovered: it ran and landed within the scenario's tolerance."""
    return row.get('error') is None and bool(row.get('landed_within_tolerance'))


def failed(campaign: Campaign, row: Mapping[str, Any]) -> bool:
    """A sample to write to failing/: one with a fault that did not recover; one without a
    fault (a false-alarm campaign, nothing to recover from) that raised or alarmed."""
    if campaign.sample(int(row['sample_id'][1:])).data.get('fault') is not None:
        return not recovered(row)
    return row.get('error') is not None or bool(row.get('false_alarms'))


def false_alarm_stats(rows: list[dict]) -> dict[str, Any]:
    """The failure detector's false alarms over the rows, the flight hours they cover and the
    largest score the detector reached before any fault (its margin to the threshold)."""
    counted = [r for r in rows if r.get('false_alarms') is not None]
    scores = [r['detector_max_score'] for r in rows if r.get('detector_max_score') is not None]
    return {'false_alarms': int(sum(r['false_alarms'] for r in counted)),
            'runs_with_false_alarms': sum(bool(r['false_alarms']) for r in counted),
            'false_alarm_runs': len(counted),
            'flight_hours': float(sum(r.get('sim_time_s') or 0.0 for r in rows)) / 3600.0,
            'detector_max_score': max(scores) if scores else None}


def package_versions() -> dict[str, str]:
    """Versions of Python and of the packages a campaign's numbers depend on."""
    versions = {'python': platform.python_version()}
    for name in ('numpy', 'scipy', 'numba', 'pyarrow', 'pandas', 'dask', 'distributed', 'tqdm',
                 'birotor_tools', 'birotor_sim', 'birotor_control', 'birotor_planner'):
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            continue
    return versions


def summarize(campaign: Campaign, rows: list[dict], wall_time_s: float,
              executor: str) -> dict:
    """summary.json: counts, recovery rate and its Wilson interval, times, file, versions."""
    runs = len(rows)
    ok = sum(recovered(r) for r in rows)
    sim = float(sum(r.get('sim_time_s') or 0.0 for r in rows))
    return {
        'campaign': campaign.name, 'campaign_file': str(campaign.path),
        'campaign_text': campaign.text, 'campaign_digest': campaign.digest,
        'base': str(campaign.base_path), 'samples_total': campaign.size,
        'runs': runs, 'recovered': ok, 'errors': sum(r.get('error') is not None for r in rows),
        'recovery_rate': ok / runs if runs else None,
        'recovery_rate_ci95': wilson_interval(ok, runs),
        **landing_error_stats(rows), **false_alarm_stats(rows),
        'sim_time_s': sim, 'wall_time_s': wall_time_s,
        'runs_per_s': runs / wall_time_s if wall_time_s > 0 else None,
        'sample_wall_time_s': float(sum(r.get('wall_time_s') or 0.0 for r in rows)),
        'sample_cpu_time_s': float(sum(r.get('cpu_time_s') or 0.0 for r in rows)),
        'executor': executor, 'package_versions': package_versions(),
        'tables': recovery_tables(campaign, rows),
    }


def _bins(values: list[float], n: int) -> list[tuple[float, float]]:
    lo, hi = min(values), max(values)
    if hi <= lo:
        return [(lo, hi)]
    edges = np.linspace(lo, hi, n + 1)
    return [(float(a), float(b)) for a, b in zip(edges[:-1], edges[1:], strict=True)]


def _label(value: Any) -> str:
    if isinstance(value, float):
        return f'{value:.4g}'
    return value if isinstance(value, str) else json.dumps(value)


def groups(values: list[Any], n_bins: int = 4) -> list[tuple[str, Callable[[Any], bool]]]:
    """(label, membership test) per distinct value, or per equal-width bin for many numbers."""
    present = [v for v in values if v is not None]
    distinct = sorted({json.dumps(v, sort_keys=True) for v in present})
    numeric = present and all(_number(v) for v in present)
    if not numeric or len(distinct) <= max(n_bins, 6):
        return [(_label(json.loads(d)), lambda v, d=d: json.dumps(v, sort_keys=True) == d)
                for d in distinct]
    bins = _bins(present, n_bins)
    last = len(bins) - 1
    return [(f'[{a:.4g}, {b:.4g}{"]" if i == last else ")"}',
             lambda v, a=a, b=b, i=i: v is not None and a <= v and (v < b or (i == last
                                                                              and v <= b)))
            for i, (a, b) in enumerate(bins)]


def landing_error_stats(rows: list[dict]) -> dict[str, float | None]:
    """Median and 95th percentile of the landing error (m) of the rows that touched down."""
    errors = [r['landing_error_m'] for r in rows if r.get('landing_error_m') is not None]
    if not errors:
        return {'landing_error_median_m': None, 'landing_error_p95_m': None}
    return {'landing_error_median_m': float(np.median(errors)),
            'landing_error_p95_m': float(np.percentile(errors, 95))}


def rate_table(rows: list[dict], key: str, n_bins: int = 4) -> list[dict]:
    """Runs, recovered, rate, Wilson interval and landing error per value (or bin) of a key."""
    table = []
    for label, member in groups([r.get(key) for r in rows], n_bins):
        chosen = [r for r in rows if member(r.get(key))]
        ok = sum(recovered(r) for r in chosen)
        table.append({'value': label, 'runs': len(chosen), 'recovered': ok,
                      'recovery_rate': ok / len(chosen) if chosen else None,
                      'recovery_rate_ci95': wilson_interval(ok, len(chosen)),
                      **landing_error_stats(chosen)})
    return table


def recovery_tables(campaign: Campaign, rows: list[dict]) -> dict[str, list[dict]]:
    """Per varied or grid key, the rate_table."""
    return {key: rate_table(rows, key) for key in campaign.keys}


def format_tables(summary: dict) -> str:
    """The recovery table as text (what the command prints at the end)."""
    lo, hi = summary['recovery_rate_ci95']
    rate = summary['recovery_rate']
    lines = [f"{summary['campaign']}: {summary['recovered']}/{summary['runs']} recovered"
             + (f' = {100 * rate:.1f} % (95 % CI {100 * lo:.1f}-{100 * hi:.1f} %)'
                if rate is not None else '')
             + (f", {summary['errors']} errors" if summary['errors'] else '')]
    lines.append(f"  {'':>26}recovered          rate   95 % CI          landing error "
                 'median / p95 (m)')
    for key, table in summary['tables'].items():
        lines.append(f'  {key}:')
        for entry in table:
            r = entry['recovery_rate']
            a, b = entry['recovery_rate_ci95']
            median, p95 = entry['landing_error_median_m'], entry['landing_error_p95_m']
            lines.append(f"    {entry['value']:>24}  {entry['recovered']:5d}/{entry['runs']:<5d}"
                         + (f'  {100 * r:5.1f} %  [{100 * a:5.1f}, {100 * b:5.1f}]'
                            if r is not None else '')
                         + (f'  {median:.4f} / {p95:.4f}' if median is not None else ''))
    if summary.get('false_alarm_runs'):
        from birotor_control.failure_detector import FailureDetectorConfig  # (numba: late)
        score = summary.get('detector_max_score')
        threshold = FailureDetectorConfig().threshold_sigma
        lines.append(f"  false alarms: {summary['false_alarms']} (in "
                     f"{summary['runs_with_false_alarms']} of {summary['false_alarm_runs']} "
                     f"runs), {summary['flight_hours']:.2f} h of flight"
                     + (f'; largest detector score {score:.2f} (threshold {threshold:g})'
                        if score is not None else ''))
    lines.append(f"  {summary['runs']} runs in {summary['wall_time_s']:.1f} s "
                 f"({summary['runs_per_s'] or 0:.2f} runs/s, {summary['executor']}), "
                 f"{summary['sim_time_s']:.0f} s of flight")
    return '\n'.join(lines)


def write_failing(out_dir: Path, campaign: Campaign, row: Mapping[str, Any]) -> Path:
    """failing/<sample_id>.yaml: the sample's complete scenario, runnable by the launcher."""
    sample = campaign.sample(int(row['sample_id'][1:]))
    folder = out_dir / 'failing'
    folder.mkdir(exist_ok=True)
    path = folder / f"{row['sample_id']}.yaml"
    numbers = {k: row.get(k) for k in METRICS if row.get(k) is not None}
    what = 'not recovered' if sample.data.get('fault') is not None else (
        f"{row.get('false_alarms') or 0} false alarm(s)")
    header = [f"# Campaign {campaign.name}, sample {row['sample_id']} (run {row['run_id']}): "
              f'{what}.',
              f'# Campaign file {campaign.path}, seed {campaign.seed}.',
              f'# Varied values: {json.dumps(sample.values, default=str)}',
              f'# The campaign measured: {json.dumps(numbers, default=str)}']
    if row.get('error'):
        header.append('# The run raised: ' + row['error'].strip().splitlines()[-1][:200])
    try:
        shown = path.resolve().relative_to(campaign.repo_root.resolve())
    except ValueError:
        shown = path.resolve()
    header.append('# Fly it through the graph (from the repository root): '
                  f'ros2 run birotor_tools scenario {shown}')
    path.write_text('\n'.join(header) + '\n' + yaml.safe_dump(sample.data, sort_keys=False))
    return path


# ------------------------------------------------------------------------------- runner
def _tasks(campaign: Campaign, todo: Iterable[int]) -> Iterator[tuple[tuple, dict]]:
    for index in todo:
        sample = campaign.sample(index)
        yield (sample.run_id, sample.sample_id, sample.data, str(campaign.base_path),
               str(campaign.repo_root)), {targets(k)[0]: v for k, v in sample.values.items()}


class _TerminatedError(Exception):
    """SIGTERM: stop like Ctrl-C (write what finished, cancel the rest)."""


def prepare_output(campaign: Campaign, out_dir: Path) -> None:
    """Create the output directory, or check that an existing one holds this campaign."""
    meta = out_dir / 'campaign.json'
    if meta.is_file():
        stored = json.loads(meta.read_text())
        if stored.get('digest') != campaign.digest:
            raise CampaignError(f'{out_dir}: holds another campaign ({stored.get("file")}, '
                                'a different file or base): give another --out')
        return
    if (out_dir / RESULTS_DIR).exists():
        raise CampaignError(f'{out_dir}: has results but no campaign.json')
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / 'campaign.yaml').write_text(campaign.text)
    meta.write_text(json.dumps({'name': campaign.name, 'file': str(campaign.path),
                                'samples': campaign.samples, 'digest': campaign.digest,
                                'base': str(campaign.base_path),
                                'repo_root': str(campaign.repo_root)}, indent=2))


def run_campaign(campaign: Campaign, out_dir: Path, executor: Any = None, *,
                 workers: int | None = None, worker: Callable[[tuple], dict] = run_sample,
                 progress: bool = True, limit: int | None = None,
                 executor_description: str | None = None, report: bool = True) -> dict:
    """
    Run the samples not yet in out_dir (resume = set difference), write rows as they finish.

    executor: None (a process pool of `workers`, shut down at the end), a
    concurrent.futures.Executor or a distributed.Client. At most 2 x its cores samples are in
    flight; samples go out draw by draw across the grid cells. limit: run at most this many
    new samples (benchmarks, tests). Returns the summary
    (also written to summary.json, with failing/ and, unless report is False, report/).
    Ctrl-C and SIGTERM stop it after writing every finished row; the same call resumes.
    """
    out_dir = Path(out_dir)
    prepare_output(campaign, out_dir)
    shutil.rmtree(out_dir / '.incoming', ignore_errors=True)  # a batch cut short by a kill
    rows = read_rows(out_dir)
    rows += recover_journal(out_dir, campaign.keys, {r['sample_id'] for r in rows})
    for row in rows:  # stable run ids: a row of another scenario is never taken as done
        if row['run_id'] != campaign.sample(int(row['sample_id'][1:])).run_id:
            raise CampaignError(f"{out_dir}: row {row['sample_id']} does not match this "
                                'campaign file')
    done = {r['sample_id'] for r in rows}
    # draw by draw across the grid cells, so that a partial campaign covers every cell
    todo = sorted((i for i in range(campaign.size) if f's{i:06d}' not in done),
                  key=lambda i: (i % campaign.samples, i // campaign.samples))
    if limit is not None:
        todo = todo[:limit]
    state_file = out_dir / 'state.json'
    previous_wall = json.loads(state_file.read_text())['wall_time_s'] if state_file.is_file() \
        else 0.0
    pool, owned = ensure_executor(executor, workers)
    description = executor_description or (
        f'process pool, {executor_cores(pool)} workers' if owned else type(executor).__name__)
    in_flight_max = 2 * executor_cores(executor if executor is not None else pool)
    tasks = _tasks(campaign, todo)
    pending: dict[cf.Future, dict] = {}
    buffer: list[dict] = []
    batch = len(list((out_dir / RESULTS_DIR).glob('*.parquet')))
    start = time.perf_counter()
    last_flush = start
    ok = sum(recovered(r) for r in rows)
    bar = _progress(progress, campaign.size, len(rows), campaign.name)
    previous_handler = _install_sigterm()
    interrupted = False
    journal = Journal(out_dir)
    try:
        exhausted = False
        while pending or not exhausted:
            while not exhausted and len(pending) < in_flight_max:
                try:
                    task, values = next(tasks)
                except StopIteration:
                    exhausted = True
                    break
                pending[pool.submit(worker, task)] = values
            if not pending:
                break
            finished, _ = cf.wait(list(pending), timeout=FLUSH_PERIOD_S,
                                  return_when=cf.FIRST_COMPLETED)
            for future in finished:
                values = pending.pop(future)
                row = _row(future, values, campaign)
                journal.append(row)
                buffer.append(row)
                rows.append(row)
                ok += recovered(row)
                if bar is not None:
                    bar.set_postfix_str(f'recovered {100 * ok / len(rows):.1f} %',
                                        refresh=False)
                    bar.update(1)
            if buffer and time.perf_counter() - last_flush >= FLUSH_PERIOD_S:
                batch += 1
                write_batch(out_dir, buffer, campaign.keys, batch)
                journal.clear()
                buffer, last_flush = [], time.perf_counter()
    except (KeyboardInterrupt, _TerminatedError):
        interrupted = True
    finally:
        for future in pending:
            future.cancel()
        if buffer:
            batch += 1
            write_batch(out_dir, buffer, campaign.keys, batch)
            journal.clear()
        journal.close()
        if owned:
            pool.shutdown(wait=not interrupted, cancel_futures=True)
        signal.signal(signal.SIGTERM, previous_handler)
        if bar is not None:
            bar.close()
        wall = previous_wall + time.perf_counter() - start
        state_file.write_text(json.dumps({'wall_time_s': wall}))
    # stopped: the numbers and failing/ now, the figures when the campaign is complete
    summary = finish(campaign, out_dir, read_rows(out_dir), wall, description,
                     report and not interrupted)
    summary['interrupted'] = interrupted
    if interrupted:
        raise KeyboardInterrupt(f'campaign stopped: {len(rows)} of {campaign.size} samples '
                                f'written to {out_dir}; the same command resumes it')
    return summary


def _row(future: cf.Future, values: dict, campaign: Campaign) -> dict:
    """The worker's row, or an error row if the executor itself failed; values prepended."""
    try:
        result = future.result()
    except Exception:  # noqa: BLE001 - e.g. a worker process died: the sample is data
        result = {'error': traceback.format_exc(limit=4)[-4000:], 'landed': False,
                  'landed_within_tolerance': False}
    row = dict(values)
    row.update(result)
    if 'sample_id' not in row:
        raise RuntimeError('worker returned a row without sample_id')
    row['seed'] = int(campaign.sample(int(row['sample_id'][1:])).data.get('seed', 0))
    return row


def finish(campaign: Campaign, out_dir: Path, rows: list[dict], wall: float,
           executor: str, report: bool = True) -> dict:
    """summary.json, failing/ and report/ (unless report is False) from every row on disk."""
    rows.sort(key=lambda r: r['sample_id'])
    summary = summarize(campaign, rows, wall, executor)
    (out_dir / 'summary.json').write_text(json.dumps(summary, indent=2, default=str))
    for row in rows:
        if failed(campaign, row):
            write_failing(out_dir, campaign, row)
    if not report:
        return summary
    try:
        from birotor_tools.campaign_report import write_report
        write_report(out_dir / 'report', campaign, rows)
    except ImportError as error:  # matplotlib missing: the numbers stand without figures
        print(f'campaign: no report figures ({error})', file=sys.stderr)
    return summary


def _progress(enabled: bool, total: int, initial: int, name: str) -> tqdm | None:
    if not enabled:
        return None
    from tqdm import tqdm
    tqdm.monitor_interval = 0  # no monitor thread: the process pool forks this process
    return tqdm(total=total, initial=initial, desc=name, unit='run', dynamic_ncols=True)


def _install_sigterm() -> Callable | int | None:
    def handler(_signum: int, _frame: FrameType | None) -> None:
        raise _TerminatedError()
    try:
        return signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread: leave signals alone
        return signal.getsignal(signal.SIGTERM)


# -------------------------------------------------------------------------------- main
def default_out_dir(campaign: Campaign, root: Path) -> Path:
    """bags/campaigns/<name>-<YYYYmmdd-HHMMSS>/ under the repository root."""
    stamp = _dt.datetime.now().strftime('%Y%m%d-%H%M%S')
    return root / 'bags' / 'campaigns' / f'{campaign.name}-{stamp}'


def main(argv: list[str] | None = None) -> int:
    """ros2 run birotor_tools campaign FILE [--workers N] [--dask ADDRESS|local] [--out DIR]."""
    import argparse
    parser = argparse.ArgumentParser(prog='campaign', description=__doc__.split('\n\n')[0])
    parser.add_argument('file', nargs='?', help='campaign YAML file (ros_ws/campaigns/)')
    parser.add_argument('--workers', type=int, default=None,
                        help='worker processes (default: the CPUs of this machine)')
    parser.add_argument('--dask', default=None, metavar='ADDRESS|local',
                        help="a Dask scheduler address (tcp://host:8786), or 'local' for a "
                             'LocalCluster on 127.0.0.1')
    parser.add_argument('--out', default=None,
                        help='output directory (default bags/campaigns/<name>-<time>/); an '
                             'existing one of the same campaign is resumed')
    parser.add_argument('--resume', default=None, metavar='DIR',
                        help='resume the campaign in DIR (its stored campaign file)')
    parser.add_argument('--samples', type=int, default=None,
                        help="samples per grid cell instead of the file's (a smaller run of "
                             'the same draws: sample k of a cell is the same scenario)')
    parser.add_argument('--limit', type=int, default=None, help='run at most N new samples')
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')
    parser.add_argument('--no-report', action='store_true', help='no report/ figures')
    args = parser.parse_args(argv)
    root = Path(os.environ.get('BIROTOR_ROOT', os.getcwd())).resolve()
    if args.workers is not None and args.workers < 1:
        parser.error('--workers: at least 1')
    if args.resume:
        out = Path(args.resume)
        meta = out / 'campaign.json'
        if not meta.is_file():
            parser.error(f'--resume: {out} holds no campaign (campaign.json)')
        stored = json.loads(meta.read_text())
        file = args.file or stored['file']
        if args.samples is None:
            args.samples = stored.get('samples')
    else:
        if not args.file:
            parser.error('a campaign FILE (or --resume DIR) is required')
        file, out = args.file, Path(args.out) if args.out else None
    try:
        campaign = load_campaign(file, root)
        if args.samples is not None:
            if args.samples < 1:
                raise CampaignError(f'--samples: at least 1, got {args.samples}')
            campaign = dataclasses.replace(campaign, samples=args.samples)
        out = out or default_out_dir(campaign, root)
        prepare_output(campaign, out)
    except CampaignError as error:
        print(f'campaign: {error}', file=sys.stderr)
        return 2
    # Import the engine here, before the pool forks, so that workers start warm.
    from birotor_tools import engine  # noqa: F401
    handle = make_executor(args.workers, args.dask)
    print(f'campaign {campaign.name}: {campaign.size} samples, {handle.description}, '
          f'writing {out}', flush=True)
    try:
        summary = run_campaign(campaign, out, handle.executor, limit=args.limit,
                               progress=not args.no_progress, report=not args.no_report,
                               executor_description=handle.description)
    except KeyboardInterrupt as stop:
        # A Ctrl-C outside the sample loop (while the summary is written) has no message of
        # run_campaign's; the rows on disk are kept either way.
        message = str(stop) or f'stopped; the rows in {out} are kept, the same command resumes it'
        print(f'\ncampaign: {message}', file=sys.stderr)
        return 130
    finally:
        handle.close()
    print(format_tables(summary))
    print(f'results: {out / RESULTS_DIR}\nsummary: {out / "summary.json"}\n'
          f'report:  {out / "report"}/\nfailing: {out / "failing"}/ '
          f'({len(list((out / "failing").glob("*.yaml")))} scenario files)')
    return 0


if __name__ == '__main__':
    sys.exit(main())

"""Running a sweep: its runs on local processes or a Dask cluster, one record per run, the table, resuming.

This module owns :func:`run_sweep` and what it writes into the sweep's folder:

- ``sweep.json``: the sweep's name, run count and fingerprint (:attr:`~fwemu_drake.sweep.spec.SweepSpec.fingerprint`);
- ``records/run_NNNNNN.json``: one per finished run, written to a temporary file and renamed into place, so a
  record is whole or absent whenever the sweep is killed;
- ``runs.csv``: the table, rebuilt from the records (atomically) when the sweep ends or is interrupted;
- ``figures/``: :mod:`~fwemu_drake.sweep.figures`.

A folder that holds the same sweep (the same fingerprint) is resumed: its recorded runs are kept and the
others run, so an interrupted sweep ends with the table an uninterrupted one writes. A folder holding
another sweep, or files fwemu did not write, is refused. A run that stops (a singularity, a divergence) or
fails is recorded with its reason, never dropped. Each run's row is identical whatever the number of workers
or the executor, apart from :data:`TIMING_COLUMNS`.
"""

import collections
import csv
import dataclasses
import io
import json
import math
import multiprocessing
import os
import socket
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from ..strict_yaml import ParameterError
from ..run.folders import LOCK_FILE, FolderLock, create_folder
from ..run.log import RunResult, SimulationStopped
from ..run.simulate import check_supported
from ..scenario import load_scenario, resolve
from ..scenario.schema import Scenario
from .figures import write_sweep_figures
from .spec import SweepCase, SweepSpec, sweep_cases

try:  # optional: only --scheduler needs it (pip install 'fwemu-drake[cluster]')
    import distributed
except ImportError:
    distributed = None

MANIFEST = "sweep.json"
RECORDS = "records"
TABLE = "runs.csv"
FIGURES = "figures"
TIMING_COLUMNS = ("wall_time_s", "realtime_factor", "worker")
"""The table's columns that vary between otherwise identical runs (they time the run and name its process)."""
FIXED_COLUMNS = ("run", "status", "stop_kind", "reason", "simulation_mode", "stop_time_s")
STATUSES = ("completed", "stopped", "failed")
"""``completed``; ``stopped`` at a limit (its reason and the metrics of what it logged); ``failed`` (refused
at resolve, or an error; its reason)."""
SINGLE_THREAD_ENVIRONMENT = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
                             "VECLIB_MAXIMUM_THREADS": "1", "NUMEXPR_NUM_THREADS": "1"}
"""One BLAS thread per worker: the workers already fill the cores, and results must not depend on threads."""
_TEMPORARY = ".tmp-"


SHARED_PARTS_KEPT = 2
"""How many runs' shared parts (:meth:`~fwemu_drake.run.backend.Backend.shared_part`: fast mode's reference
polynomials) a worker process keeps for the runs after them, the most recent first."""
_shared_parts: collections.OrderedDict = collections.OrderedDict()


def forget_shared_parts() -> None:
    """Drops what this process kept for later runs (the next run of each key builds its own again)."""
    _shared_parts.clear()


def simulate_sharing(scenario: Scenario) -> RunResult:
    """Simulates a scenario, reusing what an earlier run in this process of the same backend and
    :meth:`~fwemu_drake.run.backend.Backend.shared_key` left (and keeping this run's part for later runs).

    Raises:
        ParameterError, SimulationStopped: as :func:`~fwemu_drake.run.simulate.simulate`, whose checks
            (:func:`~fwemu_drake.run.simulate.check_supported`) it makes once before it runs the backend.
    """
    resolved = resolve(scenario)
    backend = check_supported(resolved)
    key = backend.shared_key(resolved)
    slot = (backend.name, key)
    result = None
    try:
        result = backend.simulate(resolved, shared=_shared_parts.get(slot) if key is not None else None)
    except SimulationStopped as stopped:
        result = stopped.result
        raise
    finally:
        if key is not None and result is not None and slot not in _shared_parts:
            _shared_parts[slot] = backend.shared_part(result)
            while len(_shared_parts) > SHARED_PARTS_KEPT:
                _shared_parts.popitem(last=False)
        elif slot in _shared_parts:
            _shared_parts.move_to_end(slot)
    return result


def run_case(case: SweepCase) -> dict:
    """Runs one case in this process and returns its record; never raises (a failure is recorded).

    A run reuses what an earlier run in the same process of the same ``shared_key`` left
    (:func:`simulate_sharing`: fast mode's reference of the same aircraft flight); its metrics are those of
    the run alone, apart from the timing fields (its ``reference_build_time_s`` is 0).

    The record: ``run``, ``status`` (:data:`STATUSES`), ``stop_kind`` (a stopped run's
    :class:`~fwemu_drake.run.log.StopKind` value), ``reason``, ``simulation_mode``, ``stop_time_s``,
    ``values`` (the parameters), ``metrics`` (the case's metric names; None where the run has none) and
    ``timing`` (:data:`TIMING_COLUMNS`).
    """
    start = time.perf_counter()
    status, reason, metrics, stop_time, stop_kind = "completed", "", {}, None, None
    try:
        metrics = simulate_sharing(load_scenario(case.scenario_file, overrides=list(case.overrides))).metrics
    except SimulationStopped as stopped:
        status, reason, stop_time = "stopped", str(stopped), float(stopped.time_s)
        stop_kind = stopped.kind.value if stopped.kind is not None else None
        metrics = stopped.result.metrics if stopped.result is not None else {}
    except ParameterError as e:
        status, reason = "failed", f"refused: {e}"
    except Exception as e:  # noqa: BLE001 (a sweep records every failure with its reason and goes on)
        status, reason = "failed", f"{type(e).__name__}: {e}"
    wall = time.perf_counter() - start
    simulated = metrics.get("simulated_time_s")
    return {
        "run": case.run, "status": status, "stop_kind": stop_kind, "reason": reason,
        "simulation_mode": case.simulation_mode,
        "stop_time_s": stop_time, "values": case.values,
        "metrics": {name: metrics.get(name) for name in case.metrics},
        "timing": {"wall_time_s": wall, "realtime_factor": (simulated / wall) if simulated else None,
                   "worker": f"{socket.gethostname()}:{os.getpid()}"},
    }


def _record_path(out_dir: Path, run: int) -> Path:
    return out_dir / RECORDS / f"run_{run:06d}.json"


def _write_atomically(path: Path, text: str) -> None:
    """Writes ``text`` to a temporary file beside ``path``, flushed to disk, then renames it over ``path``."""
    temporary = path.with_name(f"{path.name}{_TEMPORARY}{os.getpid()}")
    with open(temporary, "w", encoding="utf-8", newline="") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(temporary, path)


def write_record(out_dir: Path, record: dict) -> None:
    """Stores one run's record (whole, or not at all)."""
    _write_atomically(_record_path(out_dir, record["run"]), json.dumps(record, allow_nan=True, sort_keys=True))


def check_sweep_folder(out_dir: Path, spec: SweepSpec) -> None:
    """Refuses, without writing anything, a sweep folder that is not a folder, holds another sweep or files
    fwemu did not write, or is not writable."""
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise ParameterError(f"--out {out_dir}: exists and is not a folder")
    existing = next(parent for parent in [out_dir, *out_dir.parents] if parent.exists())
    if not os.access(existing, os.W_OK):
        raise ParameterError(f"--out {out_dir}: {existing} is not writable")
    manifest_path = out_dir / MANIFEST
    if out_dir.is_dir():
        ours = {MANIFEST, RECORDS, TABLE, FIGURES, LOCK_FILE}
        foreign = sorted(p.name for p in out_dir.iterdir() if p.name not in ours and _TEMPORARY not in p.name)
        if foreign:
            raise ParameterError(f"--out {out_dir}: holds files that fwemu sweep did not write ({', '.join(foreign[:5])}); "
                                 "choose a new or empty folder")
        if manifest_path.is_file():
            try:
                manifest = json.loads(manifest_path.read_text())
            except (OSError, ValueError):
                raise ParameterError(f"--out {out_dir}: its {MANIFEST} is unreadable; choose another folder") from None
            if manifest.get("fingerprint") != spec.fingerprint:
                raise ParameterError(f"--out {out_dir}: holds another sweep ({manifest.get('name')!r}, or this one "
                                     "changed since); choose another folder to keep its results")
        elif any(p.name != LOCK_FILE for p in out_dir.iterdir()):
            raise ParameterError(f"--out {out_dir}: holds a sweep's files without its {MANIFEST}; choose another folder")


def prepare_folder(out_dir: Path, spec: SweepSpec) -> dict[int, dict]:
    """Checks the sweep's folder and returns the records it already holds, by run.

    Creates the folder and ``sweep.json`` for a new sweep. Removes temporary files a killed sweep left.

    Raises:
        ParameterError: the folder is not one, holds another sweep or files fwemu did not write, or is not
            writable.
    """
    out_dir = Path(out_dir)
    check_sweep_folder(out_dir, spec)
    manifest_path = out_dir / MANIFEST
    (out_dir / RECORDS).mkdir(parents=True, exist_ok=True)
    for leftover in [*out_dir.glob(f"*{_TEMPORARY}*"), *(out_dir / RECORDS).glob(f"*{_TEMPORARY}*")]:
        leftover.unlink()
    _write_atomically(manifest_path, json.dumps({"name": spec.name, "runs": spec.runs,
                                                 "fingerprint": spec.fingerprint}, indent=1))
    records = {}
    for path in sorted((out_dir / RECORDS).glob("run_*.json")):
        try:
            record = json.loads(path.read_text())
            run = int(record["run"])
        except (OSError, ValueError, KeyError, TypeError):
            path.unlink()  # not a whole record: the run is run again
            continue
        if 0 <= run < spec.runs and path.name == _record_path(out_dir, run).name:
            records[run] = record
    return records


def _cell(value: object) -> str:
    """A table cell: floats as their shortest exact text, lists and mappings as JSON, None empty."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ("nan" if math.isnan(value) else repr(value))
    if isinstance(value, (list, dict)):
        return json.dumps(value, allow_nan=True)
    return str(value)


def _parameter_columns(spec: SweepSpec, records: list[dict]) -> list[tuple[str, str, int | None]]:
    """``(column, field, entry)``: a number per column; a list of numbers spread over ``field[i]`` columns."""
    columns = []
    for parameter in spec.parameters:
        field = parameter.field
        sample = next((r["values"].get(field) for r in records if field in r["values"]), None)
        if parameter.distribution in ("uniform", "log_uniform", "normal") and isinstance(sample, list):
            columns += [(f"{field}[{i}]", field, i) for i in range(len(sample))]
        else:
            columns.append((field, field, None))
    return columns


def table_text(spec: SweepSpec, records: dict[int, dict]) -> str:
    """The sweep's CSV table: one row per recorded run in run order; :data:`FIXED_COLUMNS`, the parameters,
    the metrics, then :data:`TIMING_COLUMNS`."""
    ordered = [records[run] for run in sorted(records)]
    parameters = _parameter_columns(spec, ordered)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow([*FIXED_COLUMNS, *(c for c, _, _ in parameters), *spec.metrics, *TIMING_COLUMNS])
    for record in ordered:
        values = record["values"]
        row = [_cell(record.get(c)) for c in FIXED_COLUMNS]
        for _, field, entry in parameters:
            value = values.get(field)
            row.append(_cell(value[entry] if entry is not None and isinstance(value, list) else value))
        row += [_cell(record["metrics"].get(name)) for name in spec.metrics]
        row += [_cell(record["timing"].get(name)) for name in TIMING_COLUMNS]
        writer.writerow(row)
    return buffer.getvalue()


class SweepProgress:
    """A progress bar on stderr with the runs done, stopped and failed, the rate and the ETA."""

    def __init__(self, total: int, done: int, enabled: bool, stream=None):
        self.total, self.done, self.enabled = total, done, enabled
        self.stream = stream or sys.stderr
        self.start, self.new = time.monotonic(), 0
        self.counts = {status: 0 for status in STATUSES}
        self._last = -math.inf

    def line(self) -> str:
        """The bar's text now."""
        elapsed = time.monotonic() - self.start
        rate = self.new / elapsed if elapsed > 0 and self.new else 0.0
        remaining = self.total - self.done
        eta = f"{_duration(remaining / rate)}" if rate > 0 else "--"
        filled = int(30 * self.done / self.total) if self.total else 30
        return (f"[{'#' * filled}{'.' * (30 - filled)}] {self.done}/{self.total} runs "
                f"({self.counts['stopped']} stopped, {self.counts['failed']} failed), "
                f"{rate * 60:.1f} runs/min, ETA {eta}")

    def update(self, record: dict) -> None:
        """Counts a finished run and redraws (on a terminal; else a line every 10 % or 30 s)."""
        self.done += 1
        self.new += 1
        self.counts[record["status"]] += 1
        if not self.enabled:
            return
        now = time.monotonic()
        if self.stream.isatty():
            print(f"\r{self.line()}", end="" if self.done < self.total else "\n", file=self.stream, flush=True)
        elif self.done == self.total or now - self._last >= 30.0 or self.done % max(1, self.total // 10) == 0:
            print(f"fwemu sweep: {self.line()}", file=self.stream, flush=True)
            self._last = now


def _duration(seconds: float) -> str:
    seconds = int(round(seconds))
    return f"{seconds // 3600}h{seconds % 3600 // 60:02d}m" if seconds >= 3600 else f"{seconds // 60}m{seconds % 60:02d}s"


def _exit_with_parent(parent_pid: int) -> None:
    """A worker's initialiser: a daemon thread ends the worker once its parent is gone (a sweep killed with
    SIGKILL leaves no orphans running)."""
    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, name="fwemu-parent-watch", daemon=True).start()


def local_executor(workers: int) -> Callable[[list[SweepCase]], Iterator[dict]]:
    """Runs cases on ``workers`` local processes, yielding records as they end. A worker ends with its parent.

    The workers are forked where the platform can (they start at once, with Drake already imported) and
    spawned elsewhere; either way they run with one BLAS thread (:data:`SINGLE_THREAD_ENVIRONMENT`).
    """
    def execute(cases: list[SweepCase]) -> Iterator[dict]:
        os.environ.update(SINGLE_THREAD_ENVIRONMENT)  # inherited by the workers
        method = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
        with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context(method),
                                 initializer=_exit_with_parent, initargs=(os.getpid(),)) as pool:
            futures = [pool.submit(run_case, case) for case in cases]
            try:
                for future in as_completed(futures):
                    yield future.result()
            finally:
                for future in futures:
                    future.cancel()
    return execute


def dask_executor(address: str) -> Callable[[list[SweepCase]], Iterator[dict]]:
    """Runs cases on the Dask cluster whose scheduler is at ``address``, yielding records as they end.

    Raises:
        ParameterError: dask's ``distributed`` is not installed, or the scheduler cannot be reached.
    """
    if distributed is None:
        raise ParameterError("--scheduler needs dask's distributed: pip install 'fwemu-drake[cluster]'")
    try:
        # An unknown scheme is refused here: a Client that fails on it in its constructor blocks for a minute
        # when it is collected.
        distributed.comm.registry.get_backend(distributed.comm.parse_address(address)[0])
        client = distributed.Client(address, timeout=30)
    except (OSError, TimeoutError, ValueError) as e:
        raise ParameterError(f"--scheduler {address}: cannot reach the scheduler: {e}") from None

    def execute(cases: list[SweepCase]) -> Iterator[dict]:
        try:
            futures = client.map(run_case, cases, pure=False)
            for future in distributed.as_completed(futures):
                yield future.result()
        finally:
            client.close()
    return execute


@dataclasses.dataclass
class SweepOutcome:
    """What :func:`run_sweep` did: the records (by run), how many ran now, and the table's path."""

    records: dict[int, dict]
    ran: int
    table: Path


def run_sweep(spec: SweepSpec, out_dir: Path, *, workers: int = 1, scheduler: str | None = None,
              progress: bool = True, figures: bool = True,
              executor: Callable[[list[SweepCase]], Iterable[dict]] | None = None) -> SweepOutcome:
    """Runs (or resumes) a sweep into ``out_dir``; returns its records and writes its table and figures.

    Args:
        spec: from :func:`~fwemu_drake.sweep.spec.load_sweep`.
        out_dir: the sweep's folder (see the module).
        workers: local processes (without ``scheduler``).
        scheduler: a Dask scheduler's address (``tcp://host:8786``): the runs go to its cluster.
        progress: the progress bar on stderr.
        figures: write ``figures/``.
        executor: runs cases and yields their records (instead of ``workers`` or ``scheduler``).

    Raises:
        ParameterError: a run's scenario is refused, or the folder or the scheduler is (before any run).
    """
    cases = sweep_cases(spec)
    if executor is None:  # the scheduler is reached before the folder is made
        executor = dask_executor(scheduler) if scheduler else local_executor(workers)
    check_sweep_folder(out_dir, spec)
    create_folder(out_dir, "--out")
    with FolderLock(out_dir, "--out"):
        records = prepare_folder(out_dir, spec)
        # The runs of one shared key one after another, so that each worker reuses what they share.
        pending = sorted((case for case in cases if case.run not in records),
                         key=lambda case: (case.shared_key or "", case.run))
        bar = SweepProgress(spec.runs, len(records), progress)
        ran = 0
        try:
            if pending:
                for record in executor(pending):
                    write_record(Path(out_dir), record)
                    records[record["run"]] = record
                    ran += 1
                    bar.update(record)
        finally:
            table = Path(out_dir) / TABLE
            _write_atomically(table, table_text(spec, records))
        if figures and records:
            write_sweep_figures(spec, records, Path(out_dir) / FIGURES)
    return SweepOutcome(records, ran, table)

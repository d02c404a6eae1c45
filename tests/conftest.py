"""Shared fixtures and helpers: packaged parameters, float conversion, random states, the loop scenario."""

import gc
import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from fwemu_drake.models.fixed_wing import fixed_wing_constants
from fwemu_drake.models.params import load_fixed_wing_params, load_multicopter_params
from fwemu_drake.run.aircraft import fly_aircraft
from fwemu_drake.run.folders import RUN_MARKER, file_stamp
from fwemu_drake.run.simulate import run_scenario
from fwemu_drake.scenario import load_scenario, resolve
from fwemu_drake.viz.camera_render import RenderingUnavailable, check_offscreen_rendering

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "scenarios"
LOOP = SCENARIOS / "loop.yaml"
LEVER = np.array([1.0, 0.0, 0.3])
"""The shipped scenarios' aircraft camera lever arm ``t_AC`` (m)."""


def copy_run_files(source: Path, destination: Path, *names: str) -> None:
    """Copies a run folder's files ``names`` and its run marker, which lists them as fwemu's, into
    ``destination`` (created if missing), with their modification times, which the marker records."""
    destination.mkdir(parents=True, exist_ok=True)
    for name in (*names, RUN_MARKER):
        shutil.copy2(source / name, destination / name)


def restamp_run_files(folder: Path) -> None:
    """Records a run folder's files, as they are now, in its marker: a run folder whose files were damaged
    after fwemu wrote them (what the readers' own checks are for)."""
    marker = json.loads((folder / RUN_MARKER).read_text())
    marker["files"] = {name: file_stamp(folder / name) for name in run_files(folder)}
    (folder / RUN_MARKER).write_text(json.dumps(marker))


def run_files(folder: Path) -> list[str]:
    """The names of a folder's files, without fwemu's hidden bookkeeping (the run marker and the lock)."""
    return sorted(p.name for p in folder.iterdir() if not p.name.startswith("."))


def to_float(value) -> float:
    """A float, AutoDiffXd or Expression (constant) as a float."""
    if hasattr(value, "Evaluate"):
        return float(value.Evaluate())
    if hasattr(value, "value"):
        return float(value.value())
    return float(value)


def to_floats(values) -> np.ndarray:
    """:func:`to_float` of every entry."""
    return np.array([to_float(v) for v in values])


def random_aircraft_state(rng: np.random.Generator) -> np.ndarray:
    """An aircraft state (13) in flight: 40–60 m/s forward, some sideslip and incidence, any attitude."""
    q = rng.normal(size=4)
    return np.concatenate([rng.normal(size=3) * 10, q / np.linalg.norm(q),
                           [40 + 20 * rng.random(), rng.normal() * 3, rng.normal() * 3], rng.normal(size=3)])


def random_actuated_aircraft_state(rng: np.random.Generator) -> np.ndarray:
    """An aircraft state with actuators (21): :func:`random_aircraft_state`, the actuators at a random input
    and moving (up to ~1 kN/s and ~1 rad/s)."""
    return np.concatenate([random_aircraft_state(rng), random_aircraft_control(rng),
                           [1000 * rng.normal(), *rng.normal(size=3)]])


def random_aircraft_control(rng: np.random.Generator) -> np.ndarray:
    """An aircraft input ``u_A`` (4): thrust up to 2 kN, deflections of ~0.1 rad."""
    return np.array([2000 * rng.random(), *(0.1 * rng.normal(size=3))])


@pytest.fixture(scope="session")
def edge540():
    return load_fixed_wing_params()


@pytest.fixture(scope="session")
def edge540_constants(edge540):
    """The Edge 540 with inputs that act directly (the paper's aircraft, 13 states)."""
    return fixed_wing_constants(edge540, actuators=False)


@pytest.fixture(scope="session")
def edge540_actuated_constants(edge540):
    """The Edge 540 with its second-order input actuators (21 states)."""
    return fixed_wing_constants(edge540, actuators=True)


@pytest.fixture(scope="session")
def alta_x():
    return load_multicopter_params()


@pytest.fixture(scope="session")
def loop():
    """The loop scenario, resolved."""
    return resolve(load_scenario(LOOP))


@pytest.fixture(scope="session")
def fine_loop(loop):
    """The loop's aircraft, integrated by RK5 at accuracy 1e-13 and sampled at t0 + k h (k = −6 … 6)."""
    t0, h, half_width = 3.0, 0.04, 6
    times = t0 + h * np.arange(-half_width, half_width + 1)
    states = fly_aircraft(loop, times, accuracy=1e-13).T
    return dict(control=loop.pilot_input_at(t0), times=times, states=states, h=h, centre=half_width)


@pytest.fixture(autouse=True)
def collect_garbage_between_tests():
    """Collects each test's garbage when it ends. A Diagram holding SymbolicVectorSystems (fast mode) sets the
    FPU's 'invalid' flag when it is destroyed; collected by chance inside a later test's numpy loop over objects,
    numpy would report a spurious RuntimeWarning there. Collected here, outside any numpy loop, nothing does."""
    yield
    gc.collect()


@pytest.fixture(scope="session")
def loop_run_folder(tmp_path_factory):
    """The shipped loop, run (12 s, python mode) into a folder of its own: trajectory.csv and metrics.json."""
    folder = tmp_path_factory.mktemp("loop_run")
    run_scenario(resolve(load_scenario(LOOP)), folder, progress=False, figures=False)
    return folder


@pytest.fixture(scope="session")
def offscreen_rendering():
    """Skips a test where VTK cannot render offscreen; fails it instead under ``FWEMU_REQUIRE_RENDERING``
    (set by ``.ci/run``, which installs EGL)."""
    try:
        check_offscreen_rendering()
    except RenderingUnavailable as error:
        if os.environ.get("FWEMU_REQUIRE_RENDERING"):
            pytest.fail(f"FWEMU_REQUIRE_RENDERING is set, but {error}")
        pytest.skip(f"no offscreen rendering on this machine: {error}")

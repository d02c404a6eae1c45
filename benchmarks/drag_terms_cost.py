"""What the drag's terms cost: one ``drag_derivatives`` call (rotor and body drag, with an air motion) and the
loop's first 4 s with rotor and body drag, a 3 m/s wind and the wind observer, in both modes.

Run it in two checkouts one after the other to compare them (the ratio is what compares: these machines'
speed drifts), e.g. the closed-form terms at 15dc2e8 against the terms derived on jets:
``git worktree add /tmp/closed 15dc2e8 && PYTHONPATH=/tmp/closed python benchmarks/drag_terms_cost.py`` and
``python benchmarks/drag_terms_cost.py``.
"""

import dataclasses
import timeit
from pathlib import Path

import numpy as np

import fwemu_drake
from fwemu_drake.models.drag import drag_derivatives
from fwemu_drake.models.params import load_multicopter_params
from fwemu_drake.run.simulate import simulate
from fwemu_drake.scenario import load_scenario

LOOP = Path(__file__).resolve().parents[1] / "scenarios" / "loop.yaml"
WEATHER = ["duration_s: 4.0", "multicopter: {drag: rotor_and_body, wind_velocity_m_s: [3.0, 0.0, 0.0]}",
           "controller: {wind_observer_poles: [-4, -4, -4, -4]}"]


def main() -> None:
    params = dataclasses.replace(load_multicopter_params(), drag_model="rotor_and_body")
    state = (np.eye(3), np.array([3.0, 1.0, 0.2]), np.array([0.1, 0.2, 0.3]), np.array([0.1, 0.0, 0.2]),
             np.array([0.3, 0.1, 0.0]), params, np.zeros(9))
    calls = 2000
    per_call = min(timeit.repeat(lambda: drag_derivatives(*state), number=calls, repeat=3)) / calls
    print(f"{Path(fwemu_drake.__file__).parent.parent}: drag_derivatives {per_call * 1e6:.0f} us a call")
    for mode in ("python", "fast"):
        metrics = simulate(load_scenario(LOOP, overrides=[*WEATHER, f"simulation_mode: {mode}"])).metrics
        print(f"  loop 4 s with drag, wind and the observer, {mode}: wall {metrics['wall_time_s']:.2f} s, camera "
              f"error max {metrics['camera_position_error_max_m']:.6e} m")


if __name__ == "__main__":
    main()

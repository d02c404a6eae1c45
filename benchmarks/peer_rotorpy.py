"""The peer's side of the real-time comparison: rotorpy's standard quadrotor task, timed, in the peer's own
interpreter.

rotorpy is not a dependency of fwemu_drake: this script runs under an interpreter that has it
(``python -m venv peer && peer/bin/pip install rotorpy``), called by ``benchmarks/realtime_factors.py``.
The task is rotorpy's basic usage: its Crazyflie (``quad_params``) under its ``SE3Control`` on a horizontal
circle of radius 2 m (``ThreeDCircularTraj``, one turn in 5 s), its default sensors, no wind, at its default 100 Hz, for ``--duration`` seconds, without plots
or animation. Prints one line, ``rtf=<simulated seconds per wall second>``, for the fastest of ``--repeat``
runs. Each time covers the environment's construction and its run, as fwemu's time a run's build, its
simulation and its logs; the imports are outside it.

Run: ``peer/bin/python benchmarks/peer_rotorpy.py [--duration 12] [--repeat 1]``.
"""

import argparse
import time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--duration", type=float, default=12.0, help="simulated seconds (default 12, the loop's)")
    parser.add_argument("--repeat", type=int, default=1, help="runs; the fastest is reported (default 1)")
    args = parser.parse_args()
    if not args.duration > 0.0 or args.repeat < 1:
        parser.error("--duration must be positive and --repeat at least 1")
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.environments import Environment
    import numpy as np
    from rotorpy.trajectories.circular_traj import ThreeDCircularTraj
    from rotorpy.vehicles.crazyflie_params import quad_params
    from rotorpy.vehicles.multirotor import Multirotor

    best = float("inf")
    for _ in range(args.repeat):
        start = time.perf_counter()
        environment = Environment(vehicle=Multirotor(quad_params), controller=SE3Control(quad_params),
                                  trajectory=ThreeDCircularTraj(radius=np.array([2.0, 2.0, 0.0])), sim_rate=100)
        environment.run(t_final=args.duration, plot=False, animate_bool=False, verbose=False)
        best = min(best, time.perf_counter() - start)
    print(f"rtf={args.duration / best:.4g}")


if __name__ == "__main__":
    main()

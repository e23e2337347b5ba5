"""Does PyBullet's step slow down when the work between steps evicts the caches?

    python benchmarks/step_cache_pressure.py [--buffer-mb 0.25 4 16] [--rounds 4]

Emulate mode's ``stepSimulation`` was measured slower than in the replay of the same
setpoints (docs/performance.md), with the same wrenches pushed or not. This replays 2 s
of the bundled synthetic 5 Hz scenario at 1 kHz and times ``stepSimulation`` alone
(``time.perf_counter`` around each call), without and with an observer that adds 1 to
every element of a buffer of the given size after each step (so the next step finds
less of its own data in the caches), alternating, ``--rounds`` times each. Printed: the
step's microseconds, the least and the median over the rounds, and their ratio.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pybullet

from rig.bundled import SCENARIOS_DIR
from rig.physics import RigWorld
from rig.replay import replay_command
from rig.scenario import load_scenario
from rig.scenario_objects import (
    build_drive,
    build_geometry,
    build_input,
    build_replay_settings,
    build_world_settings,
)
from rig.simulation import simulate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--buffer-mb", type=float, nargs="+", default=[0.25, 4.0, 16.0])
    parser.add_argument("--rounds", type=int, default=4)
    options = parser.parse_args()
    spent = [0.0]
    step = pybullet.stepSimulation

    def timed_step(*args: object) -> None:
        start = time.perf_counter()
        step(*args)
        spent[0] += time.perf_counter() - start

    pybullet.stepSimulation = timed_step  # rig.physics calls it through the module
    scenario, folder = load_scenario(Path(SCENARIOS_DIR) / "synthetic_5hz_replay.yaml")
    geometry, settings = build_geometry(scenario), build_world_settings(scenario)
    command = replay_command(geometry, build_input(scenario, folder), settings.physics_hz,
                             build_replay_settings(scenario), 2.0)
    steps = command.t.size
    with RigWorld(geometry, settings) as world:
        for size_mb in options.buffer_mb:
            buffer = np.zeros(int(size_mb * 2**20) // 8)

            def touch(k: int, state: object, buffer: np.ndarray = buffer) -> None:
                np.add(buffer, 1.0, out=buffer)

            found: dict[str, list[float]] = {"alone": [], "touched": []}
            for _ in range(options.rounds):
                for label, observer in (("alone", None), ("touched", touch)):
                    world.reset()
                    spent[0] = 0.0
                    simulate(world, build_drive(scenario, world.dt), command.trajectory,
                             on_step=observer)
                    found[label].append(spent[0] / steps * 1e6)
            alone, touched = (np.array(found[k]) for k in ("alone", "touched"))
            print(f"{size_mb:6.2f} MB touched between steps: stepSimulation "
                  f"{alone.min():6.1f} -> {touched.min():6.1f} us least "
                  f"({touched.min() / alone.min():.2f}x), {np.median(alone):6.1f} -> "
                  f"{np.median(touched):6.1f} us median "
                  f"({np.median(touched) / np.median(alone):.2f}x)", flush=True)


if __name__ == "__main__":
    main()

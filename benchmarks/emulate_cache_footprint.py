"""How much of the caches does emulate mode's per-step work evict? A probe, side by side.

    python benchmarks/emulate_cache_footprint.py [--scenario device_viscous_damper]
        [--probe-mb 0.25 0.5 1 2] [--repeats 200]

There are no hardware counters on this machine, so the caches are probed by timing: one
element of each cache line of a probe buffer is read in a random order (so that the
prefetchers do not hide a miss, and the lines are then cached), a piece of work runs,
and the probe is read again, timed. Beside it the same read with nothing in between
(``warm``) and after a 64 MB buffer was touched (``cold``). The share of the probe's
read time that the work added, ``(after - warm) / (cold - warm)``, says how much of a
cached working set of that size the work evicts (0: nothing, 1: all of it). The pieces
of work: emulate mode's glue of one step (benchmarks/emulate_step_slowdown.py: the
setpoint source on a world of its own, standing still), one PyBullet step of the replay
(what the physics itself touches), a Python busy loop as long as the glue, and buffers
of 0.25, 1 and 4 MB touched (the references of benchmarks/step_cache_pressure.py).
Medians over ``--repeats`` probes; the machine's other jobs add noise of about +-0.1.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from emulate_step_slowdown import _calibrate, _glue, _watched

from rig.bundled import SCENARIOS_DIR
from rig.payload import device_payload
from rig.physics import RigWorld
from rig.plugins import make_devices, plugin_manager, step_watchdog
from rig.replay import replay_command
from rig.scenario import load_scenario
from rig.scenario_objects import (
    build_geometry,
    build_input,
    build_replay_settings,
    build_world_settings,
)


def _probe(buffer: np.ndarray, work: Callable[[], Any], repeats: int) -> float:
    """Median seconds of reading one element of each cache line of ``buffer``, in a random
    order (so that the prefetchers do not hide a miss), right after ``work``, the lines
    read before it."""
    lines = np.random.default_rng(0).permutation(buffer.size // 8) * 8
    out = np.empty(lines.size)
    clock, found = time.perf_counter, []
    for _ in range(repeats):
        np.take(buffer, lines, out=out)
        work()
        start = clock()
        np.take(buffer, lines, out=out)
        found.append(clock() - start)
    return float(np.median(found))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="device_viscous_damper")
    parser.add_argument("--probe-mb", type=float, nargs="+", default=[0.25, 0.5, 1.0, 2.0])
    parser.add_argument("--repeats", type=int, default=200)
    options = parser.parse_args()
    name = options.scenario
    scenario, folder = load_scenario(Path(SCENARIOS_DIR) / f"{name}.yaml")
    manager = plugin_manager()
    geometry, settings = build_geometry(scenario), build_world_settings(scenario)
    command = replay_command(geometry, build_input(scenario, folder), settings.physics_hz,
                             build_replay_settings(scenario), 1.0)
    devices = make_devices(manager, scenario.devices, name)
    with RigWorld(geometry, settings, payload=device_payload(devices)) as world:
        glue = _glue(world, manager, scenario, name, command)
        state, steps = glue.world.state, [0]

        def glued() -> None:
            glue.rewind()
            glue(steps[0] % 100, state)
            glue.world.tool_load = np.zeros(6)
            steps[0] += 1

        spins, _ = _watched(lambda: _calibrate(glued))
        zero = np.zeros(6)

        def physics() -> None:
            if steps[0] % 100 == 0:  # (unpowered, the rig sags out of its limits)
                world.reset()
            world.step(zero)
            steps[0] += 1

        def spin() -> None:
            total = 0
            for i in range(spins):
                total += i

        touched = {size: np.zeros(int(size * 2**20) // 8) for size in (0.25, 1.0, 4.0, 64.0)}

        def touch(size: float) -> Callable[[], None]:
            buffer = touched[size]
            return lambda: np.add(buffer, 1.0, out=buffer)

        works = {"glue": glued, "PyBullet step": physics, "busy loop": spin,
                 "touch 0.25 MB": touch(0.25), "touch 1 MB": touch(1.0),
                 "touch 4 MB": touch(4.0)}
        print(f"{name}: share of a cached probe buffer's read time added by the work "
              f"(0: nothing evicted, 1: as after 64 MB), median of {options.repeats}")
        print(f"  {'probe':>8} {'warm us':>8} {'cold us':>8}  "
              + "  ".join(f"{label:>13}" for label in works))
        with step_watchdog():
            for size in options.probe_mb:
                buffer = np.ones(int(size * 2**20) // 8)
                warm = _probe(buffer, lambda: None, options.repeats)
                cold = _probe(buffer, touch(64.0), max(20, options.repeats // 10))
                shares = [(_probe(buffer, work, options.repeats) - warm) / (cold - warm)
                          for work in works.values()]
                print(f"  {size:6.2f}MB {warm * 1e6:8.1f} {cold * 1e6:8.1f}  "
                      + "  ".join(f"{share:13.2f}" for share in shares), flush=True)


if __name__ == "__main__":
    main()

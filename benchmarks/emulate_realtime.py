"""Real-time factor of emulate mode at 1 kHz with each bundled device, one run.

    python benchmarks/emulate_realtime.py [--duration-s 5] [--repeats 3]
        [--baseline SOURCE_TREE] [--rounds 2]

For every bundled device scenario (rig/scenarios/device_*.yaml) and the scenario without
a device, the suppressed (or only) run's servo loop is timed from the first physics step
to the last: the virtual wrist, the device's own ``wrench`` call and its loads, IK of
the step's pose, the DC drive, PyBullet and the sensing; not the set-up, the metrics or
the outputs. Beside it, the replay servo loop (rig.simulation, no device, no virtual
wrist) of the servo setpoints the run made, on the same world: their ratio says what
emulate mode and the device add to a replay of the same motion, and holds better than
the absolute figure on a loaded machine. Times are the process's CPU time
(``time.process_time``: on a shared machine the wall time also counts the other
processes' turns; the wall-time factor is printed too).
Repeats are interleaved; the best of each is kept. Target: >= 10x real time.

``--baseline`` measures another source tree of tremor-rig the same way, in child
processes that alternate with this tree's, ``--rounds`` times each (a folder holding
``rig/``, ``plugins/`` and ``benchmarks/``, e.g. ``git archive COMMIT rig plugins
benchmarks | tar -x -C DIR``), and prints both trees' emulate /
replay ratios side by side (the best of each tree's rounds).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from source_tree import PREAMBLE

from rig.bundled import SCENARIOS_DIR
from rig.emulate import simulate_with_devices
from rig.payload import device_payload
from rig.physics import RigWorld
from rig.plugins import make_devices, plugin_manager
from rig.replay import ServoTrajectory, replay_command
from rig.scenario import load_scenario
from rig.scenario_objects import (
    build_drive,
    build_geometry,
    build_input,
    build_replay_settings,
    build_world_settings,
)
from rig.simulation import simulate

SCENARIOS = ("device_viscous_damper", "device_tuned_absorber", "device_gyroscope",
             "device_active_wflc", "emulate_no_device")
TARGET = 10.0


def timed_run(name: str, duration_s: float) -> tuple[float, float, float]:
    """CPU seconds of ``duration_s`` of the scenario's suppressed run and of the replay of
    its servo setpoints; the run's wall seconds."""
    scenario, folder = load_scenario(Path(SCENARIOS_DIR) / f"{name}.yaml")
    manager = plugin_manager()
    devices = make_devices(manager, scenario.devices, name)
    geometry = build_geometry(scenario)
    settings = build_world_settings(scenario)
    command = replay_command(geometry, build_input(scenario, folder), settings.physics_hz,
                             build_replay_settings(scenario), duration_s)
    with RigWorld(geometry, settings, payload=device_payload(devices)) as world:
        drive = build_drive(scenario, world.dt)
        start, wall = time.process_time(), time.perf_counter()
        record, _, _ = simulate_with_devices(world, drive, command, devices, scenario)
        loop, wall = time.process_time() - start, time.perf_counter() - wall
        world.reset()
        setpoints = record.setpoints
        rates = np.gradient(setpoints, world.dt, axis=0)
        trajectory = ServoTrajectory(command.t, setpoints, rates,
                                     np.gradient(rates, world.dt, axis=0))
        start = time.process_time()
        simulate(world, build_drive(scenario, world.dt), trajectory)
        return loop, time.process_time() - start, wall


def measure(duration_s: float = 5.0,
            repeats: int = 3) -> dict[str, tuple[float, float, float]]:
    """Per scenario, best over interleaved repeats: the real-time factor (CPU time), the
    emulate loop's CPU time over the replay loop's of the same setpoints, the wall-time
    factor."""
    loops = dict.fromkeys(SCENARIOS, float("inf"))
    steps = dict.fromkeys(SCENARIOS, float("inf"))
    walls = dict.fromkeys(SCENARIOS, float("inf"))
    for name in SCENARIOS:
        timed_run(name, 0.2)  # compile and warm up
    for _ in range(repeats):
        for name in SCENARIOS:
            loop, stepping, wall = timed_run(name, duration_s)
            loops[name] = min(loops[name], loop)
            steps[name] = min(steps[name], stepping)
            walls[name] = min(walls[name], wall)
    return {name: (duration_s / loops[name], loops[name] / steps[name],
                   duration_s / walls[name]) for name in SCENARIOS}


_CHILD = PREAMBLE + r"""
import json
sys.path.insert(1, os.path.join(os.environ["TREMOR_RIG_SOURCE"], "benchmarks"))
import rig
import emulate_realtime
factors = emulate_realtime.measure(float(sys.argv[1]), int(sys.argv[2]))
print(json.dumps({"rig": os.path.dirname(rig.__file__), "factors": factors}))
"""


def _measure_tree(source: str, duration_s: float, repeats: int) -> dict:
    """measure() in a child process importing rig (and its plug-ins) from ``source``."""
    done = subprocess.run([sys.executable, "-c", _CHILD, str(duration_s), str(repeats)],
                          stdout=subprocess.PIPE, text=True, check=True,
                          env={**os.environ, "TREMOR_RIG_SOURCE": source})
    return json.loads(done.stdout.strip().splitlines()[-1])


def compare(baseline: str, duration_s: float, repeats: int, rounds: int) -> None:
    """Print this tree's and ``baseline``'s emulate / replay ratios, measured alternately."""
    trees = [("baseline", str(Path(baseline).resolve())),
             ("this", str(Path(__file__).resolve().parents[1]))]
    best: dict[tuple[str, str], tuple[float, float]] = {}
    for _ in range(rounds):
        for label, source in trees:
            found = _measure_tree(source, duration_s, repeats)
            print(f"{label:<8} ({found['rig']})", flush=True)
            for name, (factor, ratio, _) in found["factors"].items():
                print(f"  {name:<24} real-time factor {factor:6.2f} x   emulate / replay "
                      f"{ratio:5.2f}", flush=True)
                kept = best.get((label, name))
                if kept is None or ratio < kept[1]:
                    best[(label, name)] = (factor, ratio)
    print(f"emulate / replay per-step CPU time, {duration_s:g} s at 1 kHz, DC drive (best of "
          f"{rounds} rounds of {repeats}; target <= 1.2)")
    for name in SCENARIOS:
        (_, before), (factor, after) = best[("baseline", name)], best[("this", name)]
        print(f"  {name:<24} baseline {before:5.2f}   this {after:5.2f}   "
              f"(this tree's real-time factor {factor:5.2f} x)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration-s", type=float, default=5.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--baseline", help="another tremor-rig source tree to compare with")
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args()
    if args.baseline:
        compare(args.baseline, args.duration_s, args.repeats, args.rounds)
        return
    factors = measure(args.duration_s, args.repeats)
    print(f"emulate mode, {args.duration_s:g} s at 1 kHz, DC drive (best of {args.repeats})")
    for name, (factor, ratio, wall) in factors.items():
        print(f"  {name:<24} real-time factor {factor:6.2f} x   {1e3 / factor:6.1f} us/step"
              f"   emulate / replay {ratio:5.2f}   (wall time: {wall:5.2f} x)"
              f"   target >= {TARGET:g} x {'met' if factor >= TARGET else 'NOT met'}")


if __name__ == "__main__":
    main()

"""Why is PyBullet's step slower inside emulate mode? Controlled variants, side by side.

    python benchmarks/emulate_step_slowdown.py [--scenario device_viscous_damper]
        [--duration-s 2] [--rounds 4] [--variants LABEL ...]

One process, one world. Each round runs, in turn, on the same world (reset between):

- ``emulate``: the scenario's emulate run as ``tremor-rig run`` makes it (the devices'
  calls under the step watchdog);
- ``emulate, no watchdog``: the same with the devices called bare (``rig.emulate``'s
  ``step_call`` replaced by a plain call: no deadline, no timer);
- ``emulate, gc off``: the same as ``emulate`` with Python's garbage collector disabled
  during the loop;
- ``replay``: the replay servo loop (rig.simulation) of the servo setpoints the first
  emulate run made;
- ``replay + pushes``: the same, pushing on the tool each step what the emulate run
  pushed (the same PyBullet calls with the same floats); ``replay + loads only``: the
  same loads summed for the servo loop (``RigWorld._add_tool_load``, so the drive
  carries them) without PyBullet's calls;
- ``replay + glue``: the replay, with emulate mode's per-step work (the setpoint source
  of rig.emulate: the tool's readings, the devices' calls and loads, the virtual wrist
  and its IK) run before each step on a second world of its own, standing still, so that
  it does not change the replay's physics; ``replay + glue + pushes`` both;
- ``replay + busy loop`` and ``replay + clock wait``: a Python loop of integer additions
  and a wait on ``time.perf_counter``, each about as long as the glue (little memory
  touched; the wait, no work at all);
- ``replay + 4 setitimer``: the replay with four ``signal.setitimer`` system calls per
  step (arm a 10 s timer and stop it, twice: what a watchdog started and stopped around
  the wrench and telemetry calls would cost).

Printed per variant: the loop's CPU time per step (``time.process_time``) and
``stepSimulation``'s own (``time.thread_time`` around each call, which adds two system
calls per step to every variant alike), least and median over the rounds, each as a
ratio to the replay's, the garbage collector's collections per 1000 steps, and the
largest difference of the servo angles from the first emulate run's (on one world reset
between runs the emulate runs are not equal bit for bit: PyBullet keeps its solver's
warm start across ``resetJointState``; a variant that changed the motion would show
more than that).
"""

from __future__ import annotations

import argparse
import gc
import signal
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pybullet

import rig.emulate
from rig.bundled import SCENARIOS_DIR
from rig.payload import device_payload
from rig.physics import RigWorld
from rig.plugins import make_devices, plugin_manager, step_watchdog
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


def _bare_call(plugin: str, what: str, timeout_s: float, time_s: float,
               function: Callable[..., Any], *args: Any) -> Any:
    return function(*args)


class _CapturedError(Exception):
    pass


def _glue(world: RigWorld, manager: Any, scenario: Any, name: str,
          command: Any) -> Callable[[int, Any], Any]:
    """Emulate mode's per-step work on a second world of its own (its setpoint source:
    the tool's readings, the devices' calls and loads, the virtual wrist and its IK),
    standing after two steps; returned with ``.world`` and ``.rewind()`` set."""
    second = RigWorld(world.geometry, world.settings, payload=world.payload)
    second.step(np.zeros(6))
    second.step(np.zeros(6))
    devices = make_devices(manager, scenario.devices, name)
    captured: dict[str, Any] = {}

    def capture(*args: Any, setpoint_source: Any = None, **_: Any) -> Any:
        captured["source"] = setpoint_source
        raise _CapturedError

    simulate_then = rig.emulate.simulate
    rig.emulate.simulate = capture
    try:
        rig.emulate.simulate_with_devices(second, build_drive(scenario, second.dt), command,
                                          devices, scenario)
    except _CapturedError:
        pass
    finally:
        rig.emulate.simulate = simulate_then
    source = captured["source"]
    source.world = second
    run = next(cell.cell_contents for cell in source.__closure__
               if isinstance(cell.cell_contents, rig.emulate.DeviceRun))
    # on a fixed state the virtual wrist would drift away, and the force sensor's and the
    # IMUs' counters would run past the noise they made: rewound before each call
    kept = [array for array in (run.memory, run.loop.imu and run.loop.imu.counter,
                                run.sensor and run.sensor.counter) if array is not None]
    start = [array.copy() for array in kept]

    def rewind() -> None:
        for array, value in zip(kept, start, strict=True):
            array[:] = value

    source.rewind = rewind
    return source


def _watched(run: Callable[[], Any]) -> Any:
    with step_watchdog():  # as in emulate mode: the glue's device calls under the watchdog
        return run()


def _calibrate(work: Callable[[], Any]) -> tuple[int, float]:
    """How many Python integer additions take as long as ``work`` (CPU time), and how long
    that is (s)."""
    start = time.process_time()
    for _ in range(200):
        work()
    target = (time.process_time() - start) / 200
    spins, elapsed = 1000, 0.0
    while True:
        start = time.process_time()
        for _ in range(20):
            total = 0
            for i in range(spins):
                total += i
        elapsed = (time.process_time() - start) / 20
        if elapsed > 0.2 * target:
            return max(1, round(spins * target / elapsed)), target
        spins *= 4


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="device_viscous_damper")
    parser.add_argument("--duration-s", type=float, default=2.0)
    parser.add_argument("--rounds", type=int, default=4)
    parser.add_argument("--variants", nargs="+", help="only these (replay always)")
    options = parser.parse_args()
    spent: list[float] = []
    step, clock, cpu = pybullet.stepSimulation, time.perf_counter, time.thread_time

    def timed_step(*args: object) -> None:
        start = cpu()
        step(*args)
        spent.append(cpu() - start)

    pybullet.stepSimulation = timed_step  # rig.physics calls it through the module
    name = options.scenario
    scenario, folder = load_scenario(Path(SCENARIOS_DIR) / f"{name}.yaml")
    manager = plugin_manager()
    geometry, settings = build_geometry(scenario), build_world_settings(scenario)
    command = replay_command(geometry, build_input(scenario, folder), settings.physics_hz,
                             build_replay_settings(scenario), options.duration_s)
    steps = command.t.size
    first_devices = make_devices(manager, scenario.devices, name)
    with RigWorld(geometry, settings, payload=device_payload(first_devices)) as world:
        pushes: list[tuple[list[float], list[float], list[float]]] = []
        push = world.push_tool_floats

        def recording_push(force: list[float], torque: list[float],
                           point: list[float]) -> None:
            pushes.append((force, torque, point))
            push(force, torque, point)

        world.push_tool_floats = recording_push  # type: ignore[method-assign]
        world.reset()
        first, _, _ = rig.emulate.simulate_with_devices(
            world, build_drive(scenario, world.dt), command, first_devices, scenario)
        world.push_tool_floats = push  # type: ignore[method-assign]
        per_step = len(pushes) // steps
        rates = np.gradient(first.setpoints, world.dt, axis=0)
        trajectory = ServoTrajectory(command.t, first.setpoints, rates,
                                     np.gradient(rates, world.dt, axis=0))

        def emulate() -> Any:
            devices = make_devices(manager, scenario.devices, name)
            return rig.emulate.simulate_with_devices(
                world, build_drive(scenario, world.dt), command, devices, scenario)[0]

        def emulate_bare() -> Any:
            guarded = rig.emulate.step_call
            rig.emulate.step_call = _bare_call
            try:
                return emulate()
            finally:
                rig.emulate.step_call = guarded

        def emulate_gc_off() -> Any:
            gc.disable()
            try:
                return emulate()
            finally:
                gc.enable()

        def replay(before_step: Any = None) -> Any:
            return simulate(world, build_drive(scenario, world.dt), trajectory,
                            before_step=before_step)

        def pushed(k: int, state: object) -> None:
            for force, torque, point in pushes[k * per_step:(k + 1) * per_step]:
                push(force, torque, point)

        def loads_only(k: int, state: object) -> None:
            for force, torque, point in pushes[k * per_step:(k + 1) * per_step]:
                world._add_tool_load(force, torque, point)

        def timers(k: int, state: object) -> None:
            for _ in range(2):
                signal.setitimer(signal.ITIMER_REAL, 10.0)
                signal.setitimer(signal.ITIMER_REAL, 0.0)

        glue = _glue(world, manager, scenario, name, command)
        glue_state, rewind = glue.world.state, glue.rewind

        def glue_once() -> None:
            rewind()
            glue(0, glue_state)
        # a busy loop of Python integer additions lasting about as long as the glue
        spins, pause = _watched(lambda: _calibrate(glue_once))

        def glued(k: int, state: object) -> None:
            rewind()
            glue(k, glue_state)
            glue.world.tool_load = np.zeros(6)  # what a step would clear

        def both(k: int, state: object) -> None:
            glued(k, state)
            pushed(k, state)

        def wait(k: int, state: object) -> None:
            end = clock() + pause
            while clock() < end:
                pass

        def spin(k: int, state: object) -> None:
            total = 0
            for i in range(spins):
                total += i

        variants = {
            "emulate": emulate,
            "emulate, no watchdog": emulate_bare,
            "emulate, gc off": emulate_gc_off,
            "replay": replay,
            "replay + pushes": lambda: replay(pushed),
            "replay + loads only": lambda: replay(loads_only),
            "replay + 4 setitimer": lambda: replay(timers),
            "replay + glue": lambda: _watched(lambda: replay(glued)),
            "replay + glue + pushes": lambda: _watched(lambda: replay(both)),
            "replay + busy loop": lambda: replay(spin),
            "replay + clock wait": lambda: replay(wait),
        }
        if options.variants:
            variants = {label: run for label, run in variants.items()
                        if label == "replay" or label in options.variants}
        loop: dict[str, list[float]] = {label: [] for label in variants}
        stepping: dict[str, list[float]] = {label: [] for label in variants}
        collections = dict.fromkeys(variants, 0.0)
        moved = dict.fromkeys(variants, 0.0)  # largest servo angle off the first run's
        for _ in range(options.rounds):
            for label, run in variants.items():
                world.reset()
                spent.clear()
                before = sum(s["collections"] for s in gc.get_stats())
                start = time.process_time()
                record = run()
                loop[label].append((time.process_time() - start) / steps * 1e6)
                stepping[label].append(float(np.mean(spent)) * 1e6)
                collections[label] = (sum(s["collections"] for s in gc.get_stats())
                                      - before) / steps * 1e3
                moved[label] = max(moved[label], float(np.abs(
                    record.servo_angles - first.servo_angles).max()))
        print(f"{name}, {options.duration_s:g} s at 1 kHz, {options.rounds} rounds: us per "
              "step, least and median over the rounds (ratio to the replay's)")
        for label in variants:
            figures = []
            for found in (loop, stepping):
                least, middle = min(found[label]), float(np.median(found[label]))
                figures.append(f"{least:6.1f} ({least / min(found['replay']):4.2f}) "
                               f"{middle:6.1f} ({middle / np.median(found['replay']):4.2f})")
            print(f"  {label:<22} loop {figures[0]}   stepSimulation {figures[1]}   "
                  f"gc {collections[label]:4.1f} / 1000 steps   "
                  f"angles {moved[label]:.0e} rad off", flush=True)


if __name__ == "__main__":
    main()

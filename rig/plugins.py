"""The plug-in host: builds the pluggy manager, loads entry points, registers built-ins.

The host owns the specifications (rig.hookspecs), loads every package registered under
the entry-point group ``tremor_rig`` (bundled devices included: they register exactly as
a third-party package does), then registers its own built-in observers.

Plug-in code is isolated: entry points are loaded one at a time, and every call into a
plug-in (its hook implementations, and a device's methods through :func:`guarded_call`)
turns whatever it raises, ``SystemExit`` and ``KeyboardInterrupt`` included, into one
:class:`~rig.errors.PluginError` naming the plug-in, what it was doing and the simulation
time. A user's interrupt (rig.interrupts.Interrupted) passes through untouched. Device
calls also run under a step watchdog (``timeout_s``, ``devices[].step_timeout_s`` in a
scenario, default ``DEFAULT_STEP_TIMEOUT_S``): a call that has not returned by then is
stopped by SIGALRM and reported. The watchdog needs the main thread (the command line and
batch workers run jobs there); elsewhere calls run without it.

Inside :func:`step_watchdog` (a run's device loop) a call only notes its deadline: the
timer is started when it would otherwise fire after that deadline, and when it fires
before it, its handler starts it again for the deadline of the call then running (none:
it stays stopped). A call is stopped at its deadline as before, without two system calls
per call (starting and stopping the timer costs several microseconds, more than a
bundled device's own work).
"""

from __future__ import annotations

import contextlib
import difflib
import math
import signal
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import Any

import pluggy

from rig import hookspecs
from rig.devices import Device, DeviceType, check_wearable
from rig.errors import PluginError, ScenarioError, shorten
from rig.interrupts import Interrupted

__all__ = [
    "DEFAULT_STEP_TIMEOUT_S",
    "DeviceListing",
    "device_listings",
    "guarded_call",
    "make_device",
    "make_devices",
    "plugin_manager",
    "step_call",
    "step_watchdog",
]

DEFAULT_STEP_TIMEOUT_S = 10.0
"""Longest a device may take in one call (a physics step takes well under 1 ms; the
first call may compile numba code, which takes seconds on a loaded machine)."""


class _Overran(BaseException):
    """Raised by the watchdog's SIGALRM inside a plug-in call that did not return."""


def _alarm(signum: int, frame: object) -> None:
    raise _Overran


_MAIN_THREAD = threading.main_thread()
_MAIN_IDENT = _MAIN_THREAD.ident
_NO_KEYWORDS: dict[str, Any] = {}
_watching = False
# inside step_watchdog(): the deadline of the watched call running now and when the timer
# fires, both in time.perf_counter's seconds (inf: no call / the timer is stopped)
_deadline = math.inf
_fires_at = math.inf


def _watch(signum: int, frame: object) -> None:
    """step_watchdog's SIGALRM: stop the call past its deadline, or start the timer again
    for the deadline of the call running now (none: leave it stopped)."""
    global _fires_at
    _fires_at = math.inf
    remaining = _deadline - time.perf_counter()
    if remaining <= 0.0:
        raise _Overran
    if remaining < math.inf:
        signal.setitimer(signal.ITIMER_REAL, max(remaining, 1e-6))
        _fires_at = _deadline


@contextlib.contextmanager
def step_watchdog() -> Iterator[None]:
    """Install the watchdog's SIGALRM handler once for a block of many guarded calls (a
    run's device loop): each call then only notes its deadline, and the timer is started
    about once per timeout (where starting and stopping it per call costs several us, and
    installing a handler per call about 20 us). Main thread only; nests."""
    global _watching, _deadline, _fires_at
    if _watching or threading.current_thread() is not _MAIN_THREAD:
        yield
        return
    previous = signal.signal(signal.SIGALRM, _watch)
    _watching, _deadline, _fires_at = True, math.inf, math.inf
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)
        _watching, _deadline, _fires_at = False, math.inf, math.inf


def _arm(timeout_s: float) -> Any:
    """Install the watchdog's handler and start its timer for one call outside
    step_watchdog(). Returns the handler to restore."""
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, timeout_s)
    return signal.SIG_DFL if previous is None else previous


def _watched_call(timeout_s: float, function: Callable[..., Any], args: tuple[Any, ...],
                  kwargs: dict[str, Any]) -> Any:
    """The call under step_watchdog(): its deadline noted, the timer started only if it
    would fire later (_watch). Raises _Overran past the deadline."""
    global _deadline, _fires_at
    outer = _deadline
    deadline = time.perf_counter() + timeout_s
    try:
        if deadline < _fires_at:
            signal.setitimer(signal.ITIMER_REAL, timeout_s)
            _fires_at = deadline
        _deadline = deadline
        return function(*args, **kwargs)
    finally:  # (also when the alarm came in here: it is raised from this block)
        _deadline = outer


def guarded_call(plugin: str, what: str, function: Callable[..., Any], *args: Any,
                 time_s: float | None = None, timeout_s: float | None = None,
                 passthrough: tuple[type[BaseException], ...] = (), **kwargs: Any) -> Any:
    """Call plug-in code; anything it raises becomes a PluginError naming ``plugin``.

    Parameters
    ----------
    plugin, what
        The plug-in's name and what it was asked to do (for the message).
    function, args, kwargs
        The call.
    time_s
        Simulation time of the call, s (optional, for the message).
    timeout_s
        Step watchdog: stop the call if it has not returned after this long (optional).
    passthrough
        Exception types re-raised as they are (e.g. ScenarioError for bad parameters).
    """
    try:
        if timeout_s is None or threading.current_thread() is not _MAIN_THREAD:
            return function(*args, **kwargs)
        if _watching:
            return _watched_call(timeout_s, function, args, kwargs)
        previous = _arm(timeout_s)
        try:
            return function(*args, **kwargs)
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0.0)
            signal.signal(signal.SIGALRM, previous)
    except Interrupted:
        raise
    except _Overran:
        raise _overran(plugin, what, time_s, timeout_s) from None
    except (PluginError, *passthrough):
        raise
    except BaseException as error:
        raise _failed(plugin, what, time_s, error) from error


def step_call(plugin: str, what: str, timeout_s: float, time_s: float,
              function: Callable[..., Any], *args: Any) -> Any:
    """``guarded_call(plugin, what, function, *args, time_s=time_s, timeout_s=timeout_s)``
    for a device loop's calls, every physics step: the same guard, deadline and messages,
    with no keyword handling and no thread lookup in the common case (inside
    step_watchdog(), on the main thread)."""
    if not _watching or threading.get_ident() != _MAIN_IDENT:
        return guarded_call(plugin, what, function, *args, time_s=time_s,
                            timeout_s=timeout_s)
    try:
        return _watched_call(timeout_s, function, args, _NO_KEYWORDS)
    except Interrupted:
        raise
    except _Overran:
        raise _overran(plugin, what, time_s, timeout_s) from None
    except PluginError:
        raise
    except BaseException as error:
        raise _failed(plugin, what, time_s, error) from error


def _overran(plugin: str, what: str, time_s: float | None, timeout_s: float | None
             ) -> PluginError:
    return PluginError(f"plug-in {plugin!r} did not return from {what}{_at(time_s)} "
                       f"within {timeout_s:g} s (step watchdog; devices[].step_timeout_s "
                       "sets it)")


def _failed(plugin: str, what: str, time_s: float | None, error: BaseException
            ) -> PluginError:
    return PluginError(f"plug-in {plugin!r} failed in {what}{_at(time_s)}: "
                       f"{type(error).__name__}: {shorten(str(error))}")


def _at(time_s: float | None) -> str:
    return "" if time_s is None else f" at t = {time_s:.4f} s"


def _guard_hook(implementation: Any, hook: str) -> Callable[..., Any]:
    function = implementation.function
    names = list(implementation.argnames)
    at_time = names.index("time_s") if "time_s" in names else None
    passthrough = (ScenarioError,) if hook == "tremor_rig_make_device" else ()

    def guarded(*args: Any) -> Any:
        time_s = args[at_time] if at_time is not None and at_time < len(args) else None
        return guarded_call(implementation.plugin_name, hook, function, *args,
                            time_s=time_s, passthrough=passthrough)

    guarded.tremor_rig_guarded = True  # type: ignore[attr-defined]
    return guarded


def _isolate(manager: pluggy.PluginManager, trusted: Iterable[object]) -> None:
    """Wrap every hook implementation of the plug-ins not in ``trusted`` (rig's own)."""
    trusted_ids = {id(plugin) for plugin in trusted}
    for hook in dir(manager.hook):
        caller = getattr(manager.hook, hook)
        if not hook.startswith(hookspecs.PROJECT) or not hasattr(caller, "get_hookimpls"):
            continue
        for implementation in caller.get_hookimpls():
            if id(implementation.plugin) in trusted_ids or getattr(
                    implementation.function, "tremor_rig_guarded", False):
                continue
            if implementation.hookwrapper or getattr(implementation, "wrapper", False):
                continue
            implementation.function = _guard_hook(implementation, hook)


def plugin_manager(builtins: Iterable[object] = ()) -> pluggy.PluginManager:
    """A manager with the hook specs, every entry-point plug-in (loaded one package at a
    time, so a broken one is named) and the given built-ins; plug-in hooks are isolated."""
    manager = pluggy.PluginManager(hookspecs.PROJECT)
    manager.add_hookspecs(hookspecs)
    for name in sorted({point.name for point in entry_points(group=hookspecs.PROJECT)}):
        guarded_call(name, "loading its entry point", manager.load_setuptools_entrypoints,
                     hookspecs.PROJECT, name=name)
    builtins = list(builtins)
    for plugin in builtins:
        manager.register(plugin)
    guarded_call("?", "registering its hooks (a misspelled hook name?)",
                 manager.check_pending)
    _isolate(manager, builtins)
    return manager


@dataclass(frozen=True)
class DeviceListing:
    """A device type with the plug-in and distribution that provide it."""

    device_type: DeviceType
    plugin: str
    distribution: str


def device_listings(manager: pluggy.PluginManager) -> list[DeviceListing]:
    """Every device type every plug-in provides, sorted by name."""
    distributions = {
        id(plugin): f"{dist.metadata['name']} {dist.version}"
        for plugin, dist in manager.list_plugin_distributions()
    }
    listings = []
    for implementation in manager.hook.tremor_rig_device_types.get_hookimpls():
        plugin = implementation.plugin
        types = guarded_call(implementation.plugin_name, "listing its devices",
                             implementation.function)
        if not isinstance(types, list | tuple | type(None)) or not all(
                isinstance(device_type, DeviceType) for device_type in types or ()):
            raise PluginError(f"plug-in {implementation.plugin_name!r} listed its devices as "
                              f"{shorten(types)}, not a list of rig.devices.DeviceType")
        for device_type in types or ():
            listings.append(DeviceListing(
                device_type, implementation.plugin_name,
                distributions.get(id(plugin), "tremor-rig (built-in)"),
            ))
    return sorted(listings, key=lambda listing: listing.device_type.name)


def make_device(manager: pluggy.PluginManager, name: str, params: Mapping[str, Any],
                where: str) -> Device:
    """A device from the plug-ins; unknown names list the valid ones, failures name the plug-in."""
    known = [listing.device_type.name for listing in device_listings(manager)]
    if name not in known:
        close = difflib.get_close_matches(name, known, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ScenarioError(f"{where}: unknown device {name!r} (installed: "
                            f"{', '.join(known) or 'none'}){hint}")
    device = guarded_call(name, "making the device", manager.hook.tremor_rig_make_device,
                          name=name, params=dict(params), passthrough=(ScenarioError,))
    if not isinstance(device, Device):
        raise PluginError(f"device plug-in {name!r} returned {type(device).__name__}, "
                          "not a rig.devices.Device")
    guarded_call(name, "describing the device", check_wearable, device, where,
                 passthrough=(ScenarioError,))
    return device


def make_devices(manager: pluggy.PluginManager, specs: Iterable[Any],
                 source: str) -> list[Device]:
    """A scenario's devices (its ``devices`` entries: ``plugin`` and ``params`` each), made
    by `make_device`; errors name ``SOURCE: devices[i]``."""
    return [make_device(manager, spec.plugin, spec.params, f"{source}: devices[{i}]")
            for i, spec in enumerate(specs)]

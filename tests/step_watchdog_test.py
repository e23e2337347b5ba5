"""The step watchdog of rig.plugins: inside step_watchdog() a call only notes its deadline
and the timer is started lazily (issue 17); a call that does not return must still be
stopped at its own deadline, never before it, and nothing may be stopped between calls.

The bounds checked are the watchdog's contract, not speed: a call is stopped no earlier
than its timeout after it started (the handler compares the clock with the deadline), and
within a generous margin after it.
"""

from __future__ import annotations

import signal
import time

import pytest

from rig.errors import PluginError
from rig.plugins import guarded_call, step_watchdog

MARGIN_S = 5.0  # how late a stop may come on a loaded machine


def _spin() -> None:
    """Busy until stopped; returns (so the test fails rather than hangs) after MARGIN_S."""
    end = time.perf_counter() + MARGIN_S + 1.0
    while time.perf_counter() < end:
        pass


def _stopped_after(timeout_s: float, function=_spin) -> float:
    """Seconds a guarded call of ``function`` ran before the watchdog stopped it."""
    start = time.perf_counter()
    with pytest.raises(PluginError, match=r"did not return from wrench\(\) at t = 1\.0000 s "
                                          rf"within {timeout_s:g} s"):
        guarded_call("spinner", "wrench()", function, time_s=1.0, timeout_s=timeout_s)
    return time.perf_counter() - start


def test_a_call_is_stopped_at_its_own_deadline_not_at_an_earlier_calls() -> None:
    with step_watchdog():
        # the first quick call starts the timer for its own deadline; the spinning call
        # starts later, so the timer fires before its deadline and must be started again
        guarded_call("quick", "wrench()", lambda: None, timeout_s=0.3)
        end = time.perf_counter() + 0.2
        while time.perf_counter() < end:
            guarded_call("quick", "wrench()", lambda: None, timeout_s=0.3)
        elapsed = _stopped_after(0.3)
    assert 0.3 <= elapsed < 0.3 + MARGIN_S


def test_the_timer_firing_between_calls_stops_nothing() -> None:
    with step_watchdog():
        guarded_call("quick", "wrench()", lambda: None, timeout_s=0.05)
        time.sleep(0.3)  # the timer fires here, with no plug-in call running
        assert guarded_call("quick", "telemetry()", lambda: 7, timeout_s=0.05) == 7
        elapsed = _stopped_after(0.05)  # and the next call is watched still
    assert 0.05 <= elapsed < 0.05 + MARGIN_S


def test_calls_after_an_overrun_are_watched_and_a_shorter_timeout_restarts_the_timer() -> None:
    with step_watchdog():
        assert _stopped_after(0.1) >= 0.1
        guarded_call("slow", "wrench()", lambda: None, timeout_s=60.0)  # timer for 60 s
        elapsed = _stopped_after(0.05)  # a nearer deadline than the armed timer's
        assert guarded_call("quick", "wrench()", lambda: 1, timeout_s=0.05) == 1
    assert 0.05 <= elapsed < 0.05 + MARGIN_S


def test_a_sleeping_call_is_stopped() -> None:
    with step_watchdog():
        elapsed = _stopped_after(0.1, lambda: time.sleep(MARGIN_S + 1.0))
    assert 0.1 <= elapsed < 0.1 + MARGIN_S


def test_the_block_restores_the_handler_and_stops_the_timer() -> None:
    before = signal.getsignal(signal.SIGALRM)
    with step_watchdog():
        guarded_call("quick", "wrench()", lambda: None, timeout_s=30.0)
        assert signal.getitimer(signal.ITIMER_REAL)[0] > 0.0
    assert signal.getsignal(signal.SIGALRM) is before
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)


def test_a_call_outside_the_block_is_watched_on_its_own() -> None:
    before = signal.getsignal(signal.SIGALRM)
    assert _stopped_after(0.05) >= 0.05
    assert guarded_call("quick", "wrench()", lambda: 3, timeout_s=0.05) == 3
    assert signal.getsignal(signal.SIGALRM) is before
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)


def test_what_a_call_raises_is_named_and_the_next_call_is_watched() -> None:
    def broken() -> None:
        raise ValueError("the device broke")

    with step_watchdog():
        with pytest.raises(PluginError, match=r"'broken' failed in wrench\(\) at t = 2\.0000 s: "
                                              "ValueError: 'the device broke'"):
            guarded_call("broken", "wrench()", broken, time_s=2.0, timeout_s=0.05)
        assert _stopped_after(0.05) >= 0.05


def _fails() -> None:
    raise ValueError("broken on purpose")


@pytest.mark.parametrize("watching", [True, False])
def test_step_call_is_guarded_call_with_its_messages(watching: bool) -> None:
    """rig.plugins.step_call, the device loop's per-step call, returns, refuses and stops as
    guarded_call does, with the same messages, inside step_watchdog() and outside it."""
    import contextlib
    import threading

    from rig.plugins import step_call

    handler_before = signal.getsignal(signal.SIGALRM)
    block = step_watchdog() if watching else contextlib.nullcontext()
    with block:
        assert step_call("quick", "wrench()", 0.3, 1.0, lambda a, b: a + b, 2, 5) == 7
        messages = []
        for call in (lambda f: step_call("broken", "wrench()", 0.3, 1.0, f),
                     lambda f: guarded_call("broken", "wrench()", f, time_s=1.0,
                                            timeout_s=0.3)):
            with pytest.raises(PluginError) as caught:
                call(_fails)
            messages.append(str(caught.value))
        assert messages[0] == messages[1] == ("plug-in 'broken' failed in wrench() at t = "
                                              "1.0000 s: ValueError: 'broken on purpose'")
        start = time.perf_counter()
        with pytest.raises(PluginError, match=r"did not return from wrench\(\) at t = "
                                              r"1\.0000 s within 0\.2 s"):
            step_call("spinner", "wrench()", 0.2, 1.0, _spin)
        assert 0.2 <= time.perf_counter() - start < 0.2 + MARGIN_S
        error = PluginError("passed through")
        with pytest.raises(PluginError, match=r"^passed through$"):
            step_call("any", "wrench()", 0.3, 1.0, lambda: (_ for _ in ()).throw(error))
        # off the main thread the call runs unwatched, as guarded_call's does
        found = []
        worker = threading.Thread(target=lambda: found.append(
            step_call("quick", "wrench()", 0.3, 1.0, lambda: 3)))
        worker.start()
        worker.join()
        assert found == [3]
    assert signal.getsignal(signal.SIGALRM) is handler_before

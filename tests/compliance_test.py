"""A known torque at the tool moves the rig the same at the default physics rate as at
10 kHz: the load path converges (rig.compliance)."""

from __future__ import annotations

import pytest

from rig.actuators import DCMotorDrive
from rig.compliance import tool_compliance

SHORT = {"settle_s": 0.3, "measure_s": 0.2}


@pytest.mark.parametrize("mode", ["replay", "emulate"])
@pytest.mark.parametrize("frequency_hz", [5.0, 20.0])
def test_compliance_at_the_default_rate_is_within_5_percent_of_10_khz(mode, frequency_hz) -> None:
    default = tool_compliance(frequency_hz, 1000.0, mode, **SHORT)
    reference = tool_compliance(frequency_hz, 10000.0, mode, **SHORT)
    assert abs(default) > 1e-4  # the rig really moved
    assert abs(abs(default) - abs(reference)) <= 0.05 * abs(reference)


def test_an_explicit_load_is_not_converged() -> None:
    """The check above can fail: with the load left out of the drive's step (seen one step
    late, as before), the replay compliance at 5 Hz is far from 10 kHz's."""
    explicit = DCMotorDrive(1e-3)
    explicit.carry_load = lambda: None  # the drive never hears of the load
    late = tool_compliance(5.0, 1000.0, "replay", drive=explicit, **SHORT)
    reference = tool_compliance(5.0, 10000.0, "replay", **SHORT)
    assert abs(late) > 1.2 * abs(reference)

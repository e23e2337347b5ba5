"""The actuator catalogue: every figure cited, the servo models' lines through their
datasheet points, a bad model name refused, and a packaged servo replaying in the rig."""

from __future__ import annotations

import numpy as np
import pytest

from rig.actuator_catalogue import catalogue, catalogue_servo, servo_models, stepper_models
from rig.cli import main
from rig.errors import ScenarioError
from rig.run import run_scenario
from rig.scenario import parse_scenario


def test_every_figure_has_a_value_and_a_source() -> None:
    for kind, entries in catalogue().items():
        for name, entry in entries.items():
            for field, figure in entry.items():
                if field == "description":
                    continue
                assert set(figure) == {"value", "source"}, (kind, name, field)
                assert figure["source"].strip(), (kind, name, field)
    assert {"MG996R", "DS3218", "XM430-W350", "XL430-W250"} <= set(servo_models())


@pytest.mark.parametrize("name", servo_models())
def test_servo_motor_passes_through_its_stall_and_no_load_points(name: str) -> None:
    """The quasi-static torque of the derived motor, n K_t (V - k_e n w) / R - n^2 b w,
    evaluated from the motor's own parameters at w = 0 and w = w_0."""
    servo = catalogue_servo(name)
    motor = servo.motor()
    volts = servo.supply_voltage
    assert float(motor.torque(volts, 0.0)) == pytest.approx(servo.stall_torque, rel=1e-12)
    assert float(motor.torque(volts, servo.no_load_speed)) == pytest.approx(0.0, abs=1e-12)
    assert motor.reflected_inertia == pytest.approx(servo.reflected_inertia)


def test_unknown_model_is_one_line_naming_the_known_ones() -> None:
    with pytest.raises(ScenarioError, match=r"rig.actuator.model: no servo model 'MG995'.*"
                                            r"XM430-W350"):
        parse_scenario({"name": "x", "rig": {"actuator": {"kind": "servo", "model": "MG995"}},
                        "input": {"synthetic": {}}}, "x.yaml")


def test_actuators_command_lists_the_catalogue(capsys) -> None:
    assert main(["actuators"]) == 0
    out = capsys.readouterr().out
    for name in ["paper-table-2", *servo_models(), *stepper_models()]:
        assert name in out


def test_a_packaged_servo_replays_a_tremor(tmp_path) -> None:
    scenario = parse_scenario({
        "name": "xm430", "duration_s": 3.0,
        "rig": {"actuator": {"kind": "servo", "model": "XM430-W350"}},
        "input": {"synthetic": {"frequency_hz": 5, "amplitude_deg": [3, 3, 3],
                                "duration_s": 3.0, "rate_hz": 200}},
        "outputs": {"figures": False, "rerun": "off"},
    })
    summary = run_scenario(scenario, tmp_path, tmp_path / "out")
    run = summary["runs"]["unsuppressed"]
    assert run["drive"]["model"] == "XM430-W350"
    assert run["drive"]["controller"] == "digital"
    assert run["drive"]["control_hz"] == 1000.0
    assert np.isfinite(run["motors"]["peak_torque_nm"])
    assert min(axis["pearson_r"] for axis in run["axes"].values() if axis) > 0.8

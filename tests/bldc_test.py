"""Brushless servos: the current loop against the R-L equation under the voltage limit
(scipy, fine steps), the torque within what the supply allows at the speed (hypothesis),
the catalogue against its own datasheet checks, and a replay in the rig."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from rig.actuator_catalogue import bldc_models, catalogue_bldc
from rig.bldc import current_step
from rig.errors import ScenarioError
from rig.run import run_scenario
from rig.scenario import parse_scenario

MOTOR = catalogue_bldc("EC45flat-50W-24V")[0]


def _reference_ode(motor, reference: float, horn_speed: float, duration: float,
                   samples: np.ndarray):
    """The driver as an ODE: the current loop's law i' = w_c (i_ref - i) asks for the
    voltage R i + L i' + e; the driver applies it clipped to the limit (the supply less
    the d-axis voltage p n w L i at the present current) and the winding obeys
    L i' = v - R i - e. Returns i and its running integral at ``samples``."""
    r, inductance, wc = motor.resistance, motor.inductance, motor.current_bandwidth
    rotor = motor.gear_ratio * horn_speed
    back_emf = motor.torque_constant * rotor

    def rates(_t, state):
        current = state[0]
        limit = math.sqrt(max(0.0, motor.supply_voltage**2
                              - (motor.pole_pairs * rotor * inductance * current) ** 2))
        wanted = r * current + inductance * wc * (reference - current) + back_emf
        voltage = min(limit, max(-limit, wanted))
        return [(voltage - r * current - back_emf) / inductance, current]

    solution = solve_ivp(rates, (0.0, duration), [0.0, 0.0], t_eval=samples, method="LSODA",
                         rtol=1e-10, atol=1e-12, max_step=1e-6)
    return solution.y[0], solution.y[1]


def _chained(motor, reference: float, horn_speed: float, dt: float, steps: int):
    current, ends, means = 0.0, [], []
    for _ in range(steps):
        step = current_step(motor, current, reference, horn_speed, dt)
        current = step.end_current
        ends.append(step.end_current)
        means.append(step.mean_current)
    return np.array(ends), np.array(means)


def test_a_small_reference_step_is_the_current_loops_first_order_response() -> None:
    """1 A asks for L w_c = 4.6 V at most: i = i_ref (1 - exp(-w_c t)) exactly."""
    dt, steps = 2e-5, 20
    ends, means = _chained(MOTOR, 1.0, 0.0, dt, steps)
    times = dt * np.arange(1, steps + 1)
    wc = MOTOR.current_bandwidth
    assert ends == pytest.approx(1.0 - np.exp(-wc * times), abs=1e-12)
    charge = times - (1.0 - np.exp(-wc * times)) / wc  # integral of the analytic current
    assert means == pytest.approx(np.diff(charge, prepend=0.0) / dt, abs=1e-12)


@pytest.mark.parametrize(("reference", "horn_speed"), [(15.0, 0.0), (-12.0, 150.0),
                                                       (20.0, 200.0)])
def test_a_large_reference_step_follows_the_rl_equation_at_the_voltage_limit(
        reference: float, horn_speed: float) -> None:
    """15 A asks 68 V of a 24 V supply: the current rises on L i' = V_s - R i - e until the
    law is back within the limit; at 200 rad/s, 20 A is out of reach (R 20 A + e > V_s) and
    the current settles at what the limit gives. Against scipy at 1 us steps."""
    dt, steps = 5e-5, 40
    ends, means = _chained(MOTOR, reference, horn_speed, dt, steps)
    times = dt * np.arange(steps + 1)
    current, charge = _reference_ode(MOTOR, reference, horn_speed, times[-1], times)
    # the drive takes the d-axis voltage at the step's mid current, not the present one
    tolerance = 3e-4 * abs(reference) if horn_speed else 1e-6 * abs(reference)
    assert ends == pytest.approx(current[1:], abs=tolerance)
    assert means == pytest.approx(np.diff(charge) / dt, abs=tolerance)
    saturated = current_step(MOTOR, 0.0, reference, horn_speed, dt)
    assert saturated.limited_time > 0.0
    if horn_speed == 0.0:  # no d-axis voltage: the whole supply drives the q axis
        assert abs(saturated.mean_voltage) == pytest.approx(MOTOR.supply_voltage, rel=1e-9)
    assert abs(saturated.mean_voltage) <= MOTOR.supply_voltage


@settings(max_examples=60, deadline=None)
@given(supply=st.floats(3.0, 48.0), speeds=st.lists(st.floats(-900.0, 900.0), min_size=1,
                                                     max_size=12),
       references=st.lists(st.floats(-1.0, 1.0), min_size=12, max_size=12),
       dt=st.sampled_from([1e-4, 1e-3]), constant=st.booleans())
def test_the_torque_never_exceeds_what_the_supply_allows_at_the_speed(
        supply, speeds, references, dt, constant) -> None:
    """By comparison with L i' = +/-V_s - R i - e, the current stays between its start and
    (+/-V_s - e) / R, and within the peak current the references are clamped to (unless a
    load drives the rotor past its no-load speed); from
    rest at one speed, the torque is never above n k_t max(0, (V_s - k_e n w) / R)."""
    motor = dataclasses.replace(MOTOR, supply_voltage=supply)
    current = 0.0
    for k, reference in enumerate(references):
        speed = speeds[0] if constant else speeds[k % len(speeds)]
        back_emf = motor.back_emf_constant * motor.gear_ratio * speed
        high = max(current, (supply - back_emf) / motor.resistance)
        low = min(current, (-supply - back_emf) / motor.resistance)
        step = current_step(motor, current, reference * motor.peak_current, speed, dt)
        tolerance = 1e-9 * (1.0 + abs(high) + abs(low))
        for value in (step.mean_current, step.end_current):
            assert low - tolerance <= value <= high + tolerance
            d_axis = motor.pole_pairs * motor.gear_ratio * abs(speed) * motor.inductance
            if abs(back_emf) + d_axis * motor.peak_current <= supply:  # else the rotor,
                # driven past what the supply can oppose, regenerates whatever the driver does
                assert abs(value) <= max(abs(current), motor.peak_current) + tolerance
        assert abs(step.mean_voltage) <= supply * (1.0 + 1e-9)
        current = step.end_current
        if constant:
            torque = motor.gear_ratio * motor.torque_constant * step.mean_current
            allowed = motor.gear_ratio * motor.torque_constant * max(
                0.0, (supply - back_emf) / motor.resistance)
            assert torque <= allowed + 1e-9


@pytest.mark.parametrize("name", bldc_models())
def test_the_catalogue_figures_agree_with_the_datasheets_own_checks(name: str) -> None:
    """k_e = k_t (SI) against the speed constant, k_t V / R against the stall torque."""
    motor, _, entry = catalogue_bldc(name)
    speed_constant = entry["speed_constant_rpm_per_v"]["value"] * 2.0 * math.pi / 60.0
    assert motor.back_emf_constant == pytest.approx(1.0 / speed_constant, rel=0.01)
    stall = motor.torque_constant * motor.supply_voltage / motor.resistance
    assert stall == pytest.approx(entry["stall_torque_nm"]["value"], rel=0.01)
    for figure in entry.values():
        if isinstance(figure, dict):
            assert str(figure["source"]).strip()


def test_a_bldc_scenario_needs_a_known_model() -> None:
    base = {"name": "b", "input": {"synthetic": {"frequency_hz": 5, "duration_s": 1}}}
    with pytest.raises(ScenarioError, match="model is required for kind bldc"):
        parse_scenario({**base, "rig": {"actuator": {"kind": "bldc"}}})
    with pytest.raises(ScenarioError, match="no bldc model 'EC99'"):
        parse_scenario({**base, "rig": {"actuator": {"kind": "bldc", "model": "EC99"}}})
    model = {"kind": "bldc", "model": "EC45flat-50W-24V"}
    with pytest.raises(ScenarioError, match="current_limit_a is only for kind dc_motor"):
        parse_scenario({**base, "rig": {"actuator": {**model, "current_limit_a": 2.0}}})
    with pytest.raises(ScenarioError, match="multiple of the EC45flat-50W-24V's control rate"):
        parse_scenario({**base, "rig": {"physics_hz": 1500, "actuator": model}})


def test_a_bldc_replays_a_tremor_in_the_rig(tmp_path) -> None:
    scenario = parse_scenario({
        "name": "ec45", "duration_s": 2.5,
        "rig": {"actuator": {"kind": "bldc", "model": "EC45flat-50W-24V"}},
        "input": {"synthetic": {"frequency_hz": 5, "amplitude_deg": [3, 3, 3],
                                "duration_s": 2.5, "rate_hz": 200}},
        "outputs": {"figures": True, "rerun": "off"},
    })
    run = run_scenario(scenario, tmp_path, tmp_path / "out")["runs"]["unsuppressed"]
    report = (tmp_path / "out" / "report.html").read_text()
    assert "digital controller at 1000 Hz" in report and "EC45flat-50W-24V" in report
    drive = run["drive"]
    assert (drive["kind"], drive["controller"], drive["model"]) == (
        "bldc", "digital", "EC45flat-50W-24V")
    assert drive["pole_pairs"] == 8 and drive["current_bandwidth_hz"] == 2000.0
    assert min(axis["pearson_r"] for axis in run["axes"].values() if axis) > 0.99

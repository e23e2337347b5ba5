"""A short run's recording.rrd, opened in the Rerun web viewer in headless Chromium, is drawn.

benchmarks/rrd_render.py serves the viewer that rerun-sdk ships and the file from this
machine, waits until the viewer says it has loaded, takes a screenshot and checks its
pixels: the 3D view draws the rig's legs, each time-series view the series' colours, the
time panel's data row spans the recording. Needs Debian's chromium and playwright (the test
extra; .ci/run installs chromium). No request leaves the machine.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

from rig.bundled import SCENARIOS_DIR
from rig.run import run_scenario
from rig.scenario import parse_scenario

ROOT = Path(__file__).resolve().parent.parent
_SPEC = importlib.util.spec_from_file_location("rrd_render", ROOT / "benchmarks" / "rrd_render.py")
assert _SPEC is not None and _SPEC.loader is not None
rrd_render = importlib.util.module_from_spec(_SPEC)
sys.modules["rrd_render"] = rrd_render  # its dataclass looks its module up
_SPEC.loader.exec_module(rrd_render)


@pytest.fixture(scope="module")
def rendered(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Path, Path]:
    assert rrd_render.CHROMIUM.is_file(), (
        "this test drives Debian's chromium (/usr/bin/chromium; .ci/run installs it)")
    scenario = parse_scenario({
        "name": "viewer", "seed": 1, "duration_s": 4.0,
        "input": {"synthetic": {"frequency_hz": 5, "amplitude_deg": [2, 4, 3],
                                "duration_s": 4.0, "rate_hz": 200}},
        "outputs": {"rerun": "save", "figures": False, "sample_hz": 250}}, "viewer")
    out = tmp_path_factory.mktemp("render") / "out"
    run_scenario(scenario, SCENARIOS_DIR, out)
    png = out / "viewer.png"
    result = rrd_render.render(out / "recording.rrd", png, timeout_s=600.0, poll_s=3.0,
                               log=lambda *args, **kwargs: None)
    return result, out, png


def test_the_viewer_loads_the_recording_and_spans_its_samples(rendered) -> None:
    result, out, _ = rendered
    assert result["loaded"], result
    assert "panic" not in result
    table = np.genfromtxt(out / "unsuppressed" / "trajectory.csv", delimiter=",", names=True)
    first, last = result["sim_time_s"]  # what the viewer itself holds, from its state
    # the recording also holds the rig's pose at t = 0 (before the first output sample)
    assert 0.0 <= first <= table["t_s"][0] + 1e-9
    assert last == pytest.approx(table["t_s"][-1], abs=1e-6)
    assert result["view_reports"] == {}


def test_every_view_draws_the_data(rendered) -> None:
    result, _, _ = rendered
    failed = {name: check for name, check in result["pixels"].items() if not check["ok"]}
    assert not failed, failed
    errors = rrd_render.console_errors(result["console"])
    assert errors == [], errors


@pytest.mark.parametrize("name", ["rig 3D view", "abad plot", "exfl plot", "supr plot",
                                  "drives plots", "time panel"])
def test_the_pixel_checks_fail_on_a_view_painted_over(rendered, name: str) -> None:
    """The same screenshot with one view's area filled with its own background colour (the
    median of its pixels): that view's check fails, the others still pass."""
    _, _, png = rendered
    image = rrd_render._image(png).copy()
    boxes = rrd_render.regions(image)
    x0, y0, x1, y1 = boxes[name]
    image[y0:y1, x0:x1] = np.median(image[y0:y1, x0:x1].reshape(-1, 3), axis=0)
    checks = rrd_render.pixel_checks(image, boxes)
    key = "time panel data row" if name == "time panel" else name
    assert not checks[key]["ok"]
    assert all(check["ok"] for other, check in checks.items() if other != key)

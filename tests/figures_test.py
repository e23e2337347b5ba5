"""Every report figure writes a PNG, the same bytes on every run."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from rig import figures
from rig.frequency_response import FrequencyResponse
from rig.metrics import MetricsError

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
RATE_HZ = 100.0
T = np.arange(round(8 * RATE_HZ)) / RATE_HZ
DEG = math.pi / 180.0
REFERENCE = {
    "abad": 3 * DEG * np.sin(2 * np.pi * 4.5 * T),
    "exfl": 5 * DEG * np.sin(2 * np.pi * 5.0 * T + 1.0) + 2 * DEG * np.sin(2 * np.pi * 0.5 * T),
    "supr": None,
}
SIMULATED = {
    "abad": 0.95 * 3 * DEG * np.sin(2 * np.pi * 4.5 * (T - 0.01)),
    "exfl": 0.9 * REFERENCE["exfl"],
    "supr": None,
}
FREQUENCIES = np.array([1.0, 2.0, 4.0, 8.0, 12.0])
RESPONSE = FrequencyResponse(
    frequencies=FREQUENCIES,
    amplitudes=np.radians([2.0, 8.0]),
    gain={"abad": np.ones((2, 5)), "supr": np.full((2, 5), 0.8)},
    phase={"abad": -np.radians(3.0) * FREQUENCIES * np.ones((2, 1)),
           "supr": -np.radians(5.0) * FREQUENCIES * np.ones((2, 1))},
    residual={"abad": np.zeros((2, 5)), "supr": np.zeros((2, 5))},
)


def _draw_all(folder: Path) -> list[Path]:
    return [
        figures.plot_time_overlay(T, REFERENCE, SIMULATED, folder / "time.png", title="demo"),
        figures.plot_spectra(T, REFERENCE, SIMULATED, folder / "spectra.png"),
        figures.plot_scatter(T, REFERENCE, SIMULATED, folder / "scatter.png"),
        figures.plot_pearson_bars(
            {"patient 2 R": {"abad": 0.9666, "exfl": 0.9946, "supr": 0.9653},
             "patient 4 L": {"abad": 0.78, "exfl": 0.97}},
            folder / "pearson.png",
        ),
        figures.plot_bode(RESPONSE, folder / "bode.png"),
        figures.plot_suppression(T, REFERENCE, {"abad": 0.2 * REFERENCE["abad"],
                                                "exfl": REFERENCE["exfl"]},
                                 folder / "nested" / "suppression.png"),
    ]


@pytest.fixture(scope="module")
def drawn(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    return _draw_all(tmp_path_factory.mktemp("figures"))


def test_every_figure_writes_a_png_and_returns_its_path(drawn: list[Path]) -> None:
    for path in drawn:
        assert path.is_file()
        content = path.read_bytes()
        assert content.startswith(PNG_SIGNATURE)
        assert len(content) > 10_000
        assert b"Software" not in content


def test_figures_are_byte_for_byte_reproducible(drawn: list[Path], tmp_path: Path) -> None:
    for first, second in zip(drawn, _draw_all(tmp_path), strict=True):
        assert first.read_bytes() == second.read_bytes(), first.name


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda path: figures.plot_pearson_bars({}, path), "no recordings"),
        (lambda path: figures.plot_time_overlay(T, {"abad": T}, {"abad": T[:-1]}, path),
         "abad: simulated has 799 samples, t has 800"),
        (lambda path: figures.plot_scatter(T, {"abad": T}, {}, path),
         "abad: reference is present but simulated is not"),
    ],
)
def test_bad_inputs_raise_and_write_nothing(call, match: str, tmp_path: Path) -> None:
    path = tmp_path / "figure.png"
    with pytest.raises(MetricsError, match=match):
        call(path)
    assert not path.exists()


def test_every_plot_keeps_its_legend_when_the_first_axis_is_missing(tmp_path: Path) -> None:
    """The bundled phone recordings have no abad: the legend moves to the next panel
    (matplotlib warns when a legend finds no labelled lines)."""
    no_abad = {"abad": None, "exfl": REFERENCE["exfl"], "supr": None}
    reduced = {"abad": None, "exfl": 0.5 * REFERENCE["exfl"], "supr": None}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        figures.plot_time_overlay(T, no_abad, reduced, tmp_path / "time.png")
        figures.plot_spectra(T, no_abad, reduced, tmp_path / "spectra.png")
        figures.plot_suppression(T, no_abad, reduced, tmp_path / "suppression.png")

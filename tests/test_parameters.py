"""The parameter file: every number has a source; bad files give errors that name the problem."""

import shutil

import pytest

from harpy_wbc import ParameterError, load_parameters
from harpy_wbc.model.parameters import DEFAULT_PARAMETER_FILE


def test_every_value_has_a_source_and_unit(params):
    assert len(params.sources) > 40
    for name, source in params.sources.items():
        assert source.strip(), name
        assert params.units[name].strip(), name


def test_figures_from_the_sources(params):
    assert params.drive.peak_torque == 8.5
    assert params.drive.max_velocity == 29.7
    assert params.drive.gear_ratio == 30
    assert params.drive.encoder_counts_per_rev == 8192
    assert params.thruster.max_thrust == 53.0
    assert params.total_mass == pytest.approx(4.0, abs=0.05)
    assert "thesis" in params.source("drive.peak_torque")


def _copy(tmp_path, replace=None):
    text = DEFAULT_PARAMETER_FILE.read_text()
    if replace:
        old, new = replace
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / "params.toml"
    path.write_text(text)
    return path


def test_missing_file_names_it(tmp_path):
    with pytest.raises(ParameterError, match="not found.*nope.toml"):
        load_parameters(tmp_path / "nope.toml")


def test_malformed_toml_names_the_file(tmp_path):
    path = _copy(tmp_path, ("[mass]", "[mass"))
    with pytest.raises(ParameterError, match="params.toml could not be read"):
        load_parameters(path)


def test_negative_mass_is_refused(tmp_path):
    path = _copy(tmp_path, ("femur = { value = 0.16", "femur = { value = -0.16"))
    with pytest.raises(ParameterError, match=r"mass.femur: must be > 0"):
        load_parameters(path)


def test_empty_source_is_refused(tmp_path):
    path = _copy(tmp_path, ('source = "drake 0.20 x 0.8"', 'source = " "'))
    with pytest.raises(ParameterError, match="source is empty"):
        load_parameters(path)


def test_missing_entry_is_named(tmp_path):
    text = DEFAULT_PARAMETER_FILE.read_text()
    lines = [line for line in text.splitlines() if not line.startswith("stiffness")]
    path = tmp_path / "params.toml"
    path.write_text("\n".join(lines))
    with pytest.raises(ParameterError, match="missing parameter ankle_spring.stiffness"):
        load_parameters(path)


def test_inverted_range_is_refused(tmp_path):
    path = _copy(tmp_path, ("knee = { value = [0.15, 2.60]", "knee = { value = [2.60, 0.15]"))
    with pytest.raises(ParameterError, match="lower < upper"):
        load_parameters(path)

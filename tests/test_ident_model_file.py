"""Must-show 4: an identified axis-model file changes the plan as the identified inertia says."""

import numpy as np
import pytest
import yaml

from ident.friction import friction_map
from ident.model_file import AxisTable, IdentifiedAxis, update_axis_model, write_axis_model
from planner import AxisModel, Limits, State, plan
from planner.model_file import load_model

LIMITS = Limits.symmetric(100.0, 0.5, 2.0)  # thesis 4.6
STEP = (State(0.0, 0.0, 0.0), State(0.05, 0.0, 0.0))


def test_identified_inertia_in_the_model_file_sets_the_plans_duration(tmp_path):
    # 0.22 kg m^2: the upper arm of thesis Table 4.3, as the oscillation test identifies it
    path = update_axis_model(tmp_path / "axis1.yaml", inertia=0.2203, identified={"inertia": "oscillation, 10 Hz"})
    model, _ = load_model(str(path))
    identified = plan(*STEP, LIMITS, model)
    assumed = plan(*STEP, LIMITS, AxisModel(inertia=0.1, gear=33.0, tau_ext=0.0, h=4e-4))
    assert assumed.samples == 106          # thesis: 42.4 ms with I = 0.1
    assert identified.samples > assumed.samples
    assert identified.samples == plan(*STEP, LIMITS, AxisModel(inertia=0.2203)).samples


def test_model_file_keeps_earlier_results_and_the_planner_accepts_every_field(tmp_path):
    path = tmp_path / "axis1.yaml"
    theta = np.linspace(0.0, 0.1, 2000)
    table = friction_map(theta, 0.05 + 0.01 * np.sin(33 * theta), np.full(theta.size, 0.038))
    update_axis_model(path, friction=table, current_loop={"num": [2646.2, 2.09e6], "den": [1.0, 7774.0, 2.06e6]})
    update_axis_model(path, inertia=AxisTable(np.array([-1.0, 1.0]), np.array([0.2, 0.24])), identified={"inertia": "x"})
    data = yaml.safe_load(path.read_text())
    assert data["friction"]["tau_nm"] == pytest.approx(table.mean_nm.tolist())
    assert data["current_loop"]["den"][1] == 7774.0
    model, _ = load_model(str(path))
    assert model.inertia(0.0) == pytest.approx(0.22)


def test_model_file_is_written_whole_or_not_at_all(tmp_path):
    path = write_axis_model(tmp_path / "axis1.yaml", IdentifiedAxis(inertia=0.22))
    before = path.read_text()
    with pytest.raises(ValueError, match="inertia"):
        write_axis_model(path, IdentifiedAxis(inertia=-1.0))
    assert path.read_text() == before and sorted(p.name for p in tmp_path.iterdir()) == ["axis1.yaml"]

"""Files a scenario names: an aircraft parameter file and a terrain file, beside the scenario."""

import re

import numpy as np
import pytest
import yaml

from planning.flight.aircraft import AIRCRAFT_DIR
from planning.world.arrays import build_scenario_arrays
from planning.world.files import aircraft_source, copy_named_files, named_files
from planning.world.scenario import ScenarioError
from scenarios import load_scenario, shipped


def _scenario_with_files(tmp_path):
    """tiny.yaml in ``tmp_path/sc`` with its aircraft in ``sc/craft/`` and terrain in ``sc/``."""
    doc = yaml.safe_load(shipped("tiny").read_text())
    folder = tmp_path / "sc"
    (folder / "craft").mkdir(parents=True)
    (folder / "craft" / "plane.yaml").write_bytes((AIRCRAFT_DIR / "aerosonde.yaml").read_bytes())
    rows = round(doc["roi"]["height_ft"] / doc["roi"]["cell_ft"])
    cols = round(doc["roi"]["width_ft"] / doc["roi"]["cell_ft"])
    np.save(folder / "ground.npy", np.full((rows, cols), 100.0))
    doc["aircraft"]["model"] = "craft/plane.yaml"
    doc["terrain"] = {"method": "file", "file": "ground.npy"}
    path = folder / "scenario.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path, doc


def test_aircraft_file_is_read_from_the_scenario_folder(tmp_path, monkeypatch):
    path, _ = _scenario_with_files(tmp_path)
    monkeypatch.chdir(tmp_path)  # not the scenario's folder: the path is the scenario's
    scenario = load_scenario(path)
    arrays = build_scenario_arrays(scenario)
    assert arrays.aircraft_model == str((path.parent / "craft" / "plane.yaml").resolve())
    reference = build_scenario_arrays(load_scenario(shipped("tiny")))
    assert arrays.weight_lbf == pytest.approx(reference.weight_lbf)


def test_copies_take_both_files_along(tmp_path):
    path, doc = _scenario_with_files(tmp_path)
    assert named_files(doc) == [("terrain.file", "ground.npy"),
                                ("aircraft.model", "craft/plane.yaml")]
    dest = tmp_path / "run"
    copies = copy_named_files(path.parent, doc, dest)
    assert copies == [dest / "ground.npy", dest / "craft" / "plane.yaml"]
    (dest / "scenario.yaml").write_text(path.read_text())
    assert load_scenario(dest / "scenario.yaml").aircraft.model == "craft/plane.yaml"


def test_shipped_names_pass_unchanged_and_escapes_are_refused(tmp_path):
    assert aircraft_source("aerosonde", tmp_path) == "aerosonde"
    message = re.escape("aircraft.model: '../plane.yaml' leads outside")
    with pytest.raises(ScenarioError, match=message):
        aircraft_source("../plane.yaml", tmp_path)

"""The setpoint table's sidecar: one typed reader (validated) and one writer."""

from __future__ import annotations

import json

import pytest

from gaitopt.controller import Sidecar, load_table
from gaitopt.core.errors import InputError
from gaitopt.core.gait import Gait
from gaitopt.core.robot import load_robot
from gaitopt.export import setpoints, write_setpoints

ROBOT = load_robot()
GAIT = Gait.from_degrees(5, 0, 180, 1.2)


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    path = tmp_path_factory.mktemp("sidecar") / "t.csv"
    write_setpoints(setpoints(GAIT, ROBOT, strides=2, check_hardware=False), path)
    return path


def test_the_file_is_the_writers_text_and_reads_back_the_same(exported):
    text = exported.with_suffix(".json").read_text()
    side = load_table(exported, ROBOT).sidecar
    assert side.to_json() == text  # one writer: reading and writing again changes nothing
    assert Sidecar.from_dict(json.loads(text), ROBOT, "t") == side
    assert side.gait_params == GAIT and side.legs == 1 and side.csv_file == "t.csv"
    assert side.rows == len(exported.read_text().splitlines()) - 1


def test_entries_it_does_not_know_are_kept(exported):
    d = json.loads(exported.with_suffix(".json").read_text())
    d["lab_notes"] = {"operator": "ko", "wall": "carpet"}
    side = Sidecar.from_dict(d, ROBOT, "t")
    assert side.extra == {"lab_notes": d["lab_notes"]}
    assert side.to_dict()["lab_notes"] == d["lab_notes"]


@pytest.mark.parametrize("key,value,needle", [
    ("rate_hz", "fast", "rate_hz must be a number"), ("rows", 2.5, "rows must be an integer"),
    ("outside_validated", None, "outside_validated must be a list of strings"),
    ("stride_start_s", [0.0, "x"], "stride_start_s must be a list of times"),
    ("extrapolated", "no", "extrapolated must be true or false"),
    ("plan", [1], "plan must be a JSON object"), ("gait", None, "gait must be a JSON object"),
])
def test_a_bad_entry_is_one_line_naming_it(exported, key, value, needle):
    d = json.loads(exported.with_suffix(".json").read_text())
    d[key] = value
    with pytest.raises(InputError) as exc:
        Sidecar.from_dict(d, ROBOT, "sidecar t.json")
    assert needle in str(exc.value) and "\n" not in str(exc.value)

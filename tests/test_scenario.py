"""The scenario file: printed defaults load back, and bad keys are named."""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import ilcrot
from ilcrot._internal.config import ConfigError
from ilcrot.experiments.scenario import Scenario, default_scenario, load_scenario, scenario_from_dict, scenario_toml


def test_printed_default_scenario_loads_back_equal(tmp_path: Path) -> None:
    path = tmp_path / "s.toml"
    path.write_text(scenario_toml())
    assert load_scenario(path) == default_scenario()


def test_every_printed_key_is_commented() -> None:
    for line in scenario_toml().splitlines():
        if "=" in line and not line.startswith("#"):
            assert "  # " in line, f"no comment on: {line}"


def test_a_partial_file_changes_only_what_it_names(tmp_path: Path) -> None:
    path = tmp_path / "s.toml"
    path.write_text("seed = 7\n[servo.q4]\ndelay_s = 0.02\n[kinematic.algorithm]\nlearn_jacobian = true\n")
    s = load_scenario(path)
    assert s.seed == 7 and s.servo.q4.delay_s == 0.02 and s.kinematic.algorithm.learn_jacobian
    assert s.servo.q1 == default_scenario().servo.q1 and s.robot == default_scenario().robot


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("sed = 1\n", "sed: unknown key"),
        ("[servo.q4]\ndelay = 0.1\n", "servo.q4.delay: unknown key"),
        ("[oct]\nshape = [96, 96]\n", "oct.shape: expected an array of 3 values"),
        ("[oct]\nmeasure = 'laser'\n", "oct.measure: expected one of 'oct', 'direct'"),
        ("[kinematic]\niterations = -1\n", "kinematic.iterations: expected a value >= 0"),
        ("[servo.q4]\ndamping = -1.0\n", "servo.q4.damping: expected a value > 0"),
        ("[dynamic.algorithm]\nmethod = 'full'\n", "dynamic.algorithm.method: expected one of"),
        ("[robot.errors]\nq3_scale = 'one'\n", "robot.errors.q3_scale: expected a number"),
    ],
)
def test_bad_scenarios_name_the_key(tmp_path: Path, text: str, key: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=key.replace("[", r"\[").replace("(", r"\(")):
        load_scenario(path)


def test_random_robot_errors_are_seeded() -> None:
    s = scenario_from_dict({"robot": {"random_errors_seed": 3}})
    a = s.robot.true_robot().tip(ilcrot.IRISS_HOME)
    b = s.robot.true_robot().tip(ilcrot.IRISS_HOME)
    assert (a == b).all()
    assert not (a == default_scenario().robot.true_robot().tip(ilcrot.IRISS_HOME)).all()


def test_scenario_command_prints_valid_toml_and_rejects_bad_files(tmp_path: Path) -> None:
    out = subprocess.run([sys.executable, "-m", "ilcrot", "scenario"], capture_output=True, text=True, check=True)
    assert scenario_from_dict(tomllib.loads(out.stdout)) == Scenario()
    bad = tmp_path / "bad.toml"
    bad.write_text("[oct.tool]\ntip_radius_um = -5.0\n")
    res = subprocess.run([sys.executable, "-m", "ilcrot", "scenario", "--config", str(bad)], capture_output=True, text=True)
    assert res.returncode == 2 and "oct.tool.tip_radius_um: expected a value >= 5" in res.stderr

"""The command line never surprises: every user error is one line naming the flag (exit 2)
found before any work starts; Ctrl-C says what was saved and how to continue (exit 130);
--config on every simulating command; --quiet silences all but errors; resume says what it
loaded and ran; infeasibility is said on stderr; stderr speaks µm and counts in good grammar."""

from __future__ import annotations

import re
import shlex
from pathlib import Path
from typing import Any

import pytest
from ilcrot import cli
from ilcrot.cli._common import plural, with_micro

SMALL = ["--measure", "direct", "--depth-max-mm", "0.5", "--roll-max-deg", "60", "--roll-step-deg", "20"]


def _forbid_work(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make every heavy entry point fail loudly: a usage error must be found before them."""

    def boom(*_: Any, **__: Any) -> Any:
        raise AssertionError("work started before the options were checked")

    import ilcrot.dynamic.loop as dyn
    import ilcrot.experiments.budget as budget
    import ilcrot.experiments.demo as demo
    import ilcrot.experiments.fault_campaign as campaign
    import ilcrot.experiments.sweep as sweep
    import ilcrot.experiments.sweep_trials as sweep_trials
    import ilcrot.kinematic.loop as kin

    monkeypatch.setattr(kin.KinematicILC, "start", boom)
    monkeypatch.setattr(kin.KinematicILC, "run", boom)
    monkeypatch.setattr(dyn.DynamicILC, "run", boom)
    monkeypatch.setattr(budget, "run_budget", boom)
    monkeypatch.setattr(demo, "run_demo", boom)
    monkeypatch.setattr(campaign, "campaign_run", boom)
    monkeypatch.setattr(sweep, "run_sweep", boom)
    monkeypatch.setattr(sweep_trials, "learned_run", boom)


def _main(argv: list[str]) -> int:
    """cli.main, with argparse's own exits turned into the status they carry."""
    try:
        return cli.main(argv)
    except SystemExit as exc:
        return int(exc.code or 0)


NO_DIR = "/nonexistent-ilcrot-dir/out.json"
MISTAKES = [
    (["kinematic", "--seed", "-1"], "--seed"),
    (["kinematic", "--seed", "x"], "--seed"),
    (["kinematic", "--iterations", "100000000000"], "--iterations"),
    (["kinematic", "--gain", "0"], "--gain"),
    (["kinematic", "--averages", "0"], "--averages"),
    (["kinematic", "--roll-step-deg", "0"], "--roll-step-deg"),
    (["kinematic", "--json", NO_DIR], "--json"),
    (["kinematic", "--config", "/nonexistent.toml"], "--config"),
    (["kinematic", "--bogus"], "--bogus"),
    (["dynamic", "--seed", "-1"], "--seed"),
    (["dynamic", "--iterations", "101"], "--iterations"),
    (["dynamic", "--gain", "-1"], "--gain"),
    (["dynamic", "--roll-limit-deg", "-5"], "--roll-limit-deg"),
    (["dynamic", "--json", NO_DIR], "--json"),
    (["budget", "--json", NO_DIR], "--json"),
    (["budget", "--workers", "0"], "--workers"),
    (["demo", "--config", "/nonexistent.toml"], "--config"),
    (["demo", "--scenario", "nope"], "--scenario"),
    (["faults", "--runs", "0"], "--runs"),
    (["faults", "--iterations", "51"], "--iterations"),
    (["faults", "--json", NO_DIR], "--json"),
    (["sweep", "--draws", "0"], "--draws"),
    (["sweep", "--seed0", "-1"], "--seed0"),
    (["sweep", "--kinematic-iterations", "51"], "--kinematic-iterations"),
    (["sweep", "--json", NO_DIR], "--json"),
    (["trials", "--eyes", "0"], "--eyes"),
    (["trials", "--json", NO_DIR], "--json"),
    (["scenario", "--config", "/nonexistent.toml"], "--config"),
    (["nocommand"], "nocommand"),
    (["--bogus"], "--bogus"),
    (["tip", "/nonexistent-volume.oct"], "/nonexistent-volume.oct: no such file"),
    (["tip", "/nonexistent-volume.npy", "--voxel-um", "1", "2"], "--voxel-um"),
    (["trials", "--bogus", "1"], "ilcrot trials: error: unrecognized arguments: --bogus 1"),
]


@pytest.mark.parametrize(("argv", "flag"), MISTAKES, ids=[" ".join(a) for a, _ in MISTAKES])
def test_a_user_error_is_one_line_naming_the_flag_before_any_work(
    argv: list[str], flag: str, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], tmp_path: Path,
) -> None:
    _forbid_work(monkeypatch)
    monkeypatch.chdir(tmp_path)  # default output directories land here, if any
    assert _main(argv) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert flag in lines[0] and "error" in lines[0], lines[0]
    assert "Traceback" not in err


def test_state_refuses_a_directory_that_is_not_empty(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    _forbid_work(monkeypatch)
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "notes.txt").write_text("mine")
    assert _main(["kinematic", *SMALL, "--state", str(busy)]) == 2
    err = capsys.readouterr().err
    assert "--state" in err and "not empty" in err and len(err.strip().splitlines()) == 1
    assert sorted(p.name for p in busy.iterdir()) == ["notes.txt"]  # nothing written into it


def test_json_into_a_missing_directory_fails_before_the_run_and_names_no_temp_file(
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    _forbid_work(monkeypatch)
    assert _main(["faults", "--runs", "1", "--json", NO_DIR]) == 2
    err = capsys.readouterr().err
    assert "/nonexistent-ilcrot-dir" in err and ".tmp" not in err


def test_ctrl_c_says_what_was_saved_and_the_exact_resume_command(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    import ilcrot.kinematic.workspace as workspace

    real_step = workspace.KinematicWorkspace.step
    calls = {"n": 0}

    def interrupting_step(self: Any) -> bool:
        calls["n"] += 1
        if calls["n"] == 3:  # rounds 0 and 1 are saved, then the user presses Ctrl-C
            raise KeyboardInterrupt
        return bool(real_step(self))

    monkeypatch.setattr(workspace.KinematicWorkspace, "step", interrupting_step)
    state = tmp_path / "run"
    argv = ["kinematic", *SMALL, "--iterations", "3", "--state", str(state), "--json", str(tmp_path / "a.json")]
    assert cli.main(argv) == 130
    err = capsys.readouterr().err
    last = err.strip().splitlines()[-1]
    assert "Traceback" not in err and "interrupted" in last and "iterations 0..1 saved" in last, last
    command = last.split("continue with: ", 1)[1]
    words = shlex.split(command)
    assert words[:2] == ["ilcrot", "kinematic"] and "--resume" in words and str(state) in words
    monkeypatch.setattr(workspace.KinematicWorkspace, "step", real_step)
    assert cli.main(words[1:]) == 0  # the printed command continues the run as it is
    err = capsys.readouterr().err
    assert "1 iteration saved there" in err and "ran 2 more iterations" in err, err


def test_ctrl_c_without_state_says_nothing_was_saved(monkeypatch: pytest.MonkeyPatch,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    import ilcrot.dynamic.loop as dyn

    def interrupted(*_: Any, **__: Any) -> Any:
        raise KeyboardInterrupt

    monkeypatch.setattr(dyn.DynamicILC, "run", interrupted)
    assert cli.main(["dynamic", "--iterations", "1"]) == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "interrupted; nothing was saved" in err[-1]  # the first line: what started


def test_resume_says_how_many_iterations_were_saved_and_how_many_it_ran(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    s = str(tmp_path / "s")
    assert cli.main(["kinematic", *SMALL, "--iterations", "2", "--state", s, "--json", str(tmp_path / "a.json")]) == 0
    capsys.readouterr()
    assert cli.main(["kinematic", *SMALL, "--iterations", "1", "--resume", s, "--json", str(tmp_path / "b.json")]) == 0
    err = capsys.readouterr().err
    assert "2 iterations saved there" in err and "uses the first 1 and runs none" in err and "--iterations 2" in err
    assert cli.main(["kinematic", *SMALL, "--iterations", "3", "--resume", s, "--json", str(tmp_path / "c.json")]) == 0
    err = capsys.readouterr().err
    assert "2 iterations saved there; running up to 3" in err and "ran 1 more iteration" in err, err


def test_quiet_silences_everything_but_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["kinematic", *SMALL, "--iterations", "1", "--quiet", "--json", str(tmp_path / "k.json")]) == 0
    assert capsys.readouterr().err == ""
    assert cli.main(["dynamic", "--iterations", "0", "--quiet", "--json", str(tmp_path / "d.json")]) == 0
    assert capsys.readouterr().err == ""
    assert cli.main(["kinematic", "--quiet", "--seed", "-1"]) == 2
    assert "--seed" in capsys.readouterr().err


@pytest.mark.parametrize("command", ["kinematic", "dynamic", "budget", "trials", "sweep", "faults", "demo"])
def test_every_simulating_command_takes_config_and_quiet(command: str) -> None:
    args = cli.build_parser().parse_args([command, "--config", "my.toml", "--quiet"])
    assert args.config == "my.toml" and args.quiet is True


SMALL_SCENARIO = """\
seed = 4
[oct]
measure = "direct"
[kinematic]
iterations = 1
[kinematic.grid]
roll_deg = [0.0, 30.0, 60.0]
depth_mm = [0.0, 0.5]
[dynamic]
iterations = 0
"""


def test_kinematic_and_dynamic_run_the_scenario_of_config(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import json

    toml = tmp_path / "small.toml"
    toml.write_text(SMALL_SCENARIO)
    assert cli.main(["kinematic", "--config", str(toml), "--json", str(tmp_path / "k.json")]) == 0
    k = json.loads((tmp_path / "k.json").read_text())
    assert k["seed"] == 4 and k["measure"] == "direct" and len(k["rms_um"]) == 2  # the scenario's 1 iteration
    err = capsys.readouterr().err
    assert "2 depths x 3 rolls, 1 iteration" in err, err
    assert cli.main(["dynamic", "--config", str(toml), "--json", str(tmp_path / "d.json")]) == 0
    d = json.loads((tmp_path / "d.json").read_text())
    assert d["seed"] == 4 and len(d["joints"][0]["max_error"]) == 1  # the scenario's 0 iterations
    bad = tmp_path / "bad.toml"
    bad.write_text("[kinematic]\niterations = 51\n")
    assert cli.main(["kinematic", "--config", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "--config" in err and "kinematic.iterations" in err and "50.0" not in err, err


def test_infeasible_trajectory_is_said_on_stderr(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["dynamic", "--roll-limit-deg", "95", "--iterations", "1", "--quiet",
                     "--json", str(tmp_path / "d.json")]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and re.search(r"infeasible in \d+ segments? \(q4", err[0]), err


def test_stderr_speaks_micrometres_and_counts_in_good_grammar(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert plural(1, "iteration") == "1 iteration" and plural(2, "draw") == "2 draws" and plural(0, "eye") == "0 eyes"
    assert with_micro("rms 12.5 um, max (3 um) [4] um; umbrella") == "rms 12.5 µm, max (3 µm) [4] µm; umbrella"
    assert cli.main(["kinematic", *SMALL, "--iterations", "1", "--json", str(tmp_path / "k.json")]) == 0
    err = capsys.readouterr().err
    assert re.search(r"\b1 iteration$", err, re.MULTILINE) and "1 iterations" not in err
    assert "µm" in err and not re.search(r"\d um\b", err), err


class _Terminal:
    """A text stream that says it is a terminal."""

    def __init__(self) -> None:
        self.text = ""

    def write(self, s: str) -> int:
        self.text += s
        return len(s)

    def flush(self) -> None:
        pass

    def isatty(self) -> bool:
        return True


def _row(seed: int) -> dict[str, int]:
    return {"x": seed}


def test_sweep_progress_goes_through_the_one_helper_quiet_off_a_terminal(
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    import sys

    from ilcrot.experiments.sweep import run_sweep

    assert [r["x"] for r in run_sweep(_row, [0, 1, 2], workers=1, progress=True)] == [0, 1, 2]
    assert capsys.readouterr().err == ""  # stderr is a pipe here: nothing drawn
    term = _Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    run_sweep(_row, [0, 1, 2], workers=1, progress=True)
    assert "ilcrot sweep: 3/3 (100 %)" in term.text or "ilcrot sweep: 1/3" in term.text, term.text
    term.text = ""
    run_sweep(_row, [0, 1, 2], workers=1, progress=False)
    assert term.text == ""


def test_dynamic_progress_shows_the_time_left_on_a_terminal(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import sys

    term = _Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    assert cli.main(["dynamic", "--iterations", "2", "--json", str(tmp_path / "d.json")]) == 0
    assert "dynamic ILC: 1/3" in term.text and "left" in term.text, term.text
    assert "dynamic ILC: iteration 2: max error q1" in term.text and "deg" in term.text


def test_a_real_sigint_exits_130_with_one_line_and_no_traceback(tmp_path: Path) -> None:
    import json
    import signal
    import subprocess
    import sys
    import time

    state = tmp_path / "run"
    argv = [sys.executable, "-m", "ilcrot", "kinematic", "--depth-max-mm", "0.5", "--roll-max-deg", "60",
            "--roll-step-deg", "20", "--iterations", "50", "--state", str(state), "--json", str(tmp_path / "k.json")]
    # SIGINT back to its default in the child: a shell's background job would start it ignored
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        manifest = state / "manifest.json"
        if manifest.is_file() and "1" in json.loads(manifest.read_text()).get("iterations", {}):
            break
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    assert last.startswith("ilcrot kinematic: interrupted; iterations 0..") and f"--resume {state}" in last, last


def test_unconverged_and_frozen_points_are_one_line_even_under_quiet(tmp_path: Path,
                                                                      capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["kinematic", *SMALL, "--fault", "saturation", "--iterations", "4", "--quiet",
                     "--json", str(tmp_path / "k.json")]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unresponsive" in err[0] and "unconverged" in err[0], err

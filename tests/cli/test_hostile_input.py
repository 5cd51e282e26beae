"""Bad input on every surface is one line, ``pidga: error: ...`` naming the file, key and what was
expected, and exit 2: never a traceback, never a silently accepted mistake (issue 27 item 14)."""

from __future__ import annotations

import copy
import json

import pytest

from pidga.cli import main


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    assert main(["tune", "--generations", "1", "--population", "6", "--out", str(out), "--quiet"]) == 0
    return json.loads((out / "results.json").read_text())


def _one_line(capsys, code: int, *needles: str) -> None:
    err = capsys.readouterr().err.strip().splitlines()
    err = [line for line in err if not line.endswith(" ...")]  # a status line, printed after 2 s of work
    assert code == 2 and len(err) == 1 and err[0].startswith("pidga: error: "), err
    for needle in needles:
        assert needle in err[0], err[0]


SCENARIO_FILES = {
    "[[task]]\ntarget = [1, 2]\nbogus = 3\n": ("task 1 key 'bogus'", "valid: q0, target"),
    "[[task]]\ntarget = [0.5, 0.5]\nmove_time = 10\nduration = 2\n": ("move_time", "within the duration"),
    '[[task]]\ntarget = "up"\n': ("task 1 target", "list of numbers"),
    "[[task]]\ntarget = [1, 2, 3]\n": ("task 1 target", "needs 2 values"),
    '[[task]]\ntarget = [0.5, 0.5]\nduration = "long"\n': ("task 1 duration", "a number"),
    'payload = "heavy"\n': ("key 'payload'", "LOW:HIGH"),
    "[[model]]\nmass_scale = 'x'\n": ("model 1 mass_scale", ">= 0"),
    "task = 3\n": ("task", "[[task]] tables"),
}


@pytest.mark.parametrize("text", list(SCENARIO_FILES))
def test_scenario_files(tmp_path, capsys, text):
    f = tmp_path / "s.toml"
    f.write_text(text)
    _one_line(capsys, main(["simulate", "--scenarios", str(f)]), str(f), *SCENARIO_FILES[text])


def test_a_single_task_in_a_scenario_file_is_run(tmp_path, capsys):
    f = tmp_path / "s.toml"
    f.write_text("[[task]]\ntarget = [0.5, 0.5]\n")
    assert main(["simulate", "--scenarios", str(f)]) == 0
    assert "task 1, nominal model" in capsys.readouterr().out  # not silently the nominal task


OPTIONS = [
    (["simulate", "--trajectory", ""], ("--trajectory", "CSV file")),
    (["simulate", "--encoder-counts", "1.5"], ("--encoder-counts", "whole counts")),
    (["simulate", "--encoder-counts", "1e30"], ("--encoder-counts", "2^40")),
    (["simulate", "--delay", "1000000"], ("--delay", "past the horizon")),
    (["simulate", "--samples", "1000000", "--payload", "0:1"], ("--samples", "more than pidga runs")),
    (["simulate", "--moves", "1000000"], ("--moves", "more than pidga runs")),
    (["tune", "--restarts", "2", "--generations", "1"], ("--restarts", "--optimizer cmaes")),
    (["compare", "--seeds", "1000000000"], ("--seeds", "more than pidga compares")),
    (["view", "--html", "/proc/x.html"], ("--html", "virtual file system")),
    (["tune", "--out", "/sys/pidga-x", "--generations", "1"], ("--out", "virtual file system")),
]


@pytest.mark.parametrize(("argv", "needles"), OPTIONS, ids=[" ".join(a[:3]) for a, _ in OPTIONS])
def test_options(capsys, argv, needles):
    _one_line(capsys, main(argv), *needles)


def test_a_trajectory_with_blank_lines_is_read(tmp_path, capsys):
    for text in ("\nt,joint1,joint2\n0,0,0\n1,1,1\n", "t,joint1,joint2\n\n0,0,0\n1,1,1\n"):
        f = tmp_path / "traj.csv"
        f.write_text(text)
        assert main(["simulate", "--trajectory", str(f), "--duration", "1"]) == 0
    capsys.readouterr()


BROKEN = {
    "task_dt_negative": (lambda d: d["task"].__setitem__("dt", -0.001), "'task.dt' must be a step > 0"),
    "controller_str": (lambda d: d.__setitem__("controller", "x"), "'controller' must be a table"),
    "limits_effort_str": (lambda d: d["limits"].__setitem__("effort", "x"), "'limits.effort'"),
    "joint_types_int": (lambda d: d["limits"].__setitem__("joint_types", 5), "'limits.joint_types'"),
    "task_str": (lambda d: d.__setitem__("task", "x"), "'task' must be a table"),
    "joint_names_str": (lambda d: d.__setitem__("joint_names", "abc"), "'joint_names'"),
    "baselines_str": (lambda d: d.__setitem__("baselines", "x"), "'baselines'"),
    "period_negative": (lambda d: d["controller"].__setitem__("control_period", -1), "'controller.control_period'"),
    "kp_strings": (lambda d: d["best"]["gains"].__setitem__("kp", ["a", "b"]), "not Kp, Ki, Kd lists"),
    "best_str": (lambda d: d.__setitem__("best", "x"), "'best' must be a table"),
}


@pytest.mark.parametrize("case", list(BROKEN))
def test_malformed_results_read_by_export(tmp_path, capsys, results, case):
    data = copy.deepcopy(results)
    change, needle = BROKEN[case]
    change(data)
    f = tmp_path / "results.json"
    f.write_text(json.dumps(data))
    code = main(["export", "--results", str(f), "--format", "ros2-jtc", "--out", str(tmp_path / "c.yaml")])
    _one_line(capsys, code, needle)
    assert not (tmp_path / "c.yaml").exists()


READERS = [
    ["report", "{f}"],
    ["export", "--results", "{f}", "--format", "mjcf", "--out", "{o}"],
    ["verify", "--results", "{f}"],
    ["view", "--results", "{f}", "--html", "{o}"],
]


@pytest.mark.parametrize("argv", READERS, ids=[a[0] for a in READERS])
def test_deeply_nested_json(tmp_path, capsys, argv):
    f = tmp_path / "deep.json"
    f.write_text("[" * 100_000 + "]" * 100_000)
    argv = [a.format(f=f, o=tmp_path / "out.html") for a in argv]
    _one_line(capsys, main(argv), "deep.json", "RecursionError")


def test_hostile_yaml_and_mjcf_baselines(tmp_path, capsys):
    nested = tmp_path / "nested.yaml"
    nested.write_text("a: " + "[" * 10_000 + "]" * 10_000 + "\n")
    _one_line(capsys, main(["tune", "--baseline-from", str(nested), "--generations", "1"]), "nested too deeply")
    keys = tmp_path / "keys.yaml"
    keys.write_text("? [a, b]\n: 1\n")
    _one_line(capsys, main(["tune", "--baseline-from", str(keys), "--generations", "1"]), "keys.yaml")
    bomb = tmp_path / "bomb.yaml"
    rows = ['a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    rows += [f"{b}: &{b} [{', '.join(['*' + a] * 9)}]" for a, b in zip("abcdef", "bcdefg", strict=True)]
    bomb.write_text("\n".join(rows) + "\n")
    _one_line(capsys, main(["tune", "--baseline-from", str(bomb), "--generations", "1"]), "bomb.yaml")
    deep = tmp_path / "deep.xml"
    deep.write_text("<mujoco><default>" + "".join(f"<default class='c{i}'>" for i in range(3000))
                    + "</default>" * 3000 + "</default></mujoco>")  # fmt: skip
    _one_line(capsys, main(["tune", "--baseline-from", str(deep), "--generations", "1"]), "deep.xml")


def test_hostile_checkpoints(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["tune", "--generations", "1", "--population", "6", "--out", str(out), "--quiet"]) == 0
    capsys.readouterr()
    path = out / "checkpoint.json"
    good = json.loads(path.read_text())
    path.write_text(json.dumps({**good, "version": "2"}))
    _one_line(capsys, main(["tune", "--resume", str(out)]), "version '2' is not supported (expected 2)")
    path.write_text(json.dumps(good).replace('"version": 2', '"version": ' + "9" * 5001))
    _one_line(capsys, main(["tune", "--resume", str(out)]), "corrupt checkpoint")

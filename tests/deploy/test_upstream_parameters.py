"""Every key pidga writes into a ROS 2 file is declared, with its type, by the release it targets.

The parameter definitions of ros2_controllers' ``joint_trajectory_controller`` and
``pid_controller`` at each release tag are kept verbatim in ``data/upstream`` (sources in
``data/upstream/SOURCES.md``). A controller node accepts undeclared parameters without a word,
so a key the release does not declare is silently ignored on the robot: Humble's
``pid_controller`` given ``i_clamp`` clamps its integral to the default [0, 0].
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

import pidga
from pidga.control.controller import PIDConfig
from pidga.control.laws import DISTROS, FEEDFORWARD_NOW, LEGACY, REF, RELEASE
from pidga.deploy.export import export_gains, gain_set

DATA = Path(__file__).parent / "data" / "upstream"
FILES = {"ros2-jtc": "joint_trajectory_controller_parameters.yaml", "ros2-pid": "pid_controller.yaml"}
#: Keys read by the controller manager or the controller's base class, not the parameter file.
FRAMEWORK = {"type"}
TYPES = {"double": float, "bool": bool, "string": str, "string_array": list, "int": int}


def declared(tag: str, fmt: str) -> dict[tuple[str, ...], str]:
    """``{path: type}`` of a release's parameter file (``__map_*`` levels as ``"*"``)."""
    root = yaml.safe_load((DATA / f"ros2_controllers-{tag}-{FILES[fmt]}").read_text())
    (body,) = root.values()
    out: dict[tuple[str, ...], str] = {}

    def walk(node: dict, path: tuple[str, ...]) -> None:
        for key, value in node.items():
            if not isinstance(value, dict):
                continue
            name = "*" if key.startswith("__map_") else key
            if "type" in value and not isinstance(value["type"], dict):
                out[path + (name,)] = value["type"]
            else:
                walk(value, path + (name,))

    walk(body, ())
    return out


def written(params: dict, path: tuple[str, ...] = ()) -> list[tuple[tuple[str, ...], object]]:
    out = []
    for key, value in params.items():
        if isinstance(value, dict):
            out += written(value, path + (key,))
        else:
            out.append((path + (key,), value))
    return out


def _match(path: tuple[str, ...], keys: dict[tuple[str, ...], str], joints: tuple[str, ...]) -> str | None:
    generic = tuple("*" if p in joints else p for p in path)
    return keys.get(generic)


def _export(robot, fmt: str, distro: str, **controller) -> tuple[dict, str]:
    source = gain_set(robot, GAINS(robot), PIDConfig(law="ros2-jtc", distro=distro, **controller))
    text, _ = export_gains(fmt, source, dt=0.001)
    name = "joint_trajectory_controller" if fmt == "ros2-jtc" else "pid_controller"
    return yaml.safe_load(text)[name]["ros__parameters"], text


def GAINS(robot) -> pidga.Gains:  # noqa: N802 - a constant per robot
    n = robot.n
    return pidga.Gains(np.full((1, n), 97.5), np.full((1, n), 98.0), np.full((1, n), 13.5))


@pytest.mark.parametrize("fmt", sorted(FILES))
@pytest.mark.parametrize("distro", sorted(RELEASE))
def test_every_key_written_is_declared_by_the_release_with_its_type(kinova, fmt, distro):
    keys = declared(RELEASE[distro], fmt)
    params, _ = _export(kinova, fmt, distro)
    for path, value in written(params):
        if path[-1] in FRAMEWORK and len(path) == 1:
            continue
        kind = _match(path, keys, kinova.joint_names)
        assert kind is not None, f"{distro} ({RELEASE[distro]}) {fmt}: {'.'.join(path)} is not declared"
        expected = TYPES[kind]
        assert isinstance(value, expected) and not (expected is float and isinstance(value, bool)), (
            f"{'.'.join(path)}: {value!r} is not a {kind}"
        )


@pytest.mark.parametrize("fmt", sorted(FILES))
@pytest.mark.parametrize("distro", sorted(RELEASE))
def test_the_clamps_that_keep_the_integral_alive_are_set(kinova, fmt, distro):
    """Whichever integral clamp the release reads is written and open (an unset clamp
    defaults to 0: no integral at all)."""
    keys = declared(RELEASE[distro], fmt)
    params, _ = _export(kinova, fmt, distro)
    for joint in kinova.joint_names:
        g = params["gains"][joint]
        read = [k for k in ("i_clamp", "i_clamp_max", "i_clamp_min") if ("gains", "*", k) in keys]
        assert read, f"{distro} {fmt} declares no integral clamp"
        for k in read:
            if k == "i_clamp" and {"i_clamp_max", "i_clamp_min"} <= {p[-1] for p in keys if p[:2] == ("gains", "*")}:
                continue  # superseded where both exist (JTC 4.27+ reads the max/min pair)
            assert k in g, f"{distro} {fmt}: {joint} lacks {k} (its default 0 clamps the integral to zero)"
            assert (g[k] > 0) if k != "i_clamp_min" else (g[k] < 0)


@pytest.mark.parametrize("fmt", sorted(FILES))
@pytest.mark.parametrize("distro", sorted(RELEASE))
def test_continuous_joints_wrap_where_the_release_has_the_switch(kinova, fmt, distro):
    keys = declared(RELEASE[distro], fmt)
    params, _ = _export(kinova, fmt, distro)
    has_switch = ("gains", "*", "angle_wraparound") in keys
    for joint, kind in zip(kinova.joint_names, kinova.joint_types, strict=True):
        g = params["gains"][joint]
        if has_switch:
            assert g["angle_wraparound"] is (kind == "continuous"), joint
        else:
            assert "angle_wraparound" not in g
    assert "continuous" in kinova.joint_types


@pytest.mark.parametrize("fmt", sorted(FILES))
@pytest.mark.parametrize("distro", sorted(RELEASE))
def test_the_header_links_the_release_it_is_for(kinova, fmt, distro):
    _, text = _export(kinova, fmt, distro)
    head = "\n".join(line for line in text.splitlines() if line.startswith("#"))
    assert ("/blob/master/" in head) is (distro == "rolling")
    assert f"/blob/{REF.get(distro, distro)}/" in head


def test_an_older_jazzy_release_would_ignore_the_new_clamps():
    """Why the release matters: Jazzy's JTC before 4.27.0 reads only ``i_clamp`` (hence
    ``--distro jazzy-4.26``, which writes it and simulates Humble's law there)."""
    old, new = declared("4.26.0", "ros2-jtc"), declared("4.42.1", "ros2-jtc")
    assert ("gains", "*", "i_clamp_max") not in old and ("gains", "*", "i_clamp_max") in new
    assert ("gains", "*", "i_clamp") in old
    law = PIDConfig(law="ros2-jtc", distro="jazzy-4.26")
    from pidga.control.controller import settings

    assert settings(law, 1e-3)["legacy"][0] == 1  # Humble's law


def test_a_runs_results_carry_the_joint_kinds_to_the_export(tmp_path, capsys):
    from pidga.cli import main

    out = tmp_path / "run"
    args = ["tune", "--robot", "kinova", "--law", "ros2-jtc", "--distro", "humble", "--duration", "0.3"]
    code = main([*args, "--generations", "1", "--population", "4", "--workers", "0", "--out", str(out)])
    assert code in (0, 4)
    capsys.readouterr()
    code = main(["export", "--results", str(out), "--format", "ros2-pid", "--out", str(tmp_path / "pid.yaml")])
    assert code == 0
    data = yaml.safe_load((tmp_path / "pid.yaml").read_text())
    gains = data["pid_controller"]["ros__parameters"]["gains"]
    kinova = pidga.load_robot("kinova")
    for joint, kind in zip(kinova.joint_names, kinova.joint_types, strict=True):
        assert gains[joint]["angle_wraparound"] is (kind == "continuous")
        assert gains[joint]["i_clamp_max"] > 0 > gains[joint]["i_clamp_min"]


def test_every_target_has_its_release_files():
    assert set(RELEASE) == set(DISTROS)
    for distro, tag in RELEASE.items():
        for name in FILES.values():
            assert (DATA / f"ros2_controllers-{tag}-{name}").is_file(), (distro, name)
        assert (DATA / f"ros2_controllers-{tag}-joint_trajectory_controller.cpp").is_file(), distro


def _feedforward_source(tag: str) -> str:
    """Where the JTC at ``tag`` reads the velocity it scales by ``ff_velocity_scale_``."""
    code = (DATA / f"ros2_controllers-{tag}-joint_trajectory_controller.cpp").read_text()
    import re

    (found,) = set(re.findall(r"\((\w+)\.velocities\[\w+\]\s*\*\s*ff_velocity_scale_", code))
    return found


@pytest.mark.parametrize("distro", DISTROS)
def test_the_feed_forward_is_read_when_the_release_reads_it(distro):
    """Humble and Jazzy up to 4.16.0 take the velocity feed-forward from the reference now
    (``state_desired_``); from 4.17.0 on one period ahead (``command_next_``). pidga's law reads
    it the same way for each target."""
    from pidga.control.controller import settings

    source = _feedforward_source(RELEASE[distro])
    assert source == ("state_desired_" if distro in FEEDFORWARD_NOW else "command_next_"), distro
    law = PIDConfig(law="ros2-jtc", distro=distro, ff_velocity_scale=1.0)
    assert settings(law, 1e-3)["feedforward_now"][0] == (distro in FEEDFORWARD_NOW)
    assert settings(law, 1e-3)["legacy"][0] == (distro in LEGACY)


def test_the_jazzy_ranges_split_where_the_feed_forward_moved():
    assert _feedforward_source("4.16.0") == "state_desired_"
    assert _feedforward_source("4.17.0") == "command_next_"


@pytest.mark.parametrize("distro", DISTROS)
def test_the_feed_forward_timing_is_simulated(arm, distro):
    """A moving reference with ``ff_velocity_scale``: the targets that read the feed-forward a
    period ahead give another run than those that read it now, and equal runs within each."""
    from pidga.sim.reference import QuinticMove

    task = pidga.Task(q0=np.zeros(2), reference=QuinticMove(np.zeros(2), np.array([0.5, 0.3]), 0.5), duration=0.8)
    gains = pidga.Gains(np.full((1, 2), 50.0), np.full((1, 2), 5.0), np.full((1, 2), 10.0))

    def run(target: str) -> float:
        law = PIDConfig(law="ros2-jtc", distro=target, ff_velocity_scale=5.0, control_period=0.004)
        return float(pidga.simulate(arm, gains, task, law).ise.sum())

    now, ahead = run("humble"), run("kilted")
    assert abs(now - ahead) > 1e-6 * now
    mine = run(distro)
    if distro in LEGACY:
        # Humble's PID; its feed-forward as the release reads it.
        assert mine == (now if distro in FEEDFORWARD_NOW else run("jazzy-4.26"))
    else:
        assert mine == ahead


def test_rollings_pid_is_kilteds():
    """control_toolbox's PID on master is the kilted branch's line for line, but for the licence
    header's comments (the law pidga simulates for ``rolling`` is ``kilted``'s)."""

    def code(branch: str) -> list[str]:
        text = (DATA / f"control_toolbox-{branch}-pid.cpp").read_text()
        return [line.strip() for line in text.splitlines() if line.strip() and not line.strip().startswith("//")]

    assert code("master") == code("kilted")

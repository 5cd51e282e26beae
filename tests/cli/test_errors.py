"""Bad input gives one clear line and exit code 2; wild gains never crash or give NaN."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pidga
from pidga.cli import main
from pidga.outputs.results import atomic_write

GOOD = (
    '<robot name="r"><link name="base"/><link name="l1"><inertial><mass value="{mass}"/>'
    '<inertia ixx="{ixx}" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>'
    '<joint name="j1" type="{type}"><parent link="{parent}"/><child link="l1"/><axis xyz="{axis}"/>'
    '<limit lower="-3" upper="3" effort="10" velocity="5"/></joint></robot>'
)


def urdf(**kw: str) -> str:
    values = {"mass": "1", "ixx": "0.01", "type": "revolute", "parent": "base", "axis": "0 0 1", **kw}
    return GOOD.format(**values)


def cli(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def write(tmp_path: Path, name: str, data: str | bytes) -> str:
    path = tmp_path / name
    path.write_bytes(data if isinstance(data, bytes) else data.encode())
    return str(path)


CASES = [
    ("empty.urdf", "", "is empty"),
    ("binary.urdf", b"\x00\x01\x02binary", "binary file"),
    ("text.urdf", "just some words", "is not valid XML"),
    ("page.urdf", "<html><body/></html>", "not a URDF (root element <html>"),
    ("dangling.urdf", urdf(parent="nowhere"), "joint 'j1' names parent link 'nowhere', which does not exist"),
    ("weird.urdf", urdf(type="hinge"), "joint 'j1' has unknown type 'hinge'"),
    ("fixed.urdf", urdf(type="fixed"), "has no movable joint"),
    ("negative.urdf", urdf(mass="-2"), "link 'l1' has a negative mass"),
    ("nan.urdf", urdf(mass="nan"), "link 'l1' has a non-finite mass"),
    ("word.urdf", urdf(mass="heavy"), '<mass value="heavy"> is not a number'),
    ("inertia.urdf", urdf(ixx="-1"), "link 'l1' has an inertia that is not positive semi-definite"),
    ("axis.urdf", urdf(axis="0 0 0"), "joint 'j1' has a zero or non-finite axis"),
    (
        "massless.urdf",
        urdf(mass="0", ixx="0").replace('izz="0.01"', 'izz="0"').replace('iyy="0.01"', 'iyy="0"'),
        "joint 'j1': moves no mass or inertia",
    ),
]


@pytest.mark.parametrize("name,content,needle", CASES, ids=[c[0] for c in CASES])
def test_bad_urdf_files(tmp_path, capsys, name, content, needle):
    path = write(tmp_path, name, content)
    code, out, err = cli(capsys, "simulate", "--robot", path)
    assert code == 2, out
    assert needle in err and name in err
    assert err.count("\n") == 1 and "Traceback" not in err


def test_missing_file_and_directory(tmp_path, capsys):
    code, _, err = cli(capsys, "simulate", "--robot", str(tmp_path / "none.urdf"))
    assert code == 2 and "none.urdf: no such file" in err
    code, _, err = cli(capsys, "simulate", "--robot", str(tmp_path))
    assert code == 2 and "is a directory" in err


def test_pinocchio_alone_would_accept_a_negative_mass():
    # Why pidga checks URDFs itself: Pinocchio builds this model without complaint.
    import pinocchio as pin

    model = pin.buildModelFromXML(urdf(mass="-2"))
    assert model.inertias[1].mass == -2
    with pytest.raises(pidga.RobotError):
        pidga.load_robot(urdf(mass="-2"))


def test_debug_shows_the_traceback(capsys):
    with pytest.raises(pidga.RobotError):
        main(["--debug", "simulate", "--robot", "no_such_robot_here"])


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["--gains", "nan,1,1,1,1,1"], "'nan' is not a number"),
        (["--gains", "1e999,1,1,1,1,1"], "is not a finite number"),
        (["--duration", "-1"], "--duration: must be > 0"),
        (["--q0", "pi,pi,pi"], "--q0: needs 2 values"),
        (["--q0", "7,0"], "q0: joint 'joint1' = 7 is outside its limits"),
        (["--derivative-filter", "-0.1"], "--derivative-filter: must be >= 0 [s, a time constant]"),
    ],
)
def test_bad_values(capsys, argv, needle):
    code, _, err = cli(capsys, "simulate", *argv)
    assert code == 2 and needle in err and err.count("\n") == 1


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["--bounds", "10:1"], "low 10 > high 1"),
        (["--bounds", "kq=0:1"], "unknown term 'kq'"),
        (["--bounds", "0-100"], "must be LOW:HIGH"),
        (["--population", "1"], "--population: must be >= 2"),
        (["--generations", "ten"], "'ten' is not a whole number"),
        (["--crossover-prob", "2"], "--crossover-prob: must be in [0, 1]"),
        (["--baseline", "1,2"], "--baseline: needs 6 values"),
    ],
)
def test_bad_tune_values(capsys, argv, needle):
    code, _, err = cli(capsys, "tune", *argv)
    assert code == 2 and needle in err and err.count("\n") == 1


def test_nan_gains_refused_by_the_library():
    with pytest.raises(pidga.ConfigError, match="finite"):
        pidga.Gains.from_vector([np.nan, 1, 1, 1, 1, 1])
    with pytest.raises(pidga.ConfigError, match="finite"):
        pidga.Gains(kp=[[np.inf]], ki=[[0.0]], kd=[[0.0]])


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    st.lists(
        st.lists(st.floats(min_value=-1e6, max_value=1e6, allow_nan=False), min_size=6, max_size=6),
        min_size=1,
        max_size=4,
    ),
    st.booleans(),
)
def test_any_gains_give_finite_metrics(arm, vectors, saturate):
    task = pidga.Task.step(pidga.paper_task().q0, pidga.paper_task().reference.target, 0.5)
    res = pidga.simulate(arm, pidga.Gains.from_vector(np.array(vectors)), task, pidga.PIDConfig(saturate=saturate))
    for arr in (res.q, res.v, res.tau, res.e, res.peak_tau, res.final_error, *res.integrals.values()):
        assert np.all(np.isfinite(arr))
    from pidga.tuning.objective import Objective

    assert np.all(np.isfinite(Objective()(res)))


def test_atomic_write_keeps_the_old_file_when_writing_fails(tmp_path):
    target = tmp_path / "results.json"
    target.write_text('{"old": true}')

    def broken(handle):
        handle.write(b'{"new": ')
        raise RuntimeError("killed mid-write")

    with pytest.raises(RuntimeError):
        atomic_write(target, broken)
    assert json.loads(target.read_text()) == {"old": True}
    assert [p.name for p in tmp_path.iterdir()] == ["results.json"]


def _tune_cmd(out: Path) -> list[str]:
    return [sys.executable, "-m", "pidga.cli", *_tune_args(out)]


def _tune_args(out: Path) -> list[str]:
    return [
        "tune",
        "--out",
        str(out),
        "--generations",
        "100",
        "--population",
        "8",
        "--duration",
        "1",  # the paper's task over 1 s: 100 generations (1 s, idle) still far outlast the 0.2 s before the signal
        "--no-replay",
        "--quiet",
    ]


def _terminal_signals() -> None:
    """In the child: Ctrl-C as on a terminal, even when this suite runs as a background job
    (whose shell makes SIGINT ignored, which children inherit)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_interrupt_then_resume_equals_uninterrupted_run(tmp_path, capsys):
    """Ctrl-C and SIGTERM after the first generation, each resumed: both end where one
    uninterrupted run does (run once for both). The signalled runs are processes of their own;
    the straight run and the resumes run here, as the library's callers run them."""
    from pidga.cli import main

    assert main(_tune_args(tmp_path / "straight")) == 0, capsys.readouterr().err
    b = json.loads((tmp_path / "straight" / "results.json").read_text())
    for sig in (signal.SIGINT, signal.SIGTERM):
        interrupted = tmp_path / f"interrupted-{sig.name}"
        proc = subprocess.Popen(
            _tune_cmd(interrupted), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            preexec_fn=_terminal_signals,
        )  # fmt: skip
        checkpoint = interrupted / "checkpoint.json"
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not checkpoint.exists():  # written after the first generation
            time.sleep(0.02)
        time.sleep(0.2)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=120)
        assert proc.returncode == 128 + sig, err
        assert "Traceback" not in err and "--resume" in err
        partial = json.loads((interrupted / "results.json").read_text())
        assert partial["interrupted"] is True and partial["generations"] < 100

        capsys.readouterr()
        assert main(["tune", "--resume", str(interrupted), "--quiet"]) == 0, capsys.readouterr().err
        a = json.loads((interrupted / "results.json").read_text())
        assert a["best"]["vector"] == b["best"]["vector"], sig.name
        assert a["history"]["best"] == b["history"]["best"], sig.name
        assert a["evaluations"] == b["evaluations"] and a["interrupted"] is False, sig.name


def test_resume_refuses_changed_config_or_urdf(tmp_path, capsys):
    arm = tmp_path / "arm.urdf"
    arm.write_text(pidga.paper_robot().urdf_xml)
    out = tmp_path / "run"
    code, _, _ = cli(
        capsys, "tune", "--robot", str(arm), "--out", str(out), "--generations", "2", "--population", "4", "--quiet"
    )
    assert code == 0
    code, _, err = cli(capsys, "tune", "--resume", str(out), "--seed", "9")
    assert code == 2 and "'config.seed' was 0" in err
    arm.write_text(pidga.scale_link_mass(arm.read_text(), "link2", 1.5))
    code, _, err = cli(capsys, "tune", "--resume", str(out))
    assert code == 2 and "URDF of" in err and "changed" in err
    code, _, err = cli(capsys, "tune", "--resume", str(tmp_path / "nothing"))
    assert code == 2 and "no checkpoint" in err
    (out / "checkpoint.json").write_text("{not json")
    code, _, err = cli(capsys, "tune", "--resume", str(out))
    assert code == 2 and "corrupt checkpoint" in err

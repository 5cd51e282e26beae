"""Meshcat in a real headless browser: the HTML export and a live server."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import pidga
from pidga.outputs.viewer import Rollout, ViewConfig, build_animation, export_html, geometry_model
from pidga.tuning.presets import PAPER_GA
from tests.browser import changed_fraction, frames, page, require_browser, wait_for_scene

pytest.importorskip("meshcat")


@pytest.fixture(scope="module")
def paper_rollouts():
    robot, task = pidga.paper_robot(), pidga.paper_task()
    gains = pidga.Gains.stack([pidga.Gains.from_vector(PAPER_GA), pidga.paper_preset().baseline])
    res = pidga.simulate(robot, gains, task)
    return robot, task, [Rollout("tuned", res, 0), Rollout("baseline", res, 1)]


def test_html_export_renders_moves_and_stays_offline(tmp_path, paper_rollouts):
    require_browser()
    robot, task, rollouts = paper_rollouts
    path = export_html(tmp_path / "replay.html", robot, rollouts, task.reference.target, ViewConfig(clean=True))
    assert path.stat().st_size > 100_000
    outside: list[str] = []
    with page() as pg:
        pg.on("request", lambda r: outside.append(r.url) if not r.url.startswith(("file:", "data:", "blob:")) else None)
        pg.goto(path.as_uri())
        wait_for_scene(pg)
        shots = []
        for t in (0.0, 0.4):
            pg.evaluate(f"viewer.animator.pause(); viewer.animator.seek({t}); viewer.set_dirty && viewer.set_dirty()")
            frames(pg)
            shots.append(pg.screenshot())
        (tmp_path / "t0.png").write_bytes(shots[0])
        (tmp_path / "t04.png").write_bytes(shots[1])
    assert changed_fraction(shots[0]) > 0.002  # an empty scene scores 0
    assert shots[0] != shots[1]  # the arm moved between the two times
    assert outside == []


def test_empty_clean_scene_scores_zero(tmp_path):
    """The pixel test cannot pass on an empty page."""
    require_browser()
    html = tmp_path / "empty.html"
    html.write_text("<html><body style='background:#fff'></body></html>")
    with page() as pg:
        pg.goto(html.as_uri())
        assert changed_fraction(pg.screenshot()) == 0.0


def test_ur5_meshes_resolve_from_the_installed_package(ur5):
    visual = geometry_model(ur5, "visual")
    meshes = [g.meshPath for g in visual.geometryObjects if "/" in g.meshPath]  # not BOX etc.
    assert len(meshes) >= 6 and all(os.path.exists(m) for m in meshes)
    # "auto" avoids the DAE visuals and sends the collision meshes as loaded triangles.
    auto = geometry_model(ur5)
    assert auto.ngeoms >= 6 and all(g.meshPath == "" or "/" not in g.meshPath for g in auto.geometryObjects)
    assert all(g.geometry.num_vertices > 0 for g in auto.geometryObjects if hasattr(g.geometry, "num_vertices"))


def test_auto_geometry_reads_the_dae_visuals_from_the_text_and_loads_only_the_collision_meshes(ur5, arm, monkeypatch):
    """A URDF drawn with COLLADA meshes (the UR5's) is shown by its collision meshes; which kind
    it is comes from the URDF text, as the loaded visual model would say, without loading the
    visual meshes (two thirds of a UR5 replay's time)."""
    import pinocchio as pin

    from pidga.model.urdf import collada_visuals
    from pidga.outputs import viewer

    for robot, dae in ((ur5, True), (arm, False)):
        visual = pin.buildGeomFromUrdfString(robot.full_model, robot.urdf_xml, pin.GeometryType.VISUAL,
                                             package_dirs=list(robot.package_dirs))  # fmt: skip
        assert any(str(g.meshPath).lower().endswith(".dae") for g in visual.geometryObjects) is dae
        assert collada_visuals(robot.urdf_xml) is dae
    asked: list[object] = []
    real = pin.buildGeomFromUrdfString
    monkeypatch.setattr(pin, "buildGeomFromUrdfString", lambda *a, **k: asked.append(a[2]) or real(*a, **k))
    assert viewer._geometry(ur5)[1] == "collision" and asked == [pin.GeometryType.COLLISION]
    asked.clear()
    assert viewer._geometry(arm)[1] == "visual" and asked == [pin.GeometryType.VISUAL]


def test_panda_scene_builds(panda):
    import meshcat

    from pidga.outputs.meshcat_server import MeshcatServer
    from pidga.outputs.viewer import connect

    res = pidga.simulate(panda, pidga.default_gains(panda), pidga.default_task(panda, duration=0.2))
    with MeshcatServer() as server:
        scene = build_animation(panda, connect(server), [Rollout("tuned", res)], target=panda.home)
        assert set(scene.copies) == {"tuned", "tuned_target"}
    assert isinstance(meshcat.Visualizer, type)


def test_view_config_is_checked():
    from pidga.outputs.meshcat_server import ViewerError

    with pytest.raises(ViewerError, match="time scale"):
        ViewConfig(time_scale=0)
    with pytest.raises(ViewerError, match="geometry"):
        ViewConfig(geometry="wire")


def test_unrecorded_rollout_is_refused(paper_rollouts):
    robot, task, _ = paper_rollouts
    quiet = pidga.simulate(robot, pidga.paper_preset().baseline, task, config=pidga.SimConfig(record=False))
    from pidga.outputs.meshcat_server import ViewerError

    with pytest.raises(ViewerError, match="without recording"):
        build_animation(robot, None, [Rollout("x", quiet)])


def test_live_server_serves_renders_and_stops():
    require_browser()
    proc = subprocess.Popen(
        [sys.executable, "-m", "pidga.cli", "view", "--compare", ",".join(map(str, PAPER_GA))],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # Ctrl-C as on a terminal, even when the suite runs as a background job (SIGINT ignored).
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        line = proc.stdout.readline()
        match = re.search(r"(http://\S+)", line)
        assert match, line + proc.stderr.read()
        url = match.group(1)
        with page() as pg:
            pg.goto(url)
            shot = wait_for_scene(pg, min_fraction=0.001)
        # The default (non-clean) scene has a grey background: compare against it loosely.
        assert changed_fraction(shot, background=(0.85, 0.85, 0.85)) > 0.01
    finally:
        # This pidga's own server processes (not those of another test running beside it).
        children = subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True, text=True).stdout.split()
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=30)
    assert proc.returncode == 0
    assert children, "pidga view started no server process"
    # Gone with pidga; on a loaded machine the exit can take a moment (bounded, 10 s).
    deadline = time.monotonic() + 10.0
    alive = children
    while alive and time.monotonic() < deadline:
        time.sleep(0.1)
        alive = [pid for pid in alive if Path(f"/proc/{pid}").exists()
                 and "zombie" not in Path(f"/proc/{pid}/status").read_text(errors="ignore").lower()]  # fmt: skip
    assert not alive, f"the meshcat server outlived pidga: {alive}"


def test_port_in_use_is_a_clear_error(capsys):
    import socket

    from pidga.cli import main

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        assert main(["view", "--port", str(port)]) == 2
    err = capsys.readouterr().err
    assert f"cannot listen on port {port}" in err and err.count("\n") == 1


def test_cli_html_export(tmp_path, capsys):
    from pidga.cli import main

    out = tmp_path / "a.html"
    assert main(["view", "--html", str(out), "--time-scale", "2"]) == 0
    assert out.stat().st_size > 100_000 and "wrote" in capsys.readouterr().out
    assert main(["view", "--results", str(tmp_path / "nope"), "--html", str(out)]) == 2


def test_the_command_port_stays_on_loopback_when_the_page_is_shared():
    from pidga.outputs.meshcat_server import MeshcatServer

    with MeshcatServer(host="0.0.0.0") as server:
        assert server.zmq_url.startswith("tcp://127.0.0.1:")  # scene commands: this machine only
        assert server.web_url.startswith("http://0.0.0.0:")  # the page itself is shared


def test_the_recorded_scene_is_the_one_a_meshcat_server_exports():
    """export_html records the scene in-process: the page replays the same commands, in the
    same order, as Meshcat's own server returns for the same scene (UUIDs aside)."""
    import base64
    import re

    import umsgpack

    from pidga.outputs.meshcat_server import MeshcatServer
    from pidga.outputs.meshcat_static import recording_visualizer
    from pidga.outputs.viewer import Rollout, build_animation, connect

    preset = pidga.paper_preset()
    res = pidga.simulate(preset.robot, preset.baseline, preset.task, None, pidga.SimConfig(dt=1e-3, record=True))
    rollouts = [Rollout("PID1", res)]
    with MeshcatServer() as server:
        served = connect(server)
        build_animation(preset.robot, served, rollouts)
        theirs = served.static_html()
    ours = recording_visualizer()
    build_animation(preset.robot, ours, rollouts)
    mine = ours.static_html()
    uuid = re.compile(r"^[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}$")

    def canon(x, names):  # UUIDs renamed in order of appearance
        if isinstance(x, dict):
            return {k: canon(v, names) for k, v in x.items()}
        if isinstance(x, list):
            return [canon(v, names) for v in x]
        return names.setdefault(x, f"U{len(names)}") if isinstance(x, str) and uuid.match(x) else x

    def scene(blobs):
        return [canon(umsgpack.unpackb(base64.b64decode(b)), {}) for b in blobs]

    # Meshcat's page fetches each blob as a data: URL; ours lists them for the page to decode.
    listed = re.search(r"\}\)\(\[(.*?)\]\);", mine, re.S)
    assert listed is not None and "fetch(" not in mine.split("new MeshCat.Viewer(")[1]
    ours_blobs = re.findall(r'"([A-Za-z0-9+/=]+)"', listed.group(1))
    assert len(scene(ours_blobs)) > 10
    assert scene(ours_blobs) == scene(re.findall(r'base64,([A-Za-z0-9+/=]+)"', theirs))
    assert mine.count("new MeshCat.Viewer(") == 1 and "handle_command_bytearray" in mine

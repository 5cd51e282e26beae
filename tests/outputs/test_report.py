"""report.html and the replay, opened in headless Chromium offline, and the report's content."""

from __future__ import annotations

import io

import numpy as np
import pytest

import pidga
from pidga.cli import main
from pidga.outputs.report import verdict
from tests.browser import changed_fraction, frames, page, require_browser


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "d"
    assert main(["tune", "--generations", "3", "--out", str(out), "--quiet"]) == 0
    return out


def test_every_run_folder_has_a_report_and_a_replay(paper_run):
    text = (paper_run / "report.html").read_text()
    for needle in ("two_link_arm", "joint1", "PID1", "tuned gains beat PID1 on ISE", "reproduce with",
                   "pidga tune --generations 3", "peak |v|", "effort limit", "replay.html"):  # fmt: skip
        assert needle in text, needle
    assert text.count("data:image/png;base64,") == 5
    assert "http://" not in text and "https://" not in text  # nothing fetched: self-contained


def test_report_opens_offline_with_tables_and_figures(paper_run):
    require_browser()
    with page(1280, 1600) as pg:
        requests: list[str] = []
        pg.on("request", lambda r: requests.append(r.url))
        pg.goto((paper_run / "report.html").as_uri())
        pg.wait_for_function(
            "Array.from(document.images).filter(i => i.complete && i.naturalWidth > 100).length >= 4", timeout=30000
        )
        assert pg.locator("table").count() >= 3
        images = pg.evaluate("Array.from(document.images).filter(i => i.complete && i.naturalWidth > 100).length")
        assert images >= 4
        shot = pg.screenshot()
    assert not [u for u in requests if not u.startswith(("file:", "data:", "about:"))]
    assert changed_fraction(shot) > 0.05  # not a blank page
    (paper_run / "report.png").write_bytes(shot)


def _robot_box_fraction(pg, times) -> float:
    """Share of the viewport covered by the bounding box of the robots' pixels over the given
    animation times (the legend overlay and the controls bar masked out)."""
    import matplotlib.image as mpimg

    union = None
    for t in times:
        pg.evaluate(f"viewer.animator.pause(); viewer.animator.seek({t}); viewer.set_dirty()")
        frames(pg)
        img = mpimg.imread(io.BytesIO(pg.screenshot()), format="png")[..., :3]
        mask = np.abs(img - 1.0).max(axis=-1) > 0.08
        mask[:130, :260] = False  # the legend overlay
        mask[:30, :] = False  # Meshcat's controls bar
        ys, xs = np.nonzero(mask)
        if ys.size == 0:
            continue
        box = np.array([ys.min(), ys.max(), xs.min(), xs.max()])
        union = box if union is None else np.array([min(union[0], box[0]), max(union[1], box[1]),
                                                    min(union[2], box[2]), max(union[3], box[3])])  # fmt: skip
    if union is None:
        return 0.0
    h, w = img.shape[:2]
    return float((union[1] - union[0]) * (union[3] - union[2]) / (h * w))


@pytest.mark.parametrize("robot_name", ["paper", "ur5"])
def test_replay_is_labelled_timed_and_framed(tmp_path, robot_name):
    require_browser()
    from pidga.outputs.viewer import Rollout, ViewConfig, export_html

    preset = pidga.paper_preset() if robot_name == "paper" else pidga.robot_preset(pidga.load_robot("ur5"))
    task = preset.task if robot_name == "paper" else pidga.Task(preset.task.q0, preset.task.reference, 1.5)
    gains = pidga.Gains.stack(
        [preset.baseline, pidga.Gains(preset.baseline.kp * 3, preset.baseline.ki, preset.baseline.kd * 2)]
    )
    res = pidga.simulate(preset.robot, gains, task, None, pidga.SimConfig(record=True))
    html = export_html(tmp_path / "replay.html", preset.robot, [Rollout("tuned", res, 1), Rollout("baseline", res, 0)],
                       task.reference.target, ViewConfig(clean=True))  # fmt: skip
    with page() as pg:
        pg.goto(html.as_uri())
        pg.wait_for_function("typeof viewer !== 'undefined' && viewer.animator.duration > 0", timeout=30000)
        legend = pg.inner_text("#pidga-overlay")
        assert "tuned" in legend and "baseline" in legend and preset.robot.name in legend
        clock = "document.querySelector('#pidga-time')"
        pg.wait_for_function(f"{clock} && {clock}.innerText.startsWith('t = ') && {clock}.innerText !== "
                             "'t = 0.00 s of 0.00 s'", timeout=30000)  # fmt: skip
        assert pg.inner_text("#pidga-time").startswith("t = ")
        assert pg.inner_text("#pidga-time") != "t = 0.00 s of 0.00 s"
        fraction = _robot_box_fraction(pg, [0.0, 0.5 * task.duration, task.duration])
    assert fraction >= 0.15, f"the robots cover only {100 * fraction:.0f} % of the frame"


def test_report_command_rebuilds_and_refuses_a_wrong_folder(paper_run, tmp_path, capsys):
    (paper_run / "report.html").unlink()
    code, out, _ = run(capsys, "report", paper_run)
    assert code == 0 and (paper_run / "report.html").is_file() and "wrote" in out
    code, _, err = run(capsys, "report", tmp_path / "nothing")
    assert code == 2 and "no such file" in err and len(err.strip().splitlines()) == 1


def test_verdict_says_per_joint_what_wins_and_what_it_costs():
    def row(ise, joints, settled=True):
        per_joint = {name: {"overshoot": o, "settling_time": s, "settled": settled} for name, (o, s) in joints.items()}
        return {"metrics": {"ise": ise, "diverged": False, "joints": per_joint}}

    # joint1 got worse while the worst joint got better: said by joint, not hidden in a maximum
    # (a trade-off, said; the verdict stays good).
    text, good = verdict(row(0.3, {"joint1": (14.4, 2.0), "joint2": (1.0, 1.0)}),
                         row(1.5, {"joint1": (0.28, 3.0), "joint2": (15.6, 1.5)}), "PID1")  # fmt: skip
    assert "beat PID1 on ISE" in text and "more overshoot on joint1 (14.4 % vs 0.28 %)" in text and good
    text, good = verdict(row(0.3, {"j": (1.0, 2.0)}), row(1.5, {"j": (5.0, 3.0)}), "PID1")
    assert "no joint overshoots more or settles later" in text and good
    # A joint that never settles is named, never "settle sooner (- s vs - s)".
    text, good = verdict(row(0.3, {"j": (1.0, None)}, settled=False), row(1.5, {"j": (5.0, None)}), "PID1")
    assert "not settled: j" in text and "- s" not in text and not good
    unstable = {
        "verdict": "unstable",
        "linear": {"spectral_radius": 1.01, "failures": ["unstable: a pole at |z| = 1.01"]},
    }
    text, good = verdict({**row(0.3, {"j": (1.0, 2.0)}), "stability": unstable}, row(1.5, {"j": (5.0, 3.0)}), "PID1")
    assert text.startswith("the tuned gains are UNSTABLE") and not good


def test_reproduce_report_has_the_papers_comparison(tmp_path, capsys):
    out = tmp_path / "repro"
    code, _, err = run(capsys, "reproduce", "--generations", "2", "--out", out, "--quiet")
    assert code == 0, err
    text = (out / "report.html").read_text()
    assert "The paper" in text and "paper GA" in text and "Coriolis term is misprinted" in text


def test_the_reports_tables_fit_a_900_px_and_a_1920_px_window(paper_run, tmp_path):
    """The page never scrolls sideways: at 900x1000 the metrics table of a 7-joint arm (wider
    than the window) scrolls inside its own box, and every table's box lies in the window."""
    require_browser()
    panda = tmp_path / "panda"
    assert main(["tune", "--robot", "panda", "--generations", "1", "--out", str(panda), "--quiet", "--no-replay"]) in (
        0,
        4,
    )
    js = (
        "() => ({width: document.documentElement.clientWidth, page: document.documentElement.scrollWidth,"
        " tables: Array.from(document.querySelectorAll('table')).map(t => [t.getBoundingClientRect().left,"
        " t.getBoundingClientRect().right, t.scrollWidth > t.clientWidth])})"
    )
    inner = []
    for folder in (paper_run, panda):
        for width, height in ((900, 1000), (1920, 1080)):
            with page(width, height) as pg:
                pg.goto((folder / "report.html").as_uri())
                frames(pg)
                seen = pg.evaluate(js)
            assert seen["page"] <= seen["width"], (folder.name, width, seen)
            assert len(seen["tables"]) >= 4
            for left, right, scrolls in seen["tables"]:
                assert left >= 0 and right <= seen["width"] + 0.5, (folder.name, width, seen)
                inner.append((folder.name, width, scrolls))
    assert ("panda", 900, True) in inner  # the wide one scrolls in its box at 900 px
    assert not any(scrolls for name, width, scrolls in inner if width == 1920)


def test_a_warning_with_rows_keeps_them_as_rows():
    """The bounds warning is a sentence and a small table in the terminal: the report keeps the
    rows (aligned, one per line) instead of running them into the sentence."""
    from pidga.outputs.report import _warning

    rows = "  j1  kp  upper 100  a <box>\n  j2  kd  lower 0  b"
    text = "2 tuned gains on their search bounds (joint, term, bound, why):\n" + rows
    out = _warning(text)
    assert out.startswith("<div class='warn'>2 tuned gains") and "<pre>  j1  kp  upper 100  a &lt;box&gt;\n  j2" in out
    assert _warning("one line & no rows") == "<div class='warn'>one line &amp; no rows</div>"

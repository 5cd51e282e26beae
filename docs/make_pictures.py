"""Regenerate the README's pictures: docs/response.png and docs/viewer.png.

    python docs/make_pictures.py

Tunes the paper's arm (seed 0, 150 generations), saves its joint responses beside PID1, and
screenshots the replay in headless Chromium (Debian's `chromium` and the `playwright` package
from the test extras) at mid-move.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main() -> None:
    import pidga
    from pidga.outputs.plots import Run, plot_joints, save_figure
    from pidga.outputs.viewer import Rollout, export_html
    from pidga.tuning.config import TuneConfig
    from pidga.tuning.tune import tune

    preset = pidga.paper_preset()
    config = TuneConfig(preset.lower, preset.upper, ga=pidga.GAConfig(max_generations=150), seed=0)
    result = tune(preset, config)
    gains = pidga.Gains.stack([result.best.gains, preset.baseline])
    res = pidga.simulate(preset.robot, gains, preset.task, None, pidga.SimConfig(record=True))
    save_figure(plot_joints([Run("tuned", res, 0), Run("PID1", res, 1)], "q", "Paper arm: tuned vs PID1"),
                HERE / "response.png")  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        html = export_html(Path(tmp) / "replay.html", preset.robot, [Rollout("tuned", res, 0), Rollout("PID1", res, 1)],
                           preset.task.reference.target)  # fmt: skip
        sys.path.insert(0, str(HERE.parent / "tests"))
        from browser import page

        with page(1280, 720) as pg:
            pg.goto(html.as_uri())
            pg.wait_for_function("typeof viewer !== 'undefined' && viewer.animator.duration > 0", timeout=30000)
            pg.evaluate("viewer.animator.pause(); viewer.animator.seek(0.4); viewer.set_dirty()")
            pg.wait_for_timeout(1500)
            (HERE / "viewer.png").write_bytes(pg.screenshot())
    print("wrote", HERE / "response.png", HERE / "viewer.png")


if __name__ == "__main__":
    main()

"""What people read: scenario counts, constraints missed in words with units, the robust
report's prose and tables, one settling criterion (issue 27 items 3 and 4)."""

from __future__ import annotations

import json

import numpy as np

import pidga
from pidga.cli import main
from pidga.cli.tables import format_rows
from pidga.outputs.report import _gains_table
from pidga.outputs.scenario_text import scenario_count, shortfall


def _row(name: str, margin: float, value: float, limit: float, joint: str = "joint1") -> dict:
    return {"met": margin >= 0, "margin": margin, "value": value, "limit": limit, "joint": joint}


def test_counts_and_missed_constraints_are_said_with_units():
    names = [f"{task}, {model}" for task in ("step", "move", "hold") for model in ("nominal", "payload +1 kg")]
    assert scenario_count(names) == "6 scenarios: 3 tasks on 2 models"
    assert scenario_count(["step, nominal"]) == "1 scenarios: 1 task on 1 model"
    rows = [
        {"constraints": {"max_overshoot": _row("o", -17.0, 27.0, 10.0), "max_torque": _row("t", 5.0, 20.0, 25.0)}},
        {"constraints": {"max_overshoot": _row("o", -2.0, 12.0, 10.0), "max_torque": _row("t", 1.0, 24.0, 25.0)}},
        {"constraints": {"max_overshoot": _row("o", 3.0, 7.0, 10.0), "max_torque": _row("t", 1.0, 24.0, 25.0)}},
    ]
    # The worst miss, its unit, the joint, and on how many scenarios; constraints met unsaid.
    assert shortfall(rows) == "overshoot 27 % > 10 % (joint1) on 2 of 3 scenarios"
    rows[0]["constraints"]["max_torque"] = _row("t", -5.0, 30.0, 25.0, "joint2")
    assert shortfall(rows).endswith("; peak torque 30 N m > 25 N m (joint2) on 1 of 3 scenarios")


def test_the_gains_table_is_a_row_per_joint_for_a_seven_joint_arm():
    joints = [f"panda_joint{j}" for j in range(1, 8)]
    entries = [{"label": label, "gains": {k: list(np.arange(7.0) + i) for k in ("kp", "ki", "kd")}, "fitness": 0.1}
               for i, label in enumerate(("tuned", "baseline"))]  # fmt: skip
    html = _gains_table(entries, joints)
    rows = html.split("<tr>")[1:]
    assert len(rows) == 2 + 7 + 1  # labels, Kp/Ki/Kd, a row per joint, the costs
    assert all(r.count("<td>") == 6 for r in rows[2:9])  # 3 gains x 2 sets: as wide for any joint count


def test_never_and_not_settled_are_one_criterion(rng):
    """The Z1 table said "settle: never" on joints the NOT SETTLED list left out (2 % and 5 %)."""
    preset = pidga.paper_preset()
    scaled = preset.baseline.to_vector() * rng.uniform(0.05, 6.0, (24, 1))  # weak to stiff PID1s
    gains = pidga.Gains.from_vector(np.vstack([scaled, rng.uniform(0, 400, (8, 6))]), 2)
    metrics = pidga.compute_metrics(pidga.simulate(preset.robot, gains, preset.task))
    seen = set()
    for i in range(gains.batch):
        row = metrics.row(i)
        if row["diverged"]:
            continue
        for entry in row["joints"].values():
            never = entry["settling_time"] is None
            assert never == (entry["settled"] is False), entry
            seen.add(never)
        text = format_rows([("x", row)], "t")
        loose = [j for j, e in row["joints"].items() if e["settling_time"] is None]
        assert ("NOT SETTLED: " + ", ".join(loose) in text) == bool(loose)
        # The legend explains a "never", and is not repeated under tables without one.
        assert ("settle: within 2 % of each joint's move" in text) == bool(loose)
    assert seen == {True, False}, "the draw should hold settled and unsettled joints"


def test_a_robust_run_says_what_it_missed_and_the_report_explains(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["tune", "--payload", "0:2", "--samples", "2", "--max-overshoot", "0.001", "--holdout", "1",
            "--generations", "2", "--population", "6", "--workers", "0", "--out", str(out)]  # fmt: skip
    code = main(argv)
    text = capsys.readouterr().out
    assert code in (0, 3, 4), text
    assert "scenarios (3 scenarios: 1 task on 3 models)" in text
    missed = [line for line in text.splitlines() if "INFEASIBLE (" in line]
    assert missed and all("overshoot " in line and " % > 0.001 %" in line and " of 3 scenarios" in line
                          for line in missed[:1]), missed  # fmt: skip
    assert "violation" not in "".join(missed)
    page = (out / "report.html").read_text()
    for words in ("tuning scenarios", "held-out check", "meets the constraints", "overshoot margin [%]",
                  "3 scenarios: 1 task on 3 models"):  # fmt: skip
        assert words in page, words
    data = json.loads((out / "results.json").read_text())
    assert data["robust"]["summary"]["tuned"]["feasible"] is False


def test_a_pole_magnitude_is_never_printed_as_1_beside_ok():
    """|z|max gets the decimals it takes to show which side of 1 it is on."""
    from pidga.analysis.verdict import radius_text

    assert radius_text(0.99996) == "0.99996" and radius_text(1.00002) == "1.00002"
    assert radius_text(0.5) == "0.5000" and radius_text(1.0) == "1.0000" and radius_text(0.9995, 5) == "0.99950"
    for r in np.random.default_rng(0).uniform(0.999999, 1.000001, 200):
        assert (float(radius_text(r)) < 1) == (r < 1) and (float(radius_text(r)) > 1) == (r > 1)

"""``scripts/lifecycle_comparison.py`` (the README's lifecycle table) end to end on a tiny budget: one random
design per objective, 1 MGT of 2 passages per update, the reference scenario."""

from __future__ import annotations

import csv
import json
import re

from .test_track_cli import REPO, _run

SCRIPT = str(REPO / "scripts" / "lifecycle_comparison.py")


def test_lifecycle_comparison_smoke(tmp_path):
    out = tmp_path / "lc"
    # the check: seed 1, and a "fine" check at the objective's own settings (the same score, kept from scores/)
    args = [SCRIPT, "--out", str(out), "--budget", "1", "--mgt", "1", "--damage-samples", "2", "--scenarios", "reference",
            "--method", "random", "--seed", "1", "--workers", "1", "--check-seeds", "1", "--fine-samples", "2",
            "--fine-change-mm", "0.5"]  # fmt: skip
    r = _run([*args, "--quiet"], tmp_path)
    assert r.returncode == 0, r.stderr
    assert "| best lifecycle design |" in r.stdout
    cfg = json.loads((out / "config.json").read_text())
    assert (cfg["budget"], cfg["mgt"], cfg["damage_samples"], cfg["scenarios"], cfg["method"]) == (
        1, 1.0, 2, "reference", "random")  # fmt: skip
    with (out / "comparison.csv").open() as fh:
        rows = {row["design"]: row for row in csv.DictReader(fh)}
    assert list(rows) == ["nominal", "best first-passage design", "best lifecycle design"]
    passage, lifecycle = (json.loads((out / k / "best.json").read_text()) for k in ("passage", "lifecycle"))
    assert lifecycle["objective"] == "lifecycle" and passage["complete"] and lifecycle["complete"]
    # each best design scores under its own objective what its run found (the same pure functions)
    assert float(rows["best lifecycle design"]["lifecycle_cost"]) == lifecycle["best_objective"]
    assert float(rows["best first-passage design"]["passage_objective"]) == passage["best_objective"]
    assert float(rows["nominal"]["lifecycle_cost"]) == lifecycle["nominal_objective"]
    for row in rows.values():
        assert float(row["wing_height_loss_mm"]) > 0 and float(row["impact_ratio_mean"]) > 1.0
        total = float(row["traffic_cost"]) + float(row["restoration_cost"])
        assert float(row["lifecycle_cost"]) >= total * (1 - 1e-12)  # + penalties
    md = (out / "comparison.md").read_text()
    assert md.count("\n") == 5 and "nose loss after 1 MGT [mm]" in md
    assert (out / "profiles.png").stat().st_size > 10_000
    with (out / "sensitivity.csv").open() as fh:
        sens = {row["design"]: row for row in csv.DictReader(fh)}
    assert list(sens) == list(rows)
    for name, row in sens.items():
        assert float(row["lifecycle_cost"]) == float(rows[name]["lifecycle_cost"])
        assert float(row["lifecycle_cost fine"]) == float(row["lifecycle_cost"])  # the same settings, the same score
        assert float(row["lifecycle_cost seed 1"]) != float(row["lifecycle_cost"])  # other passages, another score
        costs = [float(s["lifecycle_cost seed 1"]) for s in sens.values()]
        assert int(row["rank seed 1"]) == 1 + sum(c < float(row["lifecycle_cost seed 1"]) for c in costs)
    assert "| lifecycle cost [k€/MGT], seed 1 (2 passages, 0.5 mm, seed 1) |" in (out / "sensitivity.md").read_text()
    distinct = {json.dumps(d, sort_keys=True) for d in (passage["best_design"], lifecycle["best_design"])} | {"nominal"}
    # each distinct design once under passage, lifecycle and seed 1 (fine: the lifecycle's settings, the same file)
    assert len(list((out / "scores").glob("*.json"))) == 3 * len(distinct)
    again = _run(args, tmp_path)  # everything kept: the optimiser runs and every score
    assert again.returncode == 0 and "scoring 0 design evaluation(s) (12 of 12 scores kept" in again.stderr
    assert again.stdout == r.stdout
    bad = _run([SCRIPT, "--out", str(tmp_path / "bad"), "--mgt", "0"], tmp_path)
    assert bad.returncode == 2 and "mgt must lie in (0, 2000] MGT" in bad.stderr and not (tmp_path / "bad").exists()
    bad = _run([SCRIPT, "--out", str(tmp_path / "bad"), "--check-seeds", "0"], tmp_path)
    assert bad.returncode == 2 and "check_seeds must be distinct and differ from the lifecycle objective's" in bad.stderr


def _numbers(cell: str) -> list[float]:
    """The numbers of a table cell ("−" read as "-"; bold, percentages in brackets and words left out)."""
    cell = re.sub(r";[^();]*%", "", cell.replace("−", "-").replace("**", ""))  # "(a + b; −8 %)" → "(a + b)"
    cell = re.sub(r"\([^()]*%\)", "", cell)  # "1.380 (−11 %)" → "1.380"
    return [float(v) for v in re.findall(r"[-+]?\d+(?:\.\d+)?", cell)]


def _tables(text: str) -> list[dict[str, list[list[float]]]]:
    """Each markdown table of ``text`` with rows of the three designs: design → the numbers of its cells."""
    tables, rows = [], {}
    for line in [*text.splitlines(), ""]:
        if not line.strip().startswith("|"):
            if rows:
                tables.append(rows)
            rows = {}
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if cells[0] in ("nominal", "best first-passage design", "best lifecycle design"):
            rows[cells[0]] = [_numbers(c) for c in cells[1:9]]
    return tables


def test_the_readme_lifecycle_table_is_the_committed_comparison():
    """The README's lifecycle tables give the numbers of docs/figures/lifecycle/comparison.md and
    sensitivity.md (re-run whenever the objective changes: a stale table states findings the data no longer
    shows)."""
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    section = readme[readme.index("### Lifecycle design objective"):readme.index("## Speed")]
    shown = _tables(section)
    assert len(shown) == 2
    for table, name in zip(shown, ("comparison.md", "sensitivity.md")):
        (committed,) = _tables((REPO / "docs" / "figures" / "lifecycle" / name).read_text(encoding="utf-8"))
        assert list(table) == list(committed) == ["nominal", "best first-passage design", "best lifecycle design"]
        for design in committed:
            assert table[design] == committed[design], (name, design)

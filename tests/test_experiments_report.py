"""python -m gsh_lab.experiments.report: the Karlsruhe table of docs/compare-and-fit.md is
what the report computes now (a golden check of the published rows for set I and the
critical-state set; the shipped curve fits are left out: they take half a minute)."""

import json
import re
from pathlib import Path

import pytest

from gsh_lab.experiments import report

DOC = Path(__file__).resolve().parents[1] / "docs" / "compare-and-fit.md"


def _doc_row(label: str) -> list[str]:
    for line in DOC.read_text().splitlines():
        if line.startswith(f"| {label} |"):
            return [c.strip() for c in line.strip("|").split("|")]
    raise AssertionError(f"no row '{label}' in {DOC.name}")


def test_report_reproduces_the_documented_table(tmp_path, capsys):
    js = tmp_path / "report.json"
    assert report.main(["--sets", "I", report.CS_SET, "--per-test", "--json", str(js)]) == 0
    printed = capsys.readouterr().out
    out = json.loads(js.read_text())
    assert set(out) == {"I", report.CS_SET}
    for label in ("I", report.CS_SET):
        s = out[label]["summary"]
        row = _doc_row(label)
        assert s["tests"] == 15 and len(out[label]["tests"]) == 15
        assert s["rmse_q"] / 1e3 == pytest.approx(float(row[1]), abs=0.051)
        assert 100 * s["rmse_eps_v"] == pytest.approx(float(row[2]), abs=0.0051)
        mean, low = re.match(r"([\d.]+) \(([\d.]+)\)", row[3]).groups()
        assert s["mean_coverage"] == pytest.approx(float(mean), abs=0.0051)
        assert s["min_coverage"] == pytest.approx(float(low), abs=0.0051)
        assert f"{s['stopped_early']} of 15" == row[4]
        # the printed table is the same numbers
        assert f"| {label} | {s['rmse_q'] / 1e3:.1f} |" in printed
    # stopping early never makes a set look better than the part it reached
    for label in out:
        s = out[label]["summary"]
        assert s["rmse_q"] >= s["rmse_q_reached"]
    assert "RMSE q [kPa] / RMSE eps_v [%] / coverage, per test" in printed
    assert printed.count("| TMD") == 15

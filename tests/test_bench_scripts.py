"""The sweep benchmarks still run (a few runs, one round or pair; no timing is checked:
performance figures live in the benchmarks' own output, docs/bench/)."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _script(name: str, *args: str, cwd: Path) -> str:
    res = subprocess.run([sys.executable, str(ROOT / "benchmarks" / name), *args],
                         capture_output=True, text=True, timeout=300, cwd=cwd)
    assert res.returncode == 0, res.stdout + res.stderr
    return res.stdout


def test_bench_sweep_prints_its_ratios(tmp_path):
    out = _script("bench_sweep.py", "--runs", "24", "--repeat", "1", "--small", "4", "-j", "2",
                  cwd=tmp_path)
    assert "24 runs, 2 workers" in out
    for line in ("fast path: 24 runs serial", "general path: 4 runs serial", "per run [ms]: build",
                 "[round 1]", "ratio to bare", "over the 1 rounds"):
        assert line in out, line
    assert "24 in the file" in out


def test_bench_sweep_ab_pairs_two_versions(tmp_path):
    sweep = tmp_path / "small.yaml"
    text = (ROOT / "sweeps" / "lhs_drained_triaxial.yaml").read_text()
    assert "runs: 1000" in text
    sweep.write_text(text.replace("runs: 1000", "runs: 12"))  # (a shipped protocol by name)
    out = _script("bench_sweep_ab.py", "--sweep", str(sweep), "--pairs", "1",
                  "--a-set", "MAX_CHUNK=25", cwd=tmp_path)
    assert "1 pairs" in out and "B / A: median" in out and "MAX_CHUNK=25" in out


def test_bench_lapack_lu_compares_bit_for_bit(tmp_path):
    out = _script("bench_lapack_lu.py", "--rounds", "1", "--scenes", "approach_3b6",
                  cwd=tmp_path)
    rows = [line for line in out.splitlines() if line.startswith("approach_3b6")]
    assert len(rows) == 4  # Radau and BDF at two tolerances
    assert all(line.endswith("yes") for line in rows), out
    assert "all together: lapack/stock" in out

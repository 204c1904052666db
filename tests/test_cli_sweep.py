"""gsh-lab sweep: exit codes, one-line errors, refusal to overwrite, progress, kill -9 and
--resume, Ctrl-C, the Dask scheduler option."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import pytest
from click.testing import CliRunner

from gsh_lab.cli import cli
from gsh_lab.sweep import read_summary, run_sweep
from gsh_lab.sweep.execute import journal_dir
from gsh_lab.sweep.spec import load_sweep
from test_sweep import _runs_equal

GRID = """\
protocol: drained_triaxial
samples: [dense]
set:
  solver.rtol: 1e-3
  stages[0].output.points: 11
  stages[0].until[0].rises_to: {eps}
design: grid
vary:
  samples.dense.density.void_ratio: {e}
  samples.dense.stress.isotropic: {{from: 300 kPa, to: 900 kPa, num: {n}, scale: log}}
"""


def _sweep(tmp_path, e="[0.75, 0.85]", n=2, eps="5 %", name="g.yaml") -> Path:
    p = tmp_path / name
    p.write_text(GRID.format(e=e, n=n, eps=eps))
    return p


def _cli(*args):
    return CliRunner().invoke(cli, ["sweep", *map(str, args)], catch_exceptions=False)


def test_sweep_is_listed_and_help_works():
    res = CliRunner().invoke(cli, ["--help"])
    assert res.exit_code == 0 and "sweep" in res.output
    res = _cli("--help")
    assert res.exit_code == 0 and "--resume" in res.output and "--dask-local" in res.output


def test_sweep_writes_the_file_with_progress(tmp_path):
    out = tmp_path / "o.h5"
    res = _cli(_sweep(tmp_path), "-o", out, "-j", "2")
    assert res.exit_code == 0, res.output
    assert "sweep: 4/4 done (0 not ok), 0 remaining" in res.output
    assert f"wrote {out}: 4 runs (4 ok)" in res.output
    assert list(read_summary(out)["status"]) == ["ok"] * 4
    with h5py.File(out) as f:
        assert f.attrs["command"].split()[0] == "gsh-lab"  # as `gsh-lab run`: from sys.argv


def test_quiet_and_exit_code_1_when_a_run_fails(tmp_path):
    out = tmp_path / "o.h5"
    res = _cli(_sweep(tmp_path, e="[1.2, 0.8]", n=1), "-o", out, "-q", "-j", "1")
    assert res.exit_code == 1
    assert "sweep:" not in res.output  # no progress line
    lines = res.output.strip().splitlines()
    assert lines[0] == f"{out}: 1 invalid, 1 ok"
    assert lines[1] == "1 of 2 runs not ok:"  # and why (issue 16)
    assert lines[2].split()[:2] == ["1", "invalid:"] and "elastic window" in lines[2]
    assert lines[3] == f"(gsh-lab summary {out} prints the table)"
    assert list(read_summary(out)["status"]) == ["invalid", "ok"]


def test_bad_input_is_one_line_exit_2_nothing_written(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(GRID.format(e="[0.8]", n=2, eps="5 %").replace("isotropic: {from: 300 kPa",
                                                                  "isotropic: {from: 300 kPA"))
    out = tmp_path / "o.h5"
    res = _cli(bad, "-o", out)
    assert res.exit_code == 2
    assert res.output == ("error: bad.yaml: vary.samples.dense.stress.isotropic.from: unknown "
                          "unit 'kPA' (did you mean 'kPa'?)\n")
    assert not out.exists() and not journal_dir(out).exists()
    res = _cli(tmp_path / "missing.yaml", "-o", out)
    assert res.exit_code == 2 and "missing.yaml: file not found" in res.output
    res = _cli(_sweep(tmp_path), "-o", out, "-j", "0")
    assert res.exit_code == 2 and "-j/--jobs must be at least 1" in res.output
    res = _cli(_sweep(tmp_path), "-o", out, "-j", "2", "--dask-local", "2")
    assert res.exit_code == 2 and "only one of" in res.output


def test_refuses_to_overwrite_without_flag(tmp_path):
    out = tmp_path / "o.h5"
    out.write_text("precious")
    res = _cli(_sweep(tmp_path), "-o", out, "-q")
    assert res.exit_code == 2 and "output exists; pass --overwrite" in res.output
    assert out.read_text() == "precious"
    res = _cli(_sweep(tmp_path), "-o", out, "-q", "--overwrite", "-j", "1")
    assert res.exit_code == 0 and h5py.is_hdf5(out)


def _default_sigint():
    # a background job of a non-interactive shell (as CI may run us) inherits SIGINT ignored,
    # and Python then never turns Ctrl-C into KeyboardInterrupt: restore the default
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _start(sweep: Path, out: Path, *extra) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "gsh_lab", "sweep", str(sweep), "-o", str(out), *extra],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
        preexec_fn=_default_sigint)


def _journalled(jdir: Path) -> int:
    """Runs in the journal (entries '<first_run_id>+<n>.chunk')."""
    return sum(int(p.stem.split("+")[1]) for p in jdir.glob("[0-9]*.chunk")) if jdir.exists() \
        else 0


def _wait_for_entries(proc, jdir: Path, n: int, timeout=120.0) -> int:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        found = _journalled(jdir)
        if found >= n:
            return found
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.002)
    raise AssertionError("no journal entries appeared")


@pytest.fixture(scope="module")
def reference_16(tmp_path_factory):
    d = tmp_path_factory.mktemp("ref16")
    sweep = _sweep(d, e="[0.76, 0.80, 0.84, 0.88]", n=4, eps="3 %")
    out = d / "ref.h5"
    run_sweep(load_sweep(sweep), out, workers=1)
    return sweep, out


def test_kill_9_then_resume_equals_uninterrupted(reference_16, tmp_path):
    sweep, ref = reference_16
    out = tmp_path / "k.h5"
    proc = _start(sweep, out, "-j", "2", "-q", "--chunk", "1")
    jdir = journal_dir(out)
    _wait_for_entries(proc, jdir, 3)
    os.killpg(proc.pid, signal.SIGKILL)  # the parent and its workers, as a crash would
    proc.communicate()
    assert proc.returncode == -signal.SIGKILL
    kept = list(range(_journalled(jdir)))
    assert 3 <= len(kept) < 16, "the sweep finished before the kill: make it longer"
    assert not out.exists()
    # without --resume it refuses to discard the journal
    res = _cli(sweep, "-o", out, "-q")
    assert res.exit_code == 2 and "pass --resume" in res.output
    res = _cli(sweep, "-o", out, "--resume", "-j", "2")
    assert res.exit_code == 0, res.output
    # the journalled runs are taken as they are; only the others run
    assert f"16 runs (16 ok, {len(kept)} from the journal)" in res.output
    assert f"sweep: {len(kept) + 1}/16 done" in res.output
    _runs_equal(ref, out)
    assert not jdir.exists()
    for f in tmp_path.iterdir():
        assert not f.name.endswith(".tmp"), f  # no temporary file left behind


@pytest.fixture(scope="module")
def reference_128(tmp_path_factory):
    """Long enough (one worker, ~10 ms a run) that Ctrl-C always lands mid-sweep."""
    d = tmp_path_factory.mktemp("ref128")
    sweep = _sweep(d, e="[0.76, 0.78, 0.80, 0.82, 0.84, 0.86, 0.88, 0.90]", n=16, eps="3 %")
    out = d / "ref.h5"
    run_sweep(load_sweep(sweep), out, workers=1)
    return sweep, out


def test_ctrl_c_keeps_the_journal(reference_128, tmp_path):
    sweep, ref = reference_128
    out = tmp_path / "c.h5"
    proc = _start(sweep, out, "-j", "1", "--chunk", "1")
    jdir = journal_dir(out)
    _wait_for_entries(proc, jdir, 2)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode != 0, "the sweep finished before Ctrl-C arrived: make it longer"
    assert proc.returncode == 130, err
    assert "run the same command with --resume" in err
    assert not out.exists() and _journalled(jdir) >= 2
    res = _cli(sweep, "-o", out, "--resume", "-q", "-j", "1")
    assert res.exit_code == 0, res.output
    _runs_equal(ref, out)


def test_dask_scheduler_option(tmp_path):
    distributed = pytest.importorskip("distributed")
    out = tmp_path / "d.h5"
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        res = _cli(_sweep(tmp_path), "-o", out, "-q", "--scheduler", cluster.scheduler_address)
    assert res.exit_code == 0, res.output
    assert list(read_summary(out)["status"]) == ["ok"] * 4


def test_kill_9_then_resume_packed_equals_uninterrupted(tmp_path):
    from test_sweep import same_runs

    sweep = _sweep(tmp_path, e="[0.74, 0.76, 0.78, 0.80, 0.82, 0.84, 0.86, 0.88]", n=16,
                   eps="25 %")
    ref = tmp_path / "ref.h5"
    run_sweep(load_sweep(sweep), ref, workers=1)
    out = tmp_path / "k.h5"
    proc = _start(sweep, out, "-j", "2", "-q", "--chunk", "1")
    jdir = journal_dir(out)
    t0 = time.monotonic()
    while _journalled(jdir) < 3:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - t0 < 120, "no journal entries appeared"
        time.sleep(0.002)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.communicate()
    assert proc.returncode == -signal.SIGKILL
    kept = _journalled(jdir)
    assert 3 <= kept < 128, "the sweep finished before the kill: make it longer"
    assert not out.exists()
    res = _cli(sweep, "-o", out, "--resume", "-j", "2")
    assert res.exit_code in (0, 1), res.output
    assert "128 runs (" in res.output and f"{kept} from the journal" in res.output
    # 'command' says which invocation ran the run (the resume's differs)
    assert same_runs(ref, out, skip=("command",)) == 128
    assert not jdir.exists()


def test_chunk_option(tmp_path):
    out = tmp_path / "o.h5"
    res = _cli(_sweep(tmp_path), "-o", out, "--chunk", "0")
    assert res.exit_code == 2 and "--chunk must be at least 1" in res.output
    res = _cli(_sweep(tmp_path), "-o", out, "-q", "-j", "2", "--chunk", "3")
    assert res.exit_code == 0, res.output
    with h5py.File(out) as f:
        assert f.attrs["layout"] == "packed"
        assert f["packed/runs/dense/stages/00_shear/q"].shape[0] == 4
    assert list(read_summary(out)["status"]) == ["ok"] * 4

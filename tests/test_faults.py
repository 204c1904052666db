"""Faults (issue 15): nothing lost, nothing leaked, nothing executed.

* writes that fail cleanly: a full disk (a file-size limit, RLIMIT_FSIZE, and a small
  tmpfs where one can be mounted), a read-only folder -- for every command that writes;
* a sweep that dies with its parent (kill -9 of the real parent: no worker survives),
  trusts nothing in its journal (a planted pickle that would create a marker file), is
  locked against a second sweep, and cleans up a journal left beside a finished file;
* every bad input exit 2, one line of at most 300 characters; breakdown reasons in the
  project's words; Ctrl-C exit 130.
"""

import os
import pickle
import re
import resource
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from gsh_lab.cli import cli
from gsh_lab.errors import MAX_LINE
from gsh_lab.sweep import run_sweep
from gsh_lab.sweep.execute import journal_dir
from gsh_lab.sweep.spec import load_sweep
from test_sweep import same_runs

ROOT = Path(__file__).resolve().parent.parent
GSH = [sys.executable, "-m", "gsh_lab"]

#: a cheap protocol: one sample, 1 % axial strain, 11 output points
TINY = """\
name: tiny
material: {parameter_set: I}
solver: {rtol: 1e-4}
samples:
  a: {density: {void_ratio: 0.8}, stress: {isotropic: 500 kPa}}
stages:
  - name: shear
    control: {axial: {strain_rate: 1e-4 /s}, radial: {stress: hold}}
    until: [{variable: eps_a, rises_to: 1 %}]
    output: {points: 11}
"""

#: a grid sweep of the shipped drained triaxial: ``{n}`` x 2 runs to ``{eps}``
GRID = """\
protocol: drained_triaxial
samples: [dense]
set:
  solver.rtol: 1e-3
  stages[0].output.points: 11
  stages[0].until[0].rises_to: {eps}
design: grid
vary:
  samples.dense.density.void_ratio: {{from: 0.74, to: 0.88, num: {n}}}
  samples.dense.stress.isotropic: {{from: 300 kPa, to: 900 kPa, num: 2, scale: log}}
"""


def _sweep_file(folder: Path, n: int = 2, eps: str = "3 %") -> Path:
    p = folder / "g.yaml"
    p.write_text(GRID.format(n=n, eps=eps))
    return p


def _cli(*args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


def _one_line(text: str) -> str:
    lines = [ln for ln in text.splitlines() if ln.strip()]
    assert len(lines) == 1, text
    assert len(lines[0]) <= MAX_LINE, lines[0]
    assert "Traceback" not in text
    return lines[0]


def _limited(limit: int, *args, cwd: Path) -> subprocess.CompletedProcess:
    """A gsh-lab command under a file-size limit of ``limit`` bytes (RLIMIT_FSIZE; a
    write beyond it fails with EFBIG, as on a full disk; SIGXFSZ ignored)."""
    def preexec():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return subprocess.run([*GSH, *map(str, args)], cwd=cwd, capture_output=True, text=True,
                          preexec_fn=preexec, timeout=300)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A result file of TINY and the inputs of every writing command."""
    from gsh_lab.lab import run_scene
    from gsh_lab.protocol.parse import load_protocol
    from gsh_lab.result.hdf5 import write_result
    from gsh_lab.scene.build import build_scene

    d = tmp_path_factory.mktemp("inputs")
    (d / "tiny.yaml").write_text(TINY)
    write_result(d / "tiny.h5", run_scene(build_scene(load_protocol(d / "tiny.yaml"))))
    _sweep_file(d)
    return d


WRITERS = {
    "run": lambda d, out: ["run", d / "tiny.yaml", "-o", out / "r.h5", "-q"],
    "sweep": lambda d, out: ["sweep", d / "g.yaml", "-o", out / "s.h5", "-q", "-j", "1"],
    "export": lambda d, out: ["export", d / "tiny.h5", "--csv", out / "r.csv"],
    "plot": lambda d, out: ["plot", d / "tiny.h5", "-o", out / "r.png"],
    "figures": lambda d, out: ["figures", "-o", out / "figs", "--only", "fig2_load_unload", "-q"],
    "envelope": lambda d, out: ["envelope", d / "tiny.yaml", "-o", out / "e.h5"],
    "fit": lambda d, out: ["fit", ROOT / "fits" / "karlsruhe_set_I.yaml", "-o", out / "f.yaml",
                           "-q"],
}


@pytest.mark.parametrize("command", list(WRITERS))
def test_a_full_disk_is_exit_1_one_line_before_any_computation(files, tmp_path, command):
    """The disk already full (no byte may be written): every command that writes says so
    in one line, exit 1, before it computes anything, and leaves no file."""
    res = _limited(0, *WRITERS[command](files, tmp_path), cwd=tmp_path)
    assert res.returncode == 1, res.stdout + res.stderr
    line = _one_line(res.stderr)
    assert line.startswith("error: ") and "file too large" in line, line
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("command, limit", [("run", 20_000), ("export", 6_000), ("plot", 20_000)])
def test_a_disk_full_while_writing_is_exit_1_and_leaves_nothing(files, tmp_path, command,
                                                                limit):
    """Room for the first block but not the file: HDF5 would crash the process (exit 139,
    a stray .tmp); the file is built in memory instead, and the failed write of its bytes
    is one line, exit 1, no temporary file, no partial output."""
    res = _limited(limit, *WRITERS[command](files, tmp_path), cwd=tmp_path)
    assert res.returncode == 1, res.stdout + res.stderr
    line = _one_line(res.stderr)
    assert "cannot write: file too large" in line and "nothing was written" in line, line
    assert list(tmp_path.iterdir()) == []


def test_a_sweep_that_cannot_write_its_file_keeps_the_journal(files, tmp_path):
    """The runs' journal entries fit, the sweep file does not: exit 1, one line naming the
    journal, no file; the resume (room again) takes every run from the journal."""
    sweep = _sweep_file(tmp_path)
    out = tmp_path / "s.h5"
    res = _limited(40_000, "sweep", sweep, "-o", out, "-j", "1", "--chunk", "1", "-q",
                   cwd=tmp_path)
    assert res.returncode == 1, res.stdout + res.stderr
    line = _one_line(res.stderr)
    assert "s.h5: cannot write: file too large" in line and "--resume" in line, line
    assert not out.exists() and not any(p.name.startswith(".") for p in tmp_path.iterdir())
    res = _cli("sweep", sweep, "-o", out, "--resume", "-j", "1")
    assert res.exit_code == 0, res.output
    assert "4 runs (4 ok, 4 from the journal)" in res.output


def _tmpfs(size: str, options: str = "") -> list[str]:
    """A shell prefix running its command in a private mount namespace with a tmpfs of
    ``size`` on ./mnt (as root, or as a user where user namespaces are allowed)."""
    base = ["unshare", "--mount", "--propagation", "private"]
    if os.geteuid() != 0:
        base = ["unshare", "--user", "--map-root-user", "--mount"]
    probe = subprocess.run([*base, "sh", "-c", "mkdir -p /tmp && mount -t tmpfs -o size=8k "
                            "tmpfs \"$0\" && umount \"$0\"", "/tmp"], capture_output=True)
    if shutil.which("unshare") is None or probe.returncode != 0:
        pytest.skip("no tmpfs can be mounted here (no unshare, or no mount namespace for "
                    f"this user: {probe.stderr.decode(errors='replace').strip()[:80]}); the "
                    "file-size limit tests cover the full disk")
    return [*base, "sh", "-c", f"mount -t tmpfs -o size={size}{options} tmpfs mnt && "
            "\"$@\"; rc=$?; echo \"listing: $(ls -A mnt)\"; exit $rc", "sh"]


def test_a_small_tmpfs_fills_up_cleanly(files, tmp_path):
    """A real ENOSPC: a 200 kB tmpfs (room for the probe, not for the file)."""
    (tmp_path / "mnt").mkdir()
    res = subprocess.run([*_tmpfs("200k"), *GSH, "run", "drained_triaxial", "-o", "mnt/r.h5",
                          "-q"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert res.returncode == 1, res.stdout + res.stderr
    line = _one_line(res.stderr)
    assert "no space left on the device" in line, line
    assert "listing: \n" in res.stdout or res.stdout.strip().endswith("listing:")


def test_a_read_only_folder_is_refused_before_any_computation(files, tmp_path):
    """Exit 2, one line, at once: not after the whole computation."""
    if os.geteuid() == 0:  # root writes anywhere: a read-only mount
        (tmp_path / "mnt").mkdir()
        res = subprocess.run([*_tmpfs("64k", ",ro"), *GSH, "run", files / "tiny.yaml",
                              "-o", "mnt/r.h5"], cwd=tmp_path, capture_output=True, text=True,
                             timeout=300)
        why = "read-only file system"
    else:
        (tmp_path / "mnt").mkdir(mode=0o555)
        res = subprocess.run([*GSH, "run", files / "tiny.yaml", "-o", "mnt/r.h5"],
                             cwd=tmp_path, capture_output=True, text=True, timeout=300)
        why = "permission denied"
    assert res.returncode == 2, res.stdout + res.stderr
    line = _one_line(res.stderr)
    assert f"cannot write in folder mnt: {why}" in line and "tiny:" not in res.stdout, line


# --- a sweep that dies with its parent and trusts nothing it reads ----------------------------

def _start(*args, cwd: Path) -> subprocess.Popen:
    return subprocess.Popen([*GSH, *map(str, args)], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)


def _journalled(jdir: Path) -> int:
    return sum(int(p.stem.split("+")[1]) for p in jdir.glob("[0-9]*.chunk")) if jdir.exists() \
        else 0


def _descendants(pid: int) -> set[int]:
    found, todo = set(), [pid]
    while todo:
        p = todo.pop()
        try:
            kids = {int(c) for t in os.listdir(f"/proc/{p}/task")
                    for c in open(f"/proc/{p}/task/{t}/children").read().split()}
        except OSError:
            continue
        todo += sorted(kids - found)
        found |= kids
    return found


def _alive(pid: int) -> bool:
    try:
        return open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _wait_dead(pids, seconds: float) -> list[int]:
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds and any(map(_alive, pids)):
        time.sleep(0.1)
    return [p for p in pids if _alive(p)]


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="reads /proc (Linux)")
@pytest.mark.parametrize("executor", [["-j", "2", "--chunk", "1"], ["--dask-local", "2"]],
                         ids=["local", "dask-local"])
def test_kill_9_of_the_parent_leaves_no_worker_and_a_second_sweep_is_refused(tmp_path,
                                                                             executor):
    """While the sweep runs, a second one on the same output is refused naming the first's
    pid (exit 2); kill -9 of the parent alone (not its process group): every worker exits
    within seconds and lets go of the caller's stdout/stderr; the resume finishes."""
    if "--dask-local" in executor:
        pytest.importorskip("distributed")
    sweep = _sweep_file(tmp_path, n=16, eps="25 %")
    out = tmp_path / "k.h5"
    proc = _start("sweep", sweep, "-o", out, "-q", *executor, cwd=tmp_path)
    t0 = time.monotonic()
    while _journalled(journal_dir(out)) < 1:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - t0 < 120, "no journal entry appeared"
        time.sleep(0.01)
    res = _cli("sweep", sweep, "-o", out, "--resume", "-q")
    assert res.exit_code == 2 and f"in use by another gsh-lab sweep (pid {proc.pid})" in \
        _one_line(res.output), res.output
    workers = _descendants(proc.pid)
    assert workers, "no worker processes found"
    os.kill(proc.pid, signal.SIGKILL)
    assert _wait_dead(workers, 15.0) == [], "workers survived their parent"
    proc.communicate(timeout=15)  # every writer of the pipes is gone
    assert not out.exists()
    res = _cli("sweep", sweep, "-o", out, "--resume", "-q", "-j", "2")
    assert res.exit_code in (0, 1) and "Traceback" not in res.output, res.output  # (a breakdown)
    with h5py.File(out) as f:
        assert f.attrs["n_runs"] == 32 and f.attrs["n_error"] == 0
    assert not journal_dir(out).exists()


class _Planted:
    """Unpickled, it creates the file ``path`` (what an attacker's code would do)."""

    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        return (open, (self.path, "w"))


def test_a_planted_journal_file_is_never_executed(tmp_path):
    """Files planted in OUT.journal/ -- pickles that would create a marker file, under the
    old entry name and the new one, with and without this sweep's magic line and token --
    are never unpickled: ignored with a warning, or (this sweep's token, not an entry)
    run again; the resumed file equals an uninterrupted sweep's."""
    sweep = _sweep_file(tmp_path)
    spec = load_sweep(sweep)
    ref = tmp_path / "ref.h5"
    run_sweep(spec, ref, workers=1)
    out = tmp_path / "p.h5"
    with pytest.raises(Exception, match="stop_after"):
        run_sweep(spec, out, workers=1, chunk_size=1, stop_after=1)
    jdir = journal_dir(out)
    marker = tmp_path / "EXECUTED"
    payload = pickle.dumps(_Planted(marker))
    token = __import__("json").loads((jdir / "manifest.json").read_text())["token"]
    from gsh_lab.sweep.execute import ENTRY_MAGIC

    (jdir / "0001+1.pkl").write_bytes(payload)  # the old journal's entry name
    (jdir / "0002+1.chunk").write_bytes(payload)  # foreign: no magic line
    (jdir / "0003+1.chunk").write_bytes(ENTRY_MAGIC + b"0" * 16 + b"\n" + payload)  # token
    (jdir / "0009+1.chunk").write_bytes(ENTRY_MAGIC + token.encode() + b"\n" + payload)
    res = _cli("sweep", sweep, "-o", out, "--resume", "-j", "1")
    assert res.exit_code == 0, res.output
    assert not marker.exists(), "a planted pickle was executed"
    warned = [ln for ln in res.output.splitlines() if ln.startswith("warning:")]
    assert len(warned) == 3 and all("ignored" in w for w in warned), res.output
    assert "4 runs (4 ok, 1 from the journal)" in res.output
    assert same_runs(ref, out, skip=("command",)) == 4


def test_a_journal_left_beside_a_finished_file_is_removed(tmp_path, monkeypatch):
    """Killed between the file's rename and the journal's removal: the journal is removed
    (with a note) by the next --resume (exit 0) or refused run (exit 2), the file kept."""
    import gsh_lab.sweep.execute as ex

    sweep = _sweep_file(tmp_path)
    out = tmp_path / "f.h5"
    monkeypatch.setattr(ex.Journal, "remove", lambda self: None)  # the kill, as it were
    run_sweep(load_sweep(sweep), out, workers=1)
    monkeypatch.undo()
    assert journal_dir(out).exists()
    before = out.read_bytes()
    res = _cli("sweep", sweep, "-o", out, "--resume")
    assert res.exit_code == 0, res.output
    assert "removed the journal f.h5.journal left by the finished sweep" in res.output
    assert not journal_dir(out).exists() and out.read_bytes() == before
    monkeypatch.setattr(ex.Journal, "remove", lambda self: None)
    run_sweep(load_sweep(sweep), out, workers=1, overwrite=True)
    monkeypatch.undo()
    res = _cli("sweep", sweep, "-o", out)
    assert res.exit_code == 2
    assert "output exists; pass --overwrite" in _one_line(res.output)
    assert "removed the journal" in res.output and not journal_dir(out).exists()


# --- every bad input: exit 2, one line ----------------------------------------------------------

def _deep(levels: int) -> str:
    node = "x"
    for _ in range(levels):
        node = "{a: " + node + "}"
    return node


def _protocol(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "p.yaml"
    p.write_text(text)
    return p


@pytest.mark.parametrize("args, says", [
    (["--set", "B_exponent=1e10"], "B_exponent must be <= 5"),
    (["--set", "B_over_A=1e300"], "B_over_A must be <= 3280 (physical: the angle of stability"),
    (["--set", "B0=" + "1" * 100_000 + " GPa"], "B0"),
    (["--set", "a_eta=" + "9" * 400], "is not a finite number"),
])
def test_bad_overrides(tmp_path, args, says):
    res = _cli("run", "drained_triaxial", "-o", tmp_path / "o.h5", *args)
    assert res.exit_code == 2 and says in _one_line(res.output), res.output
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("edit, says", [
    (lambda t: t.replace("stages:", f"model: {{options: {_deep(100)}}}\nstages:"),
     "model.options.a.a"),
    (lambda t: t.replace("samples:", f"notes: {_deep(950)}\nsamples:"), "nested more than 64"),
    (lambda t: t.replace("rtol: 1e-4", "rtol: 1e-4, max_steps: 100000000000000000000"),
     "max_steps must be an integer in [1, 1e+09]"),
    (lambda t: t.replace("output: {points: 11}", "output: {every: 1e-9 s}\n    duration: 1 s"),
     "every 1e-09 s over the stage's 1 s gives 1e+09 output points"),
    (lambda t: t.replace("    until:", "    duration: 1e-300 s\n    until:"),
     "duration must lie in [1e-12 s, 1e+12 s]"),
    (lambda t: t.replace("500 kPa", "500 " + "k" * 100_000), "unknown unit 'kkkkkkk"),
])
def test_bad_protocols(tmp_path, edit, says):
    p = _protocol(tmp_path, edit(TINY.replace("solver: {rtol: 1e-4}", "solver:\n  rtol: 1e-4")
                                 if "max_steps" not in says else TINY))
    for command in (["validate", p], ["run", p, "-o", tmp_path / "o.h5"]):
        res = _cli(*command)
        assert res.exit_code == 2 and says in _one_line(res.output), res.output
    assert sorted(x.name for x in tmp_path.iterdir()) == ["p.yaml"]


@pytest.mark.parametrize("vary, says", [
    ("samples.dense.stress.isotropic: {from: -1.7e308, to: 1.7e308}",
     "the range is wider than any float"),
    ("samples.dense.stress.isotropic: {from: 100 kPa, to: 1 MPa, num: 100000000}\n"
     "  samples.dense.density.void_ratio: {from: 0.7, to: 0.9, num: 100000000}",
     "the sweep has 1e+16 runs, more than 10000000"),
])
def test_bad_sweeps(tmp_path, vary, says):
    design = "random\nruns: 3" if "num" not in vary else "grid"
    p = tmp_path / "s.yaml"
    p.write_text(f"protocol: drained_triaxial\nsamples: [dense]\ndesign: {design}\n"
                 f"vary:\n  {vary}\n")
    res = _cli("sweep", p, "-o", tmp_path / "o.h5")
    assert res.exit_code == 2 and says in _one_line(res.output), res.output


def test_an_unreachable_scheduler_is_exit_2(tmp_path, monkeypatch):
    pytest.importorskip("distributed")
    import socket

    import gsh_lab.cli.sweep as cli_sweep

    monkeypatch.setattr(cli_sweep, "SCHEDULER_TIMEOUT", 1)
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    res = _cli("sweep", _sweep_file(tmp_path), "-o", tmp_path / "o.h5", "--scheduler",
               f"tcp://127.0.0.1:{port}")
    assert res.exit_code == 2
    assert "no Dask scheduler answered within 1 s" in _one_line(res.output), res.output


def test_a_command_line_error_is_one_line():
    res = subprocess.run([*GSH, "sweep", "--chunk", "abc", "x.yaml", "-o", "y.h5"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    assert _one_line(res.stderr) == ("error: gsh-lab sweep: Invalid value for '--chunk': 'abc' "
                                     "is not a valid integer.")


def _broken(tmp_path: Path, files: Path, how) -> Path:
    out = tmp_path / "bad.h5"
    shutil.copy(files / "tiny.h5", out)
    with h5py.File(out, "r+") as f:
        how(f, f["runs/a/stages/00_shear"])
    return out


def _replace(st, name, data):
    del st[name]
    st.create_dataset(name, data=data)


@pytest.mark.parametrize("how, says", [
    (lambda f, st: _replace(st, "q", np.zeros((11, 2))), "q: float64 array of shape (11, 2)"),
    (lambda f, st: _replace(st, "q", np.zeros(5)), "q: float64 array of shape (5,)"),
    (lambda f, st: _replace(st, "q", np.arange(11)), "q: int64 array of shape (11,)"),
    (lambda f, st: _replace(st, "q", np.array([b"x"] * 11)), "q: |S1 array"),
    (lambda f, st: st.__delitem__("q"), "no 'q' dataset"),
    (lambda f, st: st.__delitem__("time"), "no 'time' dataset"),
    (lambda f, st: _replace(st, "q", np.full(11, np.nan)), "q: no finite value"),
    (lambda f, st: f.attrs.__setitem__("format_version", 99), "result file format version 99"),
])
def test_readers_check_what_they_read(files, tmp_path, how, says):
    bad = _broken(tmp_path, files, how)
    for command in (["plot", bad, "-o", tmp_path / "b.png"],
                    ["export", bad, "--csv", tmp_path / "b.csv"]):
        res = _cli(*command)
        assert res.exit_code == 2 and says in _one_line(res.output), res.output
    import gsh_lab
    from gsh_lab.errors import InputError

    with pytest.raises(InputError, match=re.escape(says)):  # the Python API checks alike
        gsh_lab.open_result(bad)
    assert sorted(x.name for x in tmp_path.iterdir()) == ["bad.h5"]


def test_breakdown_reasons_are_in_the_projects_words(monkeypatch):
    """An overflow or a division by zero in the model's equations stops the stage with a
    reason of the project's, never the library's text ('math range error')."""
    import gsh_lab.models.element as element
    from gsh_lab.lab import run_scene
    from gsh_lab.protocol.parse import parse_protocol_text
    from gsh_lab.scene.build import build_scene
    from gsh_lab.solver.stage import numerical_reason

    scene = build_scene(parse_protocol_text(TINY.replace("rtol: 1e-4}", "rtol: 1e-4, "
                                                         "method: LSODA, fast_path: false}"),
                                            "tiny.yaml"))
    calls = [0]
    real = element.ElementSystem.rhs

    def failing(self, t, y):
        calls[0] += 1
        if calls[0] > 5:
            raise OverflowError("math range error")
        return real(self, t, y)

    monkeypatch.setattr(element.ElementSystem, "rhs", failing)
    (stage,) = run_scene(scene).samples[0].stages
    assert stage.status == "failed" and "a value overflowed" in stage.message, stage.message
    assert "math range error" not in stage.message
    for exc in (ZeroDivisionError("float division by zero"), ValueError("math domain error"),
                np.linalg.LinAlgError("Singular matrix")):
        assert str(exc) not in numerical_reason(exc)


@pytest.mark.parametrize("after", [0.15, 1.5])
def test_ctrl_c_is_130(tmp_path, after):
    """Ctrl-C while the command starts (its imports) or computes: exit 130 (or the
    interpreter's own death by SIGINT, before the command runs), never 'Aborted!' and 1."""
    text = (ROOT / "protocols" / "load_unload_cycles.yaml").read_text()
    _protocol(tmp_path, text.replace("repeat: 3", "repeat: 200"))
    proc = subprocess.Popen([*GSH, "run", tmp_path / "p.yaml", "-o", tmp_path / "o.h5"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(after)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode in (130, -signal.SIGINT), (proc.returncode, err)
    assert "Aborted!" not in err and not (tmp_path / "o.h5").exists()


class _DropsAnInterrupt:
    """Garbage whose finaliser receives a SIGINT: Python prints the KeyboardInterrupt as
    "Exception ignored in ..." and drops it (the failure CI saw: a run that exited 0)."""

    def __del__(self):
        signal.raise_signal(signal.SIGINT)
        for _ in range(100):  # the handler runs here, inside the finaliser
            pass


def test_a_ctrl_c_the_interpreter_drops_still_stops_the_command(tmp_path, monkeypatch):
    """A dropped Ctrl-C stops the run at the next stage or step, and no file is renamed into
    place after it; the command line's handler records it (gsh_lab.interrupt)."""
    from gsh_lab import interrupt
    from gsh_lab.fileio import atomic_write
    from gsh_lab.lab import run_scene
    from gsh_lab.protocol.parse import load_protocol
    from gsh_lab.scene.build import build_scene

    monkeypatch.setattr(interrupt, "_pending", [False])
    old = signal.signal(signal.SIGINT, interrupt._on_sigint)
    try:
        hooked = []
        monkeypatch.setattr(sys, "unraisablehook", lambda u: hooked.append(u.exc_type))
        _DropsAnInterrupt()  # collected at once: the interrupt lands in its __del__
        assert hooked == [KeyboardInterrupt] and interrupt.pending()
        scene = build_scene(load_protocol(ROOT / "protocols" / "drained_triaxial.yaml"))
        with pytest.raises(KeyboardInterrupt):
            run_scene(scene)
        with pytest.raises(KeyboardInterrupt):
            atomic_write(tmp_path / "out.txt", "complete")
        assert list(tmp_path.iterdir()) == []
    finally:
        signal.signal(signal.SIGINT, old)


def test_a_dropped_ctrl_c_stops_the_stepping_loop_at_its_next_step(monkeypatch):
    """Recorded in the middle of a stage (its 50th right-hand side): the stepping loop stops
    at its next step -- a few right-hand sides later, not at the end of the stage."""
    from gsh_lab import interrupt
    from gsh_lab.lab import run_scene
    from gsh_lab.models.element import ElementSystem
    from gsh_lab.protocol.parse import load_protocol
    from gsh_lab.scene.build import build_scene

    monkeypatch.setattr(interrupt, "_pending", [False])
    calls = []
    real = ElementSystem.rhs

    def counting(self, t, y, fast=True):
        calls.append(t)
        if len(calls) == 50:
            interrupt._pending[0] = True
        return real(self, t, y, fast)

    monkeypatch.setattr(ElementSystem, "rhs", counting)
    scene = build_scene(load_protocol("creep"), method="LSODA")  # the stepping loop
    with pytest.raises(KeyboardInterrupt):
        run_scene(scene)
    assert 50 <= len(calls) < 70, len(calls)


@pytest.mark.parametrize("workers", [1, 2])
def test_a_dropped_ctrl_c_stops_a_sweep_at_its_next_answer(tmp_path, monkeypatch, workers):
    """A Ctrl-C recorded (and dropped) while a sweep runs stops the parent at the next answer
    of its workers, not after every run: KeyboardInterrupt, the finished runs journaled, no
    output file (a 2-worker sweep had run all 6 runs first)."""
    from gsh_lab import interrupt

    monkeypatch.setattr(interrupt, "_pending", [False])
    spec = load_sweep(_sweep_file(tmp_path, n=3))
    out = tmp_path / "s.h5"
    done = []

    def progress(n, total, failed):
        done.append(n)
        if n >= 1:
            interrupt._pending[0] = True  # as the handler does, its exception dropped

    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, out, workers=workers, chunk_size=1, progress=progress)
    assert not out.exists() and max(done) < spec.n_runs, done
    assert journal_dir(out).exists()


def test_a_spacing_beyond_the_point_cap_is_said_not_silent():
    """An output spacing too fine for a stage whose end is not known in advance: the stage
    gives at most 100 000 points, and records that it did (its attribute output_note)."""
    from gsh_lab.lab import run_scene
    from gsh_lab.protocol.parse import parse_protocol_text
    from gsh_lab.scene.build import build_scene

    text = TINY.replace("output: {points: 11}", "output: {every: 1e-7 s}")
    (stage,) = run_scene(build_scene(parse_protocol_text(text, "t.yaml"))).samples[0].stages
    assert len(stage.data["time"]) == 100_001
    assert stage.stats["output_note"].startswith("output every 1e-07 s asked, every 0.001 s")


def test_a_command_that_exits_after_a_dropped_ctrl_c_exits_130(monkeypatch):
    """A command ending with its own exit code (here validate's 2 on a missing file) after a
    Ctrl-C the interpreter dropped exits 130 and says 'interrupted'."""
    from gsh_lab import interrupt

    monkeypatch.setattr(interrupt, "_pending", [True])
    res = CliRunner().invoke(cli, ["validate", "does/not/exist.yaml"])
    assert res.exit_code == 130 and "interrupted" in res.stderr
    monkeypatch.setattr(interrupt, "_pending", [False])
    assert CliRunner().invoke(cli, ["validate", "does/not/exist.yaml"]).exit_code == 2

"""Sweeps (library): expansion, validation, failed runs, resume, the Dask path, the file."""

import json
import math
from pathlib import Path

import h5py
import numpy as np
import pytest

from conftest import MIXED_SWEEP, per_run_copy, write_tree
from gsh_lab.errors import InputError
from gsh_lab.lab import run_scene
from gsh_lab.protocol.parse import load_protocol, parse_protocol_text
from gsh_lab.result.hdf5 import read_result, read_result_group, write_result
from gsh_lab.scene.build import build_scene
from gsh_lab.sweep import SweepInterrupted, read_run, read_summary, run_sweep
from gsh_lab.sweep.execute import journal_dir, make_plan
from gsh_lab.sweep.run import execute
from gsh_lab.sweep.spec import load_sweep, unit_design

#: a cheap drained triaxial: set I, one sample, 5 % axial strain, loose tolerance
FAST = """\
protocol: drained_triaxial
samples: [dense]
set:
  solver.rtol: 1e-3
  stages[0].output.points: 11
  stages[0].until[0].rises_to: 5 %
"""


def write_sweep(tmp_path: Path, body: str, name: str = "s.yaml", head: str = FAST) -> Path:
    p = tmp_path / name
    p.write_text(head + body)
    return p


def grid(tmp_path, e=(0.75, 0.85), s="{from: 300 kPa, to: 900 kPa, num: 2, scale: log}"):
    return write_sweep(tmp_path, f"design: grid\nvary:\n"
                                 f"  samples.dense.density.void_ratio: {list(e)}\n"
                                 f"  samples.dense.stress.isotropic: {s}\n")


# --- expansion -------------------------------------------------------------------------

def test_grid_is_the_cartesian_product_in_order(tmp_path):
    spec = load_sweep(write_sweep(tmp_path, """design: grid
vary:
  samples.dense.density.void_ratio: [0.75, 0.8, 0.85]
  samples.dense.stress.isotropic: {from: 200 kPa, to: 800 kPa, num: 3, scale: log}
  parameters.B0: [1.5 GPa, 2 GPa]
"""))
    assert spec.n_runs == 3 * 3 * 2
    values = spec.design_values()
    assert len(values) == 18
    assert [v["samples.dense.density.void_ratio"] for v in values[::6]] == [0.75, 0.8, 0.85]
    assert [v["parameters.B0"] for v in values[:2]] == ["1.5 GPa", "2 GPa"]  # last key fastest
    stresses = sorted({float(v["samples.dense.stress.isotropic"].split()[0]) for v in values})
    # log scale: a geometric progression, the bounds exactly
    assert stresses[0] == 2e5 and stresses[-1] == 8e5
    assert stresses[1] == pytest.approx(4e5, rel=1e-12)


def test_list_design_zips(tmp_path):
    spec = load_sweep(write_sweep(tmp_path, """design: list
vary:
  samples.dense.density.void_ratio: [0.75, 0.8]
  samples.dense.stress.isotropic: [300 kPa, 600 kPa]
"""))
    assert spec.design_values() == [
        {"samples.dense.density.void_ratio": 0.75, "samples.dense.stress.isotropic": "300 kPa"},
        {"samples.dense.density.void_ratio": 0.8, "samples.dense.stress.isotropic": "600 kPa"},
    ]


LHS = """design: {design}
runs: {runs}
seed: {seed}
vary:
  samples.dense.density.void_ratio: {{from: 0.70, to: 0.95}}
  samples.dense.stress.isotropic: {{from: 100 kPa, to: 10 MPa, scale: log}}
  stages[0].control.axial.strain_rate: {{from: 1e-4 /s, to: 1e-2 /s}}
"""


def _columns(spec):
    vals = spec.design_values()
    e = np.array([v["samples.dense.density.void_ratio"] for v in vals], dtype=float)
    s = np.array([float(v["samples.dense.stress.isotropic"].removesuffix(" Pa")) for v in vals])
    r = np.array([float(v["stages[0].control.axial.strain_rate"].removesuffix(" /s"))
                  for v in vals])
    return e, s, r


def test_latin_hypercube_is_seeded_and_stratified(tmp_path):
    n = 97
    a = load_sweep(write_sweep(tmp_path, LHS.format(design="latin_hypercube", runs=n, seed=3)))
    b = load_sweep(write_sweep(tmp_path, LHS.format(design="latin_hypercube", runs=n, seed=3),
                               "b.yaml"))
    c = load_sweep(write_sweep(tmp_path, LHS.format(design="latin_hypercube", runs=n, seed=4),
                               "c.yaml"))
    assert a.design_values() == b.design_values()
    assert a.design_values() != c.design_values()
    e, s, r = _columns(a)
    # exactly one sample per stratum per dimension (linear, log and linear scales)
    strata = [
        np.floor((e - 0.70) / 0.25 * n),
        np.floor(np.log(s / 1e5) / math.log(100.0) * n),
        np.floor((r - 1e-4) / (1e-2 - 1e-4) * n),
    ]
    for k in strata:
        assert sorted(k.astype(int).tolist()) == list(range(n))
    # --seed on the command line takes precedence over the file's
    d = load_sweep(write_sweep(tmp_path, LHS.format(design="latin_hypercube", runs=n, seed=4),
                               "d.yaml"), seed=3)
    assert d.design_values() == a.design_values()


def test_random_design_is_seeded_and_within_bounds(tmp_path):
    a = load_sweep(write_sweep(tmp_path, LHS.format(design="random", runs=200, seed=1)))
    b = load_sweep(write_sweep(tmp_path, LHS.format(design="random", runs=200, seed=1), "b.yaml"))
    assert a.design_values() == b.design_values()
    e, s, r = _columns(a)
    assert e.min() >= 0.70 and e.max() <= 0.95
    assert s.min() >= 1e5 and s.max() <= 1e7
    # log scale: log(s) is uniform, so about half the samples lie below the geometric mean
    # 1 MPa (a linear scale would put about 9 % there)
    assert 0.35 < np.mean(s < 1e6) < 0.65


def test_unit_design_lhs_strata_in_unit_cube():
    u = unit_design("latin_hypercube", 64, 5, seed=11)
    assert u.shape == (64, 5) and (u >= 0).all() and (u < 1).all()
    for j in range(5):
        assert sorted(np.floor(u[:, j] * 64).astype(int).tolist()) == list(range(64))


# --- bad input ---------------------------------------------------------------------------

@pytest.mark.parametrize("body, where, says", [
    ("design: grid\nvary:\n  samples.dense.densty.void_ratio: [0.8]\n",
     "vary.samples.dense.densty.void_ratio", "did you mean 'density'"),
    ("design: grid\nvary:\n  samples.dense.stress.isotropic: {from: 1 kpa, to: 2 kPa, num: 2}\n",
     "vary.samples.dense.stress.isotropic.from", "unknown unit 'kpa'"),
    ("design: grid\nvary:\n  samples.dense.stress.isotropic: {from: 2 kPa, to: 1 kPa, num: 2}\n",
     "vary.samples.dense.stress.isotropic", "'from' must be below 'to'"),
    ("design: random\nruns: 3\nvary:\n  samples.dense.density.void_ratio: "
     "{from: -0.1, to: 0.9, scale: log}\n",
     "vary.samples.dense.density.void_ratio", "a log scale needs positive bounds"),
    ("design: grid\nvary:\n  samples.dense.density.void_ratio: [0.8, -0.5]\n",
     "vary.samples.dense.density.void_ratio", "value -0.5: void ratio must be positive"),
    ("design: grid\nvary:\n  samples.dense.stress.isotropic: [300 kPa, 300]\n",
     "vary.samples.dense.stress.isotropic", "value 300"),
    ("design: grid\nvary:\n  parameters.B00: [1 GPa]\n", "vary.parameters.B00", "B00"),
    ("design: grid\nvary:\n  parameters.B0: [1 kPa/s]\n", "vary.parameters.B0", "value"),
    ("design: latin_hypercube\nvary:\n  samples.dense.density.void_ratio: {from: 0.7, to: 0.9}\n",
     "s.yaml: design 'latin_hypercube' needs 'runs'", ""),
    ("design: list\nvary:\n  samples.dense.density.void_ratio: [0.7, 0.8]\n"
     "  samples.dense.stress.isotropic: [300 kPa]\n", "vary", "the same length"),
    ("design: grid\nvary:\n  stages[3].control.axial.strain_rate: [1e-4 /s]\n",
     "vary.stages[3].control.axial.strain_rate", "has 1 entries"),
    ("design: grid\nvary:\n  samples.loose.stress.isotropic: [1 MPa]\n",
     "vary.samples.loose.stress.isotropic", "no 'samples.loose'"),
    ("design: gird\nvary: {}\n", "design", "unknown design 'gird'"),
    ("design: grid\nvary:\n  samples.dense.density.void_ratio: [0.8]\nsed: 3\n", "sed",
     "did you mean 'seed'"),
    ("design: grid\nvary:\n  samples.dense.density.void_ratio: [0.8]\n"
     "  samples.dense.density.void_ratio: [0.9]\n", "line", "duplicate key"),
])
def test_bad_sweep_input_is_one_line_with_key_path(tmp_path, body, where, says):
    with pytest.raises(InputError) as info:
        load_sweep(write_sweep(tmp_path, body))
    msg = info.value.one_line()
    assert "\n" not in msg
    assert msg.startswith("s.yaml: ")
    assert where in msg and says in msg, msg


def test_bad_base_protocol_and_set(tmp_path):
    with pytest.raises(InputError, match=r"^s\.yaml: protocol: no such protocol file"):
        load_sweep(write_sweep(tmp_path, "design: grid\nvary: {solver.rtol: [1e-3]}\n",
                               head="protocol: no_such_protocol\n"))
    with pytest.raises(InputError, match=r"^s\.yaml: samples\[0\]: the base protocol has no "
                                         r"sample 'medium'"):
        load_sweep(write_sweep(tmp_path, "design: grid\nvary: {solver.rtol: [1e-3]}\n",
                               head="protocol: drained_triaxial\nsamples: [medium]\n"))
    with pytest.raises(InputError, match=r"^s\.yaml: set: the base protocol with set: "
                                         r"drained_triaxial\.yaml: solver\.rtol"):
        load_sweep(write_sweep(tmp_path, "design: grid\nvary: {solver.method: [LSODA]}\n",
                               head="protocol: drained_triaxial\nset: {solver.rtol: 2}\n"))


# --- running -------------------------------------------------------------------------------

def _same(x, y) -> bool:
    """Equal values, NaN equal to NaN."""
    x, y = np.asarray(x), np.asarray(y)
    if x.dtype.kind == "f" and y.dtype.kind == "f":
        return np.array_equal(x, y, equal_nan=True)
    return np.array_equal(x, y)

def _runs_equal(a: Path, b: Path) -> None:
    """Every run of the two sweep files holds the same data, timings and the command
    aside (:func:`same_runs`)."""
    assert same_runs(a, b, skip=("command",)) > 0


#: timings: the only values that differ between two executions of the same run
TIMINGS = {"created", "wall_time"}


def _untimed(node, skip=()):
    """The run's node without its timings (in place): ``created``, ``wall_time`` (root
    and stages) and the summary rows' ``solve_time``; and without the attributes
    ``skip``."""
    for k in (TIMINGS | set(skip)) & node.attrs.keys():
        del node.attrs[k]
    if "summary" in node.attrs:
        rows = json.loads(node.attrs["summary"])
        for r in rows:
            r.pop("solve_time")
        node.attrs["summary"] = json.dumps(rows, sort_keys=True)
    for child in node.groups.values():
        _untimed(child, skip)
    return node


def _first_difference(a, b, path="") -> str:
    """Where two recorded runs (``Node``) first differ, and how (for a failure's message)."""
    def short(v):
        text = repr(v)
        return text if len(text) < 120 else text[:117] + "..."

    for k in sorted(set(a.attrs) | set(b.attrs)):
        x, y = a.attrs.get(k, "<absent>"), b.attrs.get(k, "<absent>")
        if not (isinstance(x, str) and isinstance(y, str) and x == y) and not _same(x, y):
            return f"{path}@{k}: {short(x)} != {short(y)}"
    for k in sorted(set(a.datasets) | set(b.datasets)):
        if a.datasets.get(k) != b.datasets.get(k):
            x, y = a.datasets.get(k), b.datasets.get(k)
            if x is None or y is None:
                return f"{path}/{k}: only in one of them"
            dx, dy = np.asarray(x.data), np.asarray(y.data)
            if dx.shape != dy.shape or dx.dtype != dy.dtype:
                return f"{path}/{k}: {dx.dtype}{dx.shape} != {dy.dtype}{dy.shape}"
            if dx.dtype.kind == "f":
                i = int(np.argmax(np.abs(dx - dy).ravel()))
                return f"{path}/{k}: at {i} {dx.ravel()[i]!r} != {dy.ravel()[i]!r}"
            return f"{path}/{k}: values or attributes differ"
    for k in sorted(set(a.groups) | set(b.groups)):
        if k not in a.groups or k not in b.groups:
            return f"{path}/{k}: only in one of them"
        if a.groups[k] != b.groups[k]:
            return _first_difference(a.groups[k], b.groups[k], f"{path}/{k}")
    return "(no difference found by the walk)"


def same_runs(a: Path, b: Path, skip=()) -> int:
    """Every run of two sweep files (of either layout) is equal through ``read_run``:
    every attribute, dataset and dataset attribute, timings (and ``skip``) aside; and the
    summary tables are equal. Returns the count."""
    with h5py.File(a) as fa, h5py.File(b) as fb:
        n = int(fa.attrs["n_runs"])
        assert int(fb.attrs["n_runs"]) == n
        for i in range(n):
            ra, rb = _untimed(read_run(fa, i), skip), _untimed(read_run(fb, i), skip)
            assert ra.attrs["run_index"] == i
            assert ra == rb, f"run {i} differs: {_first_difference(ra, rb)}"
    ta, tb = read_summary(a), read_summary(b)
    assert ta.keys() == tb.keys()
    for k in ta:
        if k != "solve_time":
            assert _same(ta[k], tb[k]), k
    return n


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted 4-run grid, in this process."""
    d = tmp_path_factory.mktemp("ref")
    sweep = grid(d)
    out = d / "ref.h5"
    report = run_sweep(load_sweep(sweep), out, workers=1)
    return sweep, out, report


def test_sweep_file_layout_and_summary(reference):
    sweep, out, report = reference
    assert report.n_runs == 4 and report.counts == {"ok": 4} and report.ok
    assert not journal_dir(out).exists()
    with h5py.File(out) as f:
        assert f.attrs["format"] == "gsh-lab sweep" and f.attrs["layout"] == "packed"
        assert f.attrs["sweep_text"] == sweep.read_text()
        assert f.attrs["seed"] == 0 and f.attrs["n_runs"] == 4
        assert json.loads(f.attrs["keys"]) == ["samples.dense.density.void_ratio",
                                               "samples.dense.stress.isotropic"]
        assert list(f["packed/_attrs/run_id"].asstr()[()]) == ["0000", "0001", "0002", "0003"]
        units = json.loads(f["summary"].attrs["units"])
        assert units["samples.dense.stress.isotropic"] == "Pa" and units["peak_q"] == "Pa"
        for i in range(4):
            run = read_run(f, i)
            values = json.loads(run.attrs["sweep_values"])
            # the values reached the sample: its initial state, recorded by the run itself
            rg = run["runs/dense"]
            e0 = values["samples.dense.density.void_ratio"]
            s0 = float(values["samples.dense.stress.isotropic"].split()[0])
            assert rg.attrs["void_ratio0"] == pytest.approx(e0, rel=1e-12)
            assert np.allclose(rg.attrs["stress0"], s0, rtol=1e-12)
            assert run["solver"].attrs["rtol"] == 1e-3
    s = read_summary(out)
    assert list(s["run_id"]) == ["0000", "0001", "0002", "0003"]
    assert list(s["status"]) == ["ok"] * 4
    assert np.allclose(s["samples.dense.density.void_ratio"], [0.75, 0.75, 0.85, 0.85])
    assert np.allclose(s["samples.dense.stress.isotropic"], [3e5, 9e5, 3e5, 9e5], rtol=1e-12)
    for i, rid in enumerate(s["run_id"]):
        st = read_run(out, rid)["runs/dense/stages/00_shear"]
        q, ea, e = st["q"].data, st["eps_a"].data, st["void_ratio"].data
        assert s["peak_q"][i] == q.max() and s["eps_a_at_peak_q"][i] == ea[q.argmax()]
        assert s["q_end"][i] == q[-1] and s["void_ratio_end"][i] == e[-1]
        assert s["eps_a_end"][i] == pytest.approx(0.05, rel=1e-9)
        assert s["solve_time"][i] > 0
    # 5 % axial strain: far from the critical state
    assert (s["critical_state_reached"] == 0).all() and np.isnan(s["q_critical"]).all()


def test_a_run_has_the_layout_of_gsh_lab_run(reference, tmp_path):
    """Run 0 equals the same protocol run standalone and written by write_result."""
    sweep, out, _ = reference
    run = read_run(out, "0000")
    text = run.attrs["protocol_text"]
    swept = run.result()
    prot = parse_protocol_text(text, "drained_triaxial.yaml",
                               load_protocol("drained_triaxial").material.base_dir)
    single = tmp_path / "single.h5"
    write_result(single, run_scene(build_scene(prot)))
    alone = read_result(single)
    with h5py.File(single) as f:
        assert sorted(f) == sorted(run.groups)
        assert set(f.attrs) <= set(run.attrs)
    assert alone.keys() == swept.keys() == {"dense"}
    (na, aa, xa), = alone["dense"]
    (nb, ab, xb), = swept["dense"]
    assert na == nb and xa.keys() == xb.keys() and aa.keys() == ab.keys()
    for k in xa:
        assert np.array_equal(xa[k], xb[k]), k


def test_failed_runs_are_recorded_and_do_not_stop_the_sweep(tmp_path):
    # e = 1.2 lies outside set I's elastic window (0.677, 1.028): invalid, with the reason
    sweep = grid(tmp_path, e=(1.2, 0.8), s="[500 kPa]")
    out = tmp_path / "f.h5"
    report = run_sweep(load_sweep(sweep), out, workers=1)
    assert report.counts == {"invalid": 1, "ok": 1} and not report.ok
    s = read_summary(out)
    assert list(s["status"]) == ["invalid", "ok"]
    assert "outside the elastic window" in s["reason"][0]
    assert "samples.dense.density.void_ratio" in s["reason"][0]
    assert np.isnan(s["peak_q"][0]) and s["peak_q"][1] > 0
    with h5py.File(out) as f:
        assert f.attrs["status"] == "breakdown" and f.attrs["n_invalid"] == 1
        assert read_run(f, 0).attrs["sweep_status"] == "invalid"
        assert "runs" not in read_run(f, 0) and "runs" in read_run(f, 1)


def test_breakdown_runs_keep_their_results(tmp_path):
    # set I at 100 kPa: no elastically stable critical state; the dense sample stops
    sweep = write_sweep(tmp_path, "design: list\nvary:\n  samples.dense.stress.isotropic: "
                                  "[100 kPa]\n", head=FAST.replace("5 %", "25 %"))
    out = tmp_path / "b.h5"
    report = run_sweep(load_sweep(sweep), out, workers=1)
    assert report.counts == {"breakdown": 1}
    s = read_summary(out)
    assert s["status"][0] == "breakdown" and "dense/shear: stopped" in s["reason"][0]
    assert s["eps_a_end"][0] < 0.25 and s["peak_q"][0] > 0


def test_refuses_to_overwrite(reference, tmp_path):
    sweep, _, _ = reference
    out = tmp_path / "o.h5"
    out.write_bytes(b"keep me")
    with pytest.raises(InputError, match="output exists; pass --overwrite"):
        run_sweep(load_sweep(sweep), out, workers=1)
    assert out.read_bytes() == b"keep me"
    run_sweep(load_sweep(sweep), out, workers=1, overwrite=True)
    assert h5py.is_hdf5(out)


def _entries(jdir: Path) -> list[str]:
    return sorted(p.name for p in jdir.glob("[0-9]*.chunk"))


def test_resume_after_interruption_equals_uninterrupted(reference, tmp_path):
    sweep, ref, _ = reference
    out = tmp_path / "r.h5"
    spec = load_sweep(sweep)
    with pytest.raises(SweepInterrupted):
        run_sweep(spec, out, workers=1, chunk_size=1, stop_after=2)
    jdir = journal_dir(out)
    assert not out.exists() and _entries(jdir) == ["0000+1.chunk", "0001+1.chunk"]
    assert [p.name for p in tmp_path.iterdir()] == ["r.h5.journal"]
    assert sorted(p.name for p in jdir.iterdir()) == ["0000+1.chunk", "0001+1.chunk",
                                                      "manifest.json", "owner"]
    # without --resume the journal is not silently discarded
    with pytest.raises(InputError, match="interrupted sweep: pass --resume"):
        run_sweep(spec, out, workers=1)
    # a broken entry (an OS crash mid-write) and a leftover temporary file: run again
    blob = (jdir / "0001+1.chunk").read_bytes()
    (jdir / "0001+1.chunk").write_bytes(blob[:len(blob) // 2])
    (jdir / ".0002+1.chunk.xyz.tmp").write_bytes(b"partial")
    report = run_sweep(spec, out, workers=1, resume=True)
    assert report.resumed == 1 and report.ran == 3  # 0000 kept; 0001, 0002, 0003 run
    assert not jdir.exists()  # removed once the file is complete
    _runs_equal(ref, out)


def test_resume_refuses_a_different_sweep(reference, tmp_path):
    sweep, _, _ = reference
    out = tmp_path / "d.h5"
    with pytest.raises(SweepInterrupted):
        run_sweep(load_sweep(sweep), out, workers=1, stop_after=1)
    other = grid(tmp_path, e=(0.75, 0.9))
    with pytest.raises(InputError, match="belongs to a different sweep"):
        run_sweep(load_sweep(other), out, workers=1, resume=True)


def test_worker_processes_give_the_same_file(reference, tmp_path):
    sweep, ref, _ = reference
    out = tmp_path / "p.h5"
    report = run_sweep(load_sweep(sweep), out, workers=2)
    assert report.counts == {"ok": 4}
    _runs_equal(ref, out)


def test_dask_local_cluster_gives_the_same_file(reference, tmp_path):
    distributed = pytest.importorskip("distributed")
    sweep, ref, _ = reference
    out = tmp_path / "dask.h5"
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        report = run_sweep(load_sweep(sweep), out, client=client)
    assert report.counts == {"ok": 4}
    _runs_equal(ref, out)


@pytest.mark.parametrize("name, n, design", [("grid_drained_triaxial", 6, "grid"),
                                             ("lhs_drained_triaxial", 1000, "latin_hypercube")])
def test_shipped_example_sweeps_load(name, n, design):
    spec = load_sweep(Path(__file__).resolve().parent.parent / "sweeps" / f"{name}.yaml")
    assert spec.n_runs == n and spec.design == design
    assert len(spec.design_values()) == n
    assert list(spec.protocol_data["samples"]) == ["dense"]


def test_an_unexpected_exception_is_recorded_as_error(tmp_path, monkeypatch):
    import gsh_lab.lab as lab

    real = lab.run_sample

    def flaky(scene, plan):
        if plan.spec.stress[0] > 6e5:
            raise RuntimeError("boom")
        return real(scene, plan)

    monkeypatch.setattr(lab, "run_sample", flaky)
    out = tmp_path / "e.h5"
    report = run_sweep(load_sweep(grid(tmp_path)), out, workers=1)
    assert report.counts == {"error": 2, "ok": 2}
    s = read_summary(out)
    assert list(s["status"]) == ["ok", "error", "ok", "error"]
    assert s["reason"][1] == "RuntimeError: boom"


# --- the packed layout and the one reader ---------------------------------------------------

@pytest.fixture(scope="module")
def mixed(tmp_path_factory):
    """One invalid, one breakdown (with fewer output points), one ok run: the sweep file
    (two workers, a task a run), its per-run copy (conftest.per_run_copy) and the runs
    recorded one by one straight into trees (``execute``, no sweep machinery)."""
    d = tmp_path_factory.mktemp("mixed")
    sweep = d / "s.yaml"
    sweep.write_text(MIXED_SWEEP)  # (conftest.py: an invalid, a breakdown and an ok run)
    packed = d / "packed.h5"
    r = run_sweep(load_sweep(sweep), packed, workers=2, chunk_size=1)
    assert r.counts == {"invalid": 1, "breakdown": 1, "ok": 1}
    plan = make_plan(load_sweep(sweep), _command(packed))
    alone = [execute(plan, i).tree for i in range(3)]
    return sweep, per_run_copy(packed, d / "per_run.h5"), packed, alone


def _command(path) -> str:
    with h5py.File(path) as f:
        return str(f.attrs["command"])


def test_packed_runs_equal_the_runs_recorded_alone(mixed):
    """Every run read back from the sweep file (and from its per-run copy) equals the run
    executed and recorded on its own, attribute for attribute and bit for bit."""
    sweep, per_run, packed, alone = mixed
    for i, tree in enumerate(alone):
        assert _untimed(read_run(packed, i)) == _untimed(tree), i
    assert same_runs(per_run, packed) == 3
    with h5py.File(per_run) as f:
        assert f.attrs["layout"] == "per-run" and "packed" not in f
        assert sorted(f["runs"]) == ["0000", "0001", "0002"]
        alone = read_result_group(f["runs/0002"])
    with h5py.File(packed) as f:
        assert f.attrs["layout"] == "packed" and "runs" not in f
        assert f.attrs["format_version"] == 3
        run = read_run(f, "0002")
    # the reader also gives read_result's structure
    assert run.result().keys() == alone.keys() == {"dense"}
    ((name, attrs, data),) = run.result()["dense"]
    ((name_b, attrs_b, data_b),) = alone["dense"]
    assert name == name_b and data.keys() == data_b.keys()
    assert all(np.array_equal(data[k], data_b[k]) for k in data)
    # the comparison can fail: one changed value is seen
    other = read_run(packed, 2)
    other["runs/dense/stages/00_shear/q"].data[3] += 1.0
    assert _untimed(other) != _untimed(read_run(packed, 2))
    other = read_run(packed, 2)
    other["runs/dense"].attrs["void_ratio0"] *= 1.0 + 1e-15
    assert _untimed(other) != _untimed(read_run(packed, 2))
    with pytest.raises(KeyError):
        read_run(packed, "0003")


def test_read_run_refuses_a_newer_format(mixed, tmp_path):
    """A sweep file of a format version this reader does not know is refused with the
    version named, not read wrongly."""
    import shutil

    _, _, packed, _ = mixed
    newer = tmp_path / "newer.h5"
    shutil.copy(packed, newer)
    with h5py.File(newer, "r+") as f:
        f.attrs["format_version"] = 4
    with pytest.raises(ValueError, match="format version 4; .* reads versions 1 up to 3"):
        read_run(newer, 2)
    assert read_run(packed, 2).attrs["run_index"] == 2  # the same file at version 3: read


def test_a_task_built_solved_and_recorded_in_passes_equals_run_by_run(mixed, tmp_path):
    """One task of all three runs (invalid, breakdown, ok): built, solved and recorded
    pass by pass (record_task), it gives the runs that execute() gives one by one (the
    per-run layout's path)."""
    sweep, per_run, _, _ = mixed
    one_task = tmp_path / "one_task.h5"
    report = run_sweep(load_sweep(sweep), one_task, workers=1, chunk_size=3)
    assert report.counts == {"invalid": 1, "breakdown": 1, "ok": 1}
    assert same_runs(per_run, one_task) == 3


def test_packed_layout_is_column_wise(mixed):
    _, per_run, packed, _ = mixed
    with h5py.File(per_run) as f:
        points = [len(f[f"runs/{r}/runs/dense/stages/00_shear/q"]) for r in ("0001", "0002")]
        q_ok = f["runs/0002/runs/dense/stages/00_shear/q"][()]
        units = f["runs/0002/runs/dense/stages/00_shear/q"].attrs["units"]
        stress_ok = f["runs/0002/runs/dense/stages/00_shear/stress"][()]
    assert points == [7, 11]  # runs with different numbers of points: padded
    assert stress_ok.shape == (11, 3, 3) and np.count_nonzero(stress_ok[:, 0, 1]) == 0
    with h5py.File(packed) as f:
        st = f["packed/runs/dense/stages/00_shear"]
        assert list(st["_present"][()]) == [0, 1, 1]
        assert list(st["n_points"][()]) == [0, *points]
        q = st["q"][()]
        assert q.shape == (3, 11)
        # tensors of fixed principal axes (off-diagonal all zero): their diagonals
        stress = st["stress"]
        assert stress.shape == (3, 11, 3) and stress.attrs["_packed"] == "diagonal"
        assert np.array_equal(stress[2], np.diagonal(stress_ok, axis1=1, axis2=2))
        assert np.isnan(stress[0]).all() and np.isnan(stress[1, points[0]:]).all()
        assert "_packed" not in st["q"].attrs
        assert st["q"].attrs["units"] == units
        assert np.isnan(q[0]).all() and np.isnan(q[1, points[0]:]).all()
        assert not np.isnan(q[1, :points[0]]).any()
        assert np.array_equal(q[2], q_ok)
        assert list(st["_attrs/status"].asstr()[()]) == ["", "stopped", "completed"]
        assert list(f["packed/_attrs/sweep_status"].asstr()[()]) == ["invalid", "breakdown",
                                                                      "ok"]
        assert list(f["packed/runs/dense/_present"][()]) == [0, 1, 1]
        s0 = f["packed/runs/dense/_attrs/stress0"][()]
        assert s0.shape == (3, 3) and np.isnan(s0[0]).all()
        assert np.allclose(s0[1:], [[1e5] * 3, [5e5] * 3], rtol=1e-12)
        # a value the same in every run that has the group is stored once
        e0 = f["packed/runs/dense/_attrs/void_ratio0"]
        assert e0.attrs["constant"] == 1 and e0[()] == pytest.approx(0.8, rel=1e-12)
        assert f["packed/parameters/_attrs/set_text"].attrs["constant"] == 1
        # the invalid run has only the sweep attributes and 'status'
        assert list(f["packed/_attrs_present/format"][()]) == [0, 1, 1]


def test_datasets_that_copy_another_are_virtual_datasets_of_it(mixed):
    """In fixed principal axes sigma_zz is sigma_a, eps_xx is eps_r, ...: each such copy is
    stored as an HDF5 virtual dataset of the first one (the stress and strain tensors'
    diagonals of three of them), which reads back bit for bit as the run recorded it."""
    _, per_run, packed, _ = mixed
    with h5py.File(packed) as f:
        st = f["packed/runs/dense/stages/00_shear"]
        virtual = {k: [(m.dset_name.rsplit("/", 1)[1]) for m in st[k].virtual_sources()]
                   for k in st if isinstance(st[k], h5py.Dataset) and st[k].is_virtual}
        assert all(m.file_name == "." for k in virtual for m in st[k].virtual_sources())
        classes = [{"eps_xx", "eps_yy", "eps_r"}, {"eps_zz", "eps_a", "eps_device"},
                   {"sigma_xx", "sigma_yy", "sigma_r"}, {"sigma_zz", "sigma_a"}]
        scalars = {k: v[0] for k, v in virtual.items() if len(v) == 1}
        # in each class of copies one is stored (which: the recorded order), the rest
        # are virtual datasets of it
        assert len(scalars) == sum(len(c) - 1 for c in classes) == 7
        for k, src in scalars.items():
            assert any(k in c and src in c for c in classes), (k, src)
        assert set(virtual) - set(scalars) == {"stress", "strain"}
        for k, sources in virtual.items():
            got = st[k][()]
            if k in ("stress", "strain"):
                assert st[k].attrs["_packed"] == "diagonal" and got.shape == (3, 11, 3)
                for j, src in enumerate(sources):
                    assert np.array_equal(got[..., j], st[src][()], equal_nan=True)
            else:
                assert not st[sources[0]].is_virtual
                assert np.array_equal(got.view(np.uint64), st[sources[0]][()].view(np.uint64))
        assert not any(st[k].is_virtual for k in ("q", "p", "elastic_strain", "time"))
    assert same_runs(per_run, packed) == 3


def _sparse_copy_tree(i: int):
    """Run ``i``: ``b`` a copy of ``a``, both present in runs 0 and 3 only."""
    from gsh_lab.result.sweepfile import Node

    n = Node()
    st = n.create_group("s")
    st.create_dataset("z", data=np.arange(3.0) + 10 * i).attrs["units"] = "Pa"
    if i in (0, 3):
        a = np.arange(3.0) + i
        st.create_dataset("a", data=a).attrs["units"] = "Pa"
        st.create_dataset("b", data=a.copy()).attrs["units"] = "Pa"
    return n


def _copy_tree(i: int):
    """Run ``i``: ``b`` a copy of ``a`` in every run; ``c`` one except in run 3; ``m``
    equal to ``a`` but for a -0.0; a diagonal tensor ``t`` of (a, a, b), and ``u`` whose
    third component copies nothing."""
    from gsh_lab.result.sweepfile import Node

    n = Node()
    st = n.create_group("s")
    a = np.arange(3.0) + i
    a[0] = 0.0
    st.create_dataset("a", data=a).attrs["units"] = "Pa"
    st.create_dataset("b", data=a.copy()).attrs["units"] = "Pa"
    st.create_dataset("c", data=a + (0.5 if i == 3 else 0.0)).attrs["units"] = "Pa"
    m = a.copy()
    m[0] = -0.0
    st.create_dataset("m", data=m).attrs["units"] = "Pa"
    from gsh_lab.models.element import diagonal_tensors

    st.create_dataset("t", data=diagonal_tensors(np.stack([a, a, a], axis=1)))
    st.create_dataset("u", data=diagonal_tensors(np.stack([a, a, a + 7.0], axis=1)))
    return n


@pytest.mark.parametrize("parts, copies", [
    (([0, 1], [4, 5], [2]), {"b", "c", "t"}),  # c is a copy in these runs
    (([0, 1], [2, 3], [4, 5]), {"b", "t"}),  # ... not in run 3
])
def test_packed_copies_are_virtual_only_while_they_copy(tmp_path, parts, copies):
    """A dataset is a virtual dataset of another only if it is a bitwise copy of it in
    every run (-0.0 is not +0.0); a copy's block is not journalled at all (put together
    again from its originals when read)."""
    from gsh_lab.result.sweepfile import read_packed, read_tree
    from gsh_lab.sweep.tree import columns

    trees = [_copy_tree(i) for i in range(6)]
    header, arrays = columns(_recorder(trees, parts[0]))
    data = header["groups"]["s"]["data"]
    assert data["b"]["copies"] == ["a"] and data["t"]["copies"] == ["a", "a", "a"]
    assert data["c"]["copies"] == ["a"]  # (in runs 0 and 1)
    assert "copies" not in data["m"] and "copies" not in data["u"]
    assert len(arrays) == 3  # a, m, u: the copies b, c and t are not journalled
    columns = _chunk_columns(trees, parts)
    runs = sorted(i for p in parts for i in p)
    with h5py.File(tmp_path / "c.h5", "w") as f:
        write_chunks(f.create_group("p"), 6, columns)
        for i, t in enumerate(trees):
            write_tree(f.create_group(f"r{i}"), t)
    with h5py.File(tmp_path / "c.h5") as f:
        s = f["p/s"]
        assert {k for k in "abcmtu" if s[k].is_virtual} == copies
        assert s["t"].attrs["_packed"] == "diagonal" and s["b"].attrs["units"] == "Pa"
        for i in runs:
            assert read_packed(f["p"], i) == read_tree(f[f"r{i}"]), i


def test_packed_resume_after_interruption_equals_uninterrupted(mixed, tmp_path):
    sweep, per_run, _, _ = mixed
    out = tmp_path / "r.h5"
    spec = load_sweep(sweep)
    with pytest.raises(SweepInterrupted):
        run_sweep(spec, out, workers=1, chunk_size=1, stop_after=2)
    jdir = journal_dir(out)
    assert _entries(jdir) == ["0000+1.chunk", "0001+1.chunk"] and not out.exists()
    (jdir / "0001+1.chunk").write_bytes((jdir / "0001+1.chunk").read_bytes()[:-8])  # cut
    (jdir / ".0002+1.chunk.xyz.tmp").write_bytes(b"partial")
    report = run_sweep(spec, out, workers=1, resume=True)
    assert report.resumed == 1 and report.ran == 2
    assert not jdir.exists()
    assert same_runs(per_run, out) == 3


def test_packed_dask_gives_the_same_runs(mixed, tmp_path):
    distributed = pytest.importorskip("distributed")
    sweep, per_run, _, _ = mixed
    out = tmp_path / "dask.h5"
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        report = run_sweep(load_sweep(sweep), out, client=client)
    assert report.counts == {"invalid": 1, "breakdown": 1, "ok": 1}
    assert same_runs(per_run, out) == 3


def test_per_run_layout_through_the_reader_equals_the_file(mixed):
    """read_run of the per-run layout is the run's HDF5 group, attribute for attribute."""
    _, ref, _, _ = mixed
    with h5py.File(ref) as f:
        run = read_run(f, "0002")
        g = f["runs/0002"]
        assert run.attrs.keys() == g.attrs.keys()
        assert all(_same(run.attrs[k], g.attrs[k]) for k in g.attrs)
        assert run.groups.keys() == set(g) == {"parameters", "model", "solver", "runs"}
        st = g["runs/dense/stages/00_shear"]
        assert np.array_equal(run["runs/dense/stages/00_shear/eps_a"].data, st["eps_a"][()])


def test_packed_columns_keep_every_type_and_absence(tmp_path):
    """Odd cases the result writer does not produce today: numpy scalars of other dtypes,
    an attribute with a different type per run, an attribute some runs lack, datasets of
    different lengths -- each run reads back from the packed layout exactly as from its
    own HDF5 group (and through a pickle, as the journal keeps it)."""
    import pickle

    from gsh_lab.result.sweepfile import Node, read_packed, read_tree

    trees = []
    for i in range(3):
        n = Node()
        n.attrs.update(a=np.int32(i), b=np.float32(0.5), c=[1, 2.5, "x"][i],
                       d=np.arange(3.0) * i, e="same")
        if i != 1:
            n.attrs["f"] = True
        st = n.create_group("s")
        st.create_dataset("x", data=np.arange(i + 1.0)).attrs["u"] = "Pa"
        st.create_dataset("t", data=np.zeros((i + 1, 3, 3)))
        trees.append(pickle.loads(pickle.dumps(n)))
    with h5py.File(tmp_path / "u.h5", "w") as f:
        write_packed(f.create_group("p"), trees)
        for i, t in enumerate(trees):
            write_tree(f.create_group(f"r{i}"), t)
    with h5py.File(tmp_path / "u.h5") as f:
        assert f["p/_attrs/c"].attrs["encoding"] == "json-tagged"
        assert list(f["p/_attrs_present/f"][()]) == [1, 0, 1]
        assert list(f["p/s/n_points"][()]) == [1, 2, 3]
        for i in range(3):
            packed, alone = read_packed(f["p"], i), read_tree(f[f"r{i}"])
            assert packed == alone, i
            assert type(packed.attrs["c"]) is type(alone.attrs["c"])
            assert packed.attrs["a"].dtype == np.int32 and ("f" in packed.attrs) == (i != 1)


def _odd_tree(i: int):
    """Run ``i`` of a made-up sweep whose attributes differ between chunks in every way
    the packed writer must get right when it puts chunks together."""
    from gsh_lab.result.sweepfile import Node

    n = Node()
    n.attrs.update(same="x", per_run=f"r{i}", num=1 if i < 2 else 2.5,  # int in one chunk, float in others
                   arr=np.full(2, float(i)), nan=float("nan"), flag=bool(i % 3))
    if i >= 3:
        n.attrs["late"] = 7  # absent from the first runs
    if i != 4:  # run 4 has no group 's'
        st = n.create_group("s")
        st.attrs["k"] = 1 if i < 3 else 2  # constant inside a chunk, not across chunks
        st.create_dataset("x", data=np.arange(1.0 + i)).attrs["units"] = "Pa"
        st.create_dataset("t", data=np.ones((1 + i, 3, 3)) * i)
        if i % 2:
            st.create_dataset("odd", data=np.arange(1.0 + i))
    return n


def test_packed_chunks_put_together_equal_the_runs(tmp_path):
    """Chunks journalled by workers (out of order, rows not consecutive, of different
    widths; values that are constant inside a chunk but not across chunks, types that
    differ between chunks, attributes and groups some chunks lack) give, once put
    together, every run exactly as its own HDF5 group does; a chunk with a run that is
    in already is refused whole (a worker orphaned by a kill -9 of its parent may have
    journalled it twice); an entry's bytes cut short, or of another sweep, are refused."""
    from gsh_lab.sweep.execute import ForeignEntry, entry_parts, read_entry
    from gsh_lab.result.sweepfile import read_packed, read_tree
    from gsh_lab.sweep.tree import Columns, columns

    trees = [_odd_tree(i) for i in range(6)]
    parts = ([3, 4], [0, 1], [3, 5], [2, 4])
    chunks = _chunk_columns(trees, parts)
    header, arrays = columns(_recorder(trees, [0]))
    header["outcomes"] = [[0, "ok", "", [], {}]]
    blob = b"".join(entry_parts("t0k3n", header, arrays))
    assert read_entry(blob, "t0k3n")[0]["rows"] == [0]
    for cut in (8, 64, len(blob) // 2):
        with pytest.raises(ValueError, match="truncated|Expecting|Unterminated"):
            read_entry(blob[:-cut], "t0k3n")
    with pytest.raises(ForeignEntry, match="another sweep"):
        read_entry(blob, "0ther")
    with pytest.raises(ForeignEntry, match="not a gsh-lab sweep journal entry"):
        read_entry(b"\x80\x05" + blob, "t0k3n")
    # this sweep's token but what no run records (a planted entry): refused, nothing filed
    bad = Columns(6)
    for path, name, value in (("", "same", ["c", [1, 2]]), ("", "per_run", ["v", None, []]),
                              ("s", "k", ["c", {"x": 1}])):
        h = __import__("copy").deepcopy(header)
        h["groups"][path]["attrs"][name] = value
        with pytest.raises(ValueError, match="attribute column of the wrong kind"):
            bad.add(h, arrays)
    assert not bad.seen.any() and bad.groups == {}
    with h5py.File(tmp_path / "c.h5", "w") as f:
        p = Columns(6)
        assert [p.add(*c) for c in chunks[::-1]] == [True, True, True, False]
        p.write(f.create_group("p"))
        write_chunks(f.create_group("q"), 6, chunks[1:])
        for i, t in enumerate(trees):
            write_tree(f.create_group(f"r{i}"), t)
    with h5py.File(tmp_path / "c.h5") as f:
        p = f["p"]
        assert p["_attrs/same"].attrs["constant"] == 1
        assert p["_attrs/nan"].attrs["constant"] == 1 and np.isnan(p["_attrs/nan"][()])
        assert "constant" not in p["s/_attrs/k"].attrs
        assert list(p["s/_attrs/k"][()]) == [1, 1, 1, 2, 0, 2]
        assert p["_attrs/num"].attrs["encoding"] == "json-tagged"
        assert list(p["_attrs_present/late"][()]) == [0, 0, 0, 1, 1, 1]
        assert list(p["s/_present"][()]) == [1, 1, 1, 1, 0, 1]
        assert list(p["s/n_points"][()]) == [1, 2, 3, 4, 0, 6]
        assert p["s/t"].shape == (6, 6, 3, 3) and p["s/x"].attrs["units"] == "Pa"
        assert list(p["s/_data_present/odd"][()]) == [0, 1, 0, 1, 0, 1]
        for i in range(6):
            packed, alone = read_packed(p, i), read_tree(f[f"r{i}"])
            assert packed == alone == read_packed(f["q"], i), i
            assert type(packed.attrs["num"]) is type(alone.attrs["num"])


def _chunk_columns(trees, parts):
    """Each part of the runs recorded as one chunk, through its journal entry's bytes:
    ``[(header, arrays)]``."""
    from gsh_lab.sweep.execute import entry_parts, read_entry
    from gsh_lab.sweep.tree import columns

    out = []
    for part in parts:
        header, arrays = columns(_recorder(trees, part))
        header["outcomes"] = [[i, "ok", "", [], {}] for i in part]
        out.append(read_entry(b"".join(entry_parts("t", header, arrays)), "t"))
    return out


def _recorder(trees, part):
    """The trees ``trees[i]`` of ``part`` (None: no tree) recorded as one chunk, group by
    group, as write_result_group records a run."""
    from gsh_lab.sweep.tree import Recorder

    def put(node, into):
        into.attrs.update(node.attrs)
        into.create_datasets({k: (np.asarray(d.data), d.attrs) for k, d in node.datasets.items()})
        for name, child in node.groups.items():
            put(child, into.create_group(name))
    rec = Recorder()
    for i in part:
        if trees[i] is None:
            rec.rows.append(i)
        else:
            put(trees[i], rec.run(i))
    return rec


def write_packed(group, trees) -> None:
    """Every run's tree (``trees[i]``: run ``i``'s; None: no tree) column-wise into
    ``group``, as one chunk."""
    from gsh_lab.sweep.tree import Columns, columns

    packed = Columns(len(trees))
    packed.add(*columns(_recorder(trees, range(len(trees)))))
    packed.write(group)


def write_chunks(group, n: int, chunks) -> None:
    """The chunks put together (each one's runs in no other chunk) and written."""
    from gsh_lab.sweep.tree import Columns

    columns = Columns(n)
    for c in chunks:
        assert columns.add(*c)
    columns.write(group)


def _tensor_tree(i: int):
    """Run ``i``: tensors diagonal in some runs and not in others, off-diagonal -0.0 and
    NaN (which must not be taken for zeros), a dataset int in some chunks, float in
    others."""
    from gsh_lab.result.sweepfile import Node

    n = Node()
    st = n.create_group("s")
    k = 2 + i
    diag = np.zeros((k, 3, 3))
    diag[:, [0, 1, 2], [0, 1, 2]] = np.arange(3.0 * k).reshape(k, 3) + i
    t = diag.copy()
    if i == 3:
        t[:, 0, 1] = 0.25  # not diagonal
    st.create_dataset("t", data=t).attrs["units"] = "Pa"
    st.create_dataset("d", data=diag)  # diagonal in every run
    odd = diag.copy()
    if i == 2:
        odd[1, 2, 0] = -0.0
    if i == 5:
        odd[0, 1, 2] = np.nan
    st.create_dataset("z", data=odd)
    st.create_dataset("k", data=np.arange(k) if i < 2 else np.arange(k) + 0.5)
    return n


@pytest.mark.parametrize("order", [([0, 1], [3, 5], [2, 4]), ([3, 5], [0, 1], [2, 4]),
                                   ([2, 4], [0, 1])])
def test_packed_tensors_of_fixed_axes_are_stored_as_diagonals(tmp_path, order):
    """A (3, 3) dataset whose off-diagonal components are +0.0 in every run is stored as
    its diagonals (a third of the bytes; attribute _packed = 'diagonal'), else in full
    (chunks of diagonals put into the full array whichever comes first); every run
    reads back bit for bit as recorded, -0.0 and NaN off the diagonal included. (A
    column has one dtype: an int dataset comes back as float once a float one is in.)"""
    from gsh_lab.result.sweepfile import read_packed

    trees = [_tensor_tree(i) for i in range(6)]
    columns = _chunk_columns(trees, order)
    runs = sorted(i for part in order for i in part)
    with h5py.File(tmp_path / "d.h5", "w") as f:
        write_chunks(f.create_group("p"), 6, columns)
    with h5py.File(tmp_path / "d.h5") as f:
        s = f["p/s"]
        width = max(2 + i for i in runs)
        assert s["d"].shape == (6, width, 3) and s["d"].attrs["_packed"] == "diagonal"
        has_3 = 3 in runs
        assert s["t"].shape == ((6, width, 3, 3) if has_3 else (6, width, 3))
        assert ("_packed" in s["t"].attrs) is not has_3 and s["t"].attrs["units"] == "Pa"
        assert s["z"].ndim == 4 if (2 in runs or 5 in runs) else s["z"].ndim == 3
        assert s["k"].dtype == (np.float64 if set(runs) - {0, 1} else np.int64)
        k = s["k"][()]  # int in runs 0 and 1: a float column once others are in
        for i in runs:
            assert np.isnan(k[i, 2 + i:]).all() and not np.isnan(k[i, :2 + i]).any()
            got = read_packed(f["p"], i)
            assert np.array_equal(got["s"]["k"].data, trees[i]["s"]["k"].data)
            for name in ("t", "d", "z"):
                a, b = got["s"][name].data, trees[i]["s"][name].data
                assert a.shape == b.shape and a.dtype == b.dtype
                assert np.array_equal(a.view(np.uint64), b.view(np.uint64)), (i, name)
            assert "_packed" not in got["s"]["d"].attrs
        missing = sorted(set(range(6)) - set(runs))
        for i in missing:
            assert s["_present"][i] == 0 and np.isnan(s["d"][i]).all()


def _units_tree(i: int):
    """Run ``i``: a dataset whose units differ between runs (kept in a side group)."""
    from gsh_lab.result.sweepfile import Node

    n = Node()
    n.create_group("s").create_dataset("x", data=np.arange(3.0) + i).attrs["units"] = (
        "Pa" if i % 2 == 0 else "kPa")
    return n


@pytest.mark.parametrize("make, parts", [
    (_odd_tree, ([3, 5], [0, 1], [2, 4])),  # constant -> per run, int -> mixed, absences
    (_odd_tree, ([0, 1], [2, 3], [4, 5])),  # more points later
    (_odd_tree, ([5, 3], [1, 0], [4, 2])),  # a chunk's rows not in order
    (_tensor_tree, ([3, 5], [0, 1], [2, 4])),
    (_tensor_tree, ([0, 1, 2, 4, 5], [3])),  # diagonal, then full tensors
    (_units_tree, ([0, 2], [1, 3])),  # dataset attributes differ between runs
    (_units_tree, ([0, 1], [2, 3])),  # ... from the second chunk on
    (_copy_tree, ([0, 1], [2, 3], [4, 5])),  # a copy, not one from run 3 on
    (_sparse_copy_tree, ([0, 1], [2, 3], [4, 5])),  # a copy in some runs only
])
def test_packed_chunks_in_any_split_equal_one_chunk(tmp_path, make, parts):
    """The chunks of a sweep, split and ordered any way, put together give every HDF5
    object (values, shapes, attributes, presence masks) exactly as one chunk of every
    run does, and every run reads back as recorded."""
    from gsh_lab.result.sweepfile import read_packed

    runs = sorted(i for p in parts for i in p)
    trees = [make(i) if i in runs else None for i in range(max(runs) + 1)]
    with h5py.File(tmp_path / "d.h5", "w") as f:
        write_chunks(f.create_group("split"), len(trees), _chunk_columns(trees, parts))
        write_packed(f.create_group("once"), trees)
    with h5py.File(tmp_path / "d.h5") as f:
        got, once = _objects(f["split"]), _objects(f["once"])
        assert got.keys() == once.keys()
        for name in once:
            assert got[name] == once[name], name
        for i in runs:
            assert read_packed(f["split"], i) == read_packed(f["once"], i), i
            if make is _units_tree:  # against the run itself: its own units come back
                x = read_packed(f["split"], i)["s"]["x"]
                assert x.attrs == trees[i]["s"]["x"].attrs
                assert np.array_equal(x.data, trees[i]["s"]["x"].data)


def _objects(group) -> dict:
    """Every dataset of an h5py group: its values (as bytes or text), shape, dtype,
    attributes and whether it is virtual."""
    out = {}

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset):
            v = obj[()]
            out[name] = (v.tobytes() if obj.dtype.kind in "biuf" else repr(v), obj.shape,
                         obj.dtype.str, obj.is_virtual,
                         sorted((k, repr(a)) for k, a in obj.attrs.items()))
    group.visititems(visit)
    return out


@pytest.mark.parametrize("n, workers", [(1, 2), (3, 2), (10, 2), (100, 4), (1000, 2),
                                        (5000, 8)])
def test_guided_tasks_cover_every_run_once_and_shrink_to_the_end(n, workers):
    """The default tasks: every run once, in order; none larger than MAX_CHUNK; none
    smaller than MIN_CHUNK but the last (or for a small sweep); every worker gets at
    least two tasks when there are runs enough; the tasks shrink to the end, so that
    the workers finish together."""
    from gsh_lab.sweep.execute import MAX_CHUNK, MIN_CHUNK, chunks

    tasks = chunks(list(range(n)), workers)
    assert [i for t in tasks for i in t] == list(range(n))
    sizes = [len(t) for t in tasks]
    assert max(sizes) <= MAX_CHUNK
    assert all(a >= b for a, b in zip(sizes, sizes[1:]))  # shrinking to the end
    if n >= 2 * workers * MIN_CHUNK:
        assert min(sizes[:-1]) >= MIN_CHUNK and len(tasks) >= 2 * workers
        assert sizes[-1] <= MIN_CHUNK
    assert chunks(list(range(n)), workers, size=7) == [list(range(i, min(i + 7, n)))
                                                        for i in range(0, n, 7)]


def test_packed_attributes_keep_the_sign_of_zero(tmp_path):
    """An attribute +0.0 in some runs and -0.0 in another is not taken for a constant:
    every run reads back with its own sign (scalars, numpy scalars and arrays)."""
    import math

    from gsh_lab.result.sweepfile import Node, read_packed

    trees = []
    for i in range(3):
        n = Node()
        z = -0.0 if i == 2 else 0.0
        n.attrs.update(x=z, y=np.float32(z), a=np.array([1.0, z]), same=-0.0)
        trees.append(n)
    with h5py.File(tmp_path / "z.h5", "w") as f:
        write_packed(f.create_group("p"), trees)
    with h5py.File(tmp_path / "z.h5") as f:
        assert "constant" not in f["p/_attrs/x"].attrs
        assert f["p/_attrs/same"].attrs["constant"] == 1
        for i in range(3):
            got = read_packed(f["p"], i).attrs
            want = -1.0 if i == 2 else 1.0
            assert math.copysign(1.0, got["x"]) == want, i
            assert math.copysign(1.0, float(got["y"])) == want, i
            assert math.copysign(1.0, got["a"][1]) == want, i
            assert math.copysign(1.0, got["same"]) == -1.0
            assert got["a"][0] == 1.0 and got.keys() == trees[i].attrs.keys()

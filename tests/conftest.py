"""Shared helpers for the test-suite."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest

from gsh_lab.lab import run_scene
from gsh_lab.protocol.parse import parse_protocol_text
from gsh_lab.scene.build import build_scene


def scaled_error(y, y_ref, rtol, atol):
    """Error in tolerance units: |y - y_ref| / (atol + rtol |y_ref|), elementwise."""
    y, y_ref = np.asarray(y, dtype=float), np.asarray(y_ref, dtype=float)
    return np.abs(y - y_ref) / (atol + rtol * np.abs(y_ref))


def protocol_text(samples: str, stages: str, *, parameter_set="I", solver="", model="",
                  overrides="") -> str:
    """Assemble a protocol YAML from indented blocks (each block without its key)."""
    parts = [f"name: test\nmaterial:\n  parameter_set: {parameter_set}\n"]
    if overrides:
        parts.append("  overrides:\n" + textwrap.indent(textwrap.dedent(overrides).strip(), "    ")
                     + "\n")
    if model:
        parts.append("model:\n" + textwrap.indent(textwrap.dedent(model).strip(), "  ") + "\n")
    if solver:
        parts.append("solver:\n" + textwrap.indent(textwrap.dedent(solver).strip(), "  ") + "\n")
    parts.append("samples:\n" + textwrap.indent(textwrap.dedent(samples).strip(), "  ") + "\n")
    parts.append("stages:\n" + textwrap.indent(textwrap.dedent(stages).strip(), "  ") + "\n")
    return "".join(parts)


def run_text(text: str, **scene_kwargs):
    protocol = parse_protocol_text(text, "test.yaml")
    scene = build_scene(protocol, **scene_kwargs)
    return run_scene(scene)


DRAINED = """
- name: shear
  control:
    axial: {{strain_rate: 1e-4 /s}}
    radial: {{stress: hold}}
  until:
    - {{variable: eps_a, rises_to: {eps} }}
  output: {{points: {points}}}
"""


def drained_stage(eps="25 %", points=101) -> str:
    return DRAINED.format(eps=eps, points=points)


def sample(name="s", x0=None, e0=None, stress="500 kPa") -> str:
    density = f"density_ratio: {x0}" if x0 is not None else f"void_ratio: {e0}"
    return f"{name}:\n  density: {{{density}}}\n  stress: {{isotropic: {stress}}}\n"


@pytest.fixture(scope="session")
def shipped_triaxial_result():
    """The shipped drained triaxial protocol, run once at rtol = 1e-8."""
    from gsh_lab.protocol.parse import load_protocol

    scene = build_scene(load_protocol("drained_triaxial"), rtol=1e-8)
    return run_scene(scene)


def generator_digest(generator: str) -> str:
    """The hash a generated module records: of ``tools/<generator>`` followed by
    ``tools/_codegen.py`` (as ``tools/_codegen.generator_digest`` computes it)."""
    import hashlib
    from pathlib import Path

    tools = Path(__file__).resolve().parents[1] / "tools"
    h = hashlib.sha256((tools / generator).read_bytes())
    h.update((tools / "_codegen.py").read_bytes())
    return h.hexdigest()


#: a 3-run sweep of the shipped drained triaxial: run 0000 invalid (e = 1.2 lies outside set
#: I's elastic window), 0001 breaks down (100 kPa), 0002 completes
MIXED_SWEEP = """\
protocol: drained_triaxial
samples: [dense]
set:
  solver.rtol: 1e-3
  stages[0].until[0].rises_to: 25 %
design: list
vary:
  samples.dense.density.void_ratio: [1.2, 0.8, 0.8]
  samples.dense.stress.isotropic: [500 kPa, 100 kPa, 500 kPa]
  stages[0].output.points: [11, 7, 11]
"""


def write_tree(group, node) -> None:
    """Write the :class:`~gsh_lab.result.sweepfile.Node` ``node`` into the open h5py
    ``group`` (attributes, datasets, sub-groups): a run as the per-run layout held it."""
    group.attrs.update(node.attrs)
    for name, ds in node.datasets.items():
        group.create_dataset(name, data=ds.data).attrs.update(ds.attrs)
    for name, child in node.groups.items():
        write_tree(group.create_group(name), child)


def per_run_copy(packed, out):
    """A sweep file in the per-run layout (the layout gsh-lab wrote before format version
    3's packed-only writer, still read): every run of the packed file ``packed`` as
    ``/runs/<run_id>``, the root attributes and the summary copied, layout 'per-run'."""
    import h5py

    from gsh_lab.sweep import read_run

    with h5py.File(packed) as src, h5py.File(out, "w") as dst:
        dst.attrs.update(src.attrs)
        dst.attrs["layout"] = "per-run"
        src.copy("summary", dst)
        for i in range(int(src.attrs["n_runs"])):
            run = read_run(src, i)
            write_tree(dst.require_group("runs").create_group(run.attrs["run_id"]), run)
    return out


@pytest.fixture(scope="session")
def mixed_sweep_files(tmp_path_factory):
    """``{layout: path}``: :data:`MIXED_SWEEP` run into a sweep file, and its per-run copy."""
    from gsh_lab.sweep import load_sweep, run_sweep

    d = tmp_path_factory.mktemp("mixed_sweep")
    (d / "mixed.yaml").write_text(MIXED_SWEEP)
    report = run_sweep(load_sweep(d / "mixed.yaml"), d / "packed.h5", workers=1)
    assert report.counts == {"invalid": 1, "breakdown": 1, "ok": 1}
    return {"packed": d / "packed.h5", "per-run": per_run_copy(d / "packed.h5", d / "per-run.h5")}

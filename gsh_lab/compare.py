"""What a richer model level would change, and what it would cost.

:func:`compare_levels` runs a protocol on the level the scene uses and on the
next richer one, and reports, per sample, stage and output variable, the
largest difference between the two (the richer one interpolated onto the
leaner one's output at the same time since the stage start), with the cost
ratio (wall time and nfev).

Like for like: a consolidated sample whose first stage is hypoplastic starts
with ``alpha`` saturated and ``T_g = T_c`` of that stage; one level richer the
same sample gets ``T_g0`` = that ``T_c`` (unless the protocol gives one), so the
comparison measures the physics the leaner level leaves out, not a different
initial state.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from gsh_lab.errors import InputError
from gsh_lab.lab import RunResult, run_scene
from gsh_lab.models import LEVELS
from gsh_lab.scene.build import Scene, build_scene

#: outputs compared (scalars present on every level)
COMPARED = ("q", "p", "eps_a", "eps_v", "void_ratio", "sigma_a", "sigma_r", "T_g")


@dataclass
class LevelComparison:
    lean: str
    rich: str | None
    note: str
    lean_result: RunResult
    rich_result: RunResult | None = None
    #: (sample, stage, variable) -> (max |difference|, relative to max |lean value|)
    differences: dict[tuple[str, str, str], tuple[float, float]] = field(default_factory=dict)
    wall_ratio: float = float("nan")
    nfev_ratio: float = float("nan")
    #: (stage, lean level, rich level) per stage of the protocol
    stage_levels: list[tuple[str, str, str]] = field(default_factory=list)

    def table(self) -> str:
        if self.rich is None or self.rich_result is None:
            return self.note
        per_stage = len({(a, b) for _, a, b in self.stage_levels}) > 1  # levels differ by stage
        head = ("each stage on its next richer level" if per_stage
                else f"{self.lean} -> {self.rich}")
        lines = [
            f"{head}: cost x{self.wall_ratio:.2f} wall time, x{self.nfev_ratio:.2f} nfev",
            f"  {'sample':<10s} {'stage':<16s} {'variable':<11s} {'max |diff|':>12s} "
            f"{'unit':<6s} {'relative':>10s}",
        ]
        if per_stage:
            lines.insert(1, "  per stage: " + ", ".join(f"{st} {a} -> {b}"
                                                          for st, a, b in self.stage_levels))
        from gsh_lab.observables import VARIABLES

        for (sample, stage, var), (absd, reld) in self.differences.items():
            rel = f"{reld:10.2e}" if reld == reld else f"{'-':>10s}"  # '-': the lean value is 0
            unit = VARIABLES[var][1] if var in VARIABLES else ""
            lines.append(f"  {sample:<10s} {stage:<16s} {var:<11s} {absd:12.4g} "
                         f"{unit:<6s} {rel}")
        if self.note:
            lines.append(self.note)
        return "\n".join(lines)

    def to_json(self) -> dict:
        return {
            "lean": self.lean,
            "rich": self.rich,
            "note": self.note,
            "wall_ratio": self.wall_ratio,
            "nfev_ratio": self.nfev_ratio,
            "stages": [{"stage": st, "lean": a, "rich": b} for st, a, b in self.stage_levels],
            "differences": [
                {"sample": s, "stage": st, "variable": v, "max_abs": a, "max_rel": r}
                for (s, st, v), (a, r) in self.differences.items()
            ],
        }


def next_richer(level: str) -> str | None:
    names = list(LEVELS)
    i = names.index(level)
    return names[i + 1] if i + 1 < len(names) else None


def _total(result: RunResult, key: str) -> float:
    return sum(st.stats.get(key, 0.0) for s in result.samples for st in s.stages)


def stage_levels_of(scene: Scene) -> list[str]:
    """The level name of each stage of ``scene``."""
    return ([sl.name for sl in scene.stage_levels] if scene.stage_levels
            else [scene.level.name] * len(scene.stages))


def levels_that_ran(scene: Scene, result: RunResult) -> list[str]:
    """The level each stage of ``result`` ran on (a stage decided at its start may differ
    from the plan, :attr:`~gsh_lab.scene.build.StageLevel.at_start`): per stage, the richest
    any sample ran; the plan's where no sample recorded one."""
    order = list(LEVELS)
    out = stage_levels_of(scene)
    for i in range(len(out)):
        ran = {s.stages[i].stats.get("level") for s in result.samples if i < len(s.stages)}
        ran.discard(None)
        if ran:
            out[i] = max(ran, key=order.index)
    return out


def richer_levels(scene: Scene) -> list[str]:
    """Each stage's next richer level (its own where it is the richest)."""
    return [next_richer(name) or name for name in stage_levels_of(scene)]


def compare_levels(scene: Scene, lean_result: RunResult | None = None, rich: str | None = None,
                   **scene_kwargs) -> LevelComparison:
    """Run ``scene`` (unless ``lean_result`` is given) and its protocol with every stage on
    its next richer level -- or every stage on the level ``rich`` if given --; the
    ``scene_kwargs`` are the command-line overrides used to build ``scene`` (a ``level``
    among them is dropped: the comparison sets the levels)."""
    lean = scene.level.name
    lean_result = lean_result or run_scene(scene)
    order = list(LEVELS)
    lean_levels = levels_that_ran(scene, lean_result)
    rich_levels = ([rich] * len(lean_levels) if rich
                   else [next_richer(name) or name for name in lean_levels])
    if rich is None and rich_levels == lean_levels:
        return LevelComparison(lean, None, f"'{lean}' is the richest level of this version; "
                               "there is nothing richer to compare with", lean_result)
    rich = max(rich_levels, key=order.index)
    pairs = [(st.name, a, b) for st, a, b in zip(scene.stages, lean_levels, rich_levels)]
    protocol = scene.protocol
    samples = []
    for spec, res in zip(protocol.samples, lean_result.samples):
        if spec.T_g0 is None and spec.preparation == "consolidated" and res.stages:
            first = next((st for st in res.stages if st.data), None)
            if first is not None:
                spec = dataclasses.replace(spec, T_g0=float(first.data["T_g"][0]))
        samples.append(spec)
    protocol = dataclasses.replace(protocol, samples=tuple(samples))
    kwargs = dict(scene_kwargs)
    kwargs.pop("level", None)
    kwargs["stage_level_names"] = rich_levels
    try:
        rich_scene = build_scene(protocol, **kwargs)
    except InputError as exc:  # e.g. a preparation only the leaner level has
        return LevelComparison(lean, rich, f"the {rich} level cannot describe this scene: "
                               f"{exc.message}", lean_result, stage_levels=pairs)
    rich_result = run_scene(rich_scene)
    out = LevelComparison(lean, rich, "", lean_result, rich_result, stage_levels=pairs)
    out.wall_ratio = _total(rich_result, "wall_time") / max(_total(lean_result, "wall_time"),
                                                            1e-12)
    out.nfev_ratio = _total(rich_result, "nfev") / max(_total(lean_result, "nfev"), 1.0)
    for a_s, b_s in zip(lean_result.samples, rich_result.samples):
        for a, b in zip(a_s.stages, b_s.stages):
            if not a.data or not b.data:
                continue
            # on the time since each stage's start: a stage ending on an `until` condition
            # may end a little earlier or later on the other level, and absolute times
            # would then compare the next stage's transients out of step
            t = a.data["time"] - a.data["time"][0]
            tb = b.data["time"] - b.data["time"][0]
            inside = t <= tb[-1]
            for var in COMPARED:
                if var not in a.data or var not in b.data:
                    continue
                va = a.data[var][inside]
                vb = np.interp(t[inside], tb, b.data[var])
                if not len(va):
                    continue
                absd = float(np.max(np.abs(va - vb)))
                scale = float(np.max(np.abs(va)))
                out.differences[(a_s.plan.spec.name, a.spec.name, var)] = (
                    absd, absd / scale if scale > 0 else float("nan"))
    if not rich_result.ok:
        out.note = "note: the richer level did not complete every stage (see its messages)"
    return out

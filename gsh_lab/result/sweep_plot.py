"""A sweep's summary metric drawn against its varied inputs (``gsh-lab summary --plot``).

A 2-D grid of numeric inputs is drawn as a heat map (one panel per sample), every cell
labelled with its value; any other design as scatter plots of the metric against each
varied input, and, for two numeric inputs, the design plane coloured by the metric.
Runs that are not ``ok`` are marked with a cross (the legend gives their count by
status); a run without a value of the metric (NaN: no result) is drawn on the design
plane only. Units as in every plot of the package: stresses in kPa, strains in %.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from gsh_lab.result.summary import Sweep, display_scale, short_name


def _scales(sweep: Sweep) -> dict[str, str]:
    """``{key: 'log' | 'linear'}`` from the sweep file's text (``vary.<key>.scale``)."""
    try:
        import yaml

        vary = (yaml.safe_load(str(sweep.attrs.get("sweep_text", ""))) or {}).get("vary", {})
    except Exception:  # a text that does not read back: linear axes
        return {}
    return {k: (v.get("scale", "linear") if isinstance(v, dict) else "linear")
            for k, v in (vary or {}).items()}


def _numeric(values) -> np.ndarray | None:
    arr = np.asarray(values)
    if arr.dtype != object:
        return arr.astype(float)
    return None


def _label(name: str, unit: str) -> str:
    return f"{short_name(name)} [{unit}]" if unit else short_name(name)


def plot_summary(sweep: Sweep, metric: str, path: str | Path, dpi: int = 130) -> Path:
    from gsh_lab.fileio import save_figure
    from gsh_lab.result.plot import _pyplot, paper_style

    plt = _pyplot()
    table = sweep.summary
    keys = table.keys
    fm, um = display_scale(metric, table.units.get(metric, ""), table[metric])
    y = np.asarray(table[metric], dtype=float) * fm
    status = np.asarray(table["status"], dtype=object)
    samples = list(dict.fromkeys(table["sample"]))
    sample_col = np.asarray(table["sample"], dtype=object)
    ok = status == "ok"
    scales = _scales(sweep)
    xs = {}
    for k in keys:
        f, u = display_scale(k, table.units.get(k, ""), _numeric(table[k]))
        num = _numeric(table[k])
        xs[k] = (num * f if num is not None else None, u)
    numeric = [k for k in keys if xs[k][0] is not None]
    grid = sweep.design == "grid" and len(keys) == 2 and len(numeric) == 2
    with paper_style():
        if grid:
            fig, axes = plt.subplots(1, len(samples), figsize=(5.6 * len(samples), 4.6),
                                     layout="constrained", squeeze=False)
            for ax, sample in zip(axes.flat, samples):
                _heat_map(fig, ax, table, xs, keys, y, status, sample_col == sample, scales,
                          f"{metric} [{um}]" if um else metric)
                if len(samples) > 1:
                    ax.set_title(f"sample {sample}")
        else:
            n = len(keys) + (1 if len(numeric) == 2 else 0)
            cols = min(n, 3)
            rows = math.ceil(n / cols)
            fig, axes = plt.subplots(rows, cols, figsize=(4.8 * cols, 4.0 * rows),
                                     layout="constrained", squeeze=False)
            flat = list(axes.flat)
            for ax, k in zip(flat, keys):
                _scatter(ax, xs[k], y, ok, status, sample_col, samples, k, scales.get(k),
                         np.asarray(table[k], dtype=object))
                ax.set_ylabel(f"{metric} [{um}]" if um else metric)
            if len(numeric) == 2:
                _design_plane(fig, flat[len(keys)], xs, numeric, y, ok, status, scales,
                              f"{metric} [{um}]" if um else metric)
            for ax in flat[n:]:
                ax.set_visible(False)
        counts = ", ".join(f"{n} {s}" for s, n in sweep.counts.items() if n)
        fig.suptitle(f"{sweep.name}: {metric}\n{sweep.n_runs} runs: {counts}")
        return save_figure(fig, path, dpi=dpi, close=True)


def _mark_failures(ax, x, y, status, where):
    for st, marker in (("breakdown", "x"), ("invalid", "+"), ("error", "1")):
        sel = where & (status == st)
        if sel.any():
            ax.plot(x[sel], y[sel], marker, color="0.35", ms=7, mew=1.5, ls="none",
                    label=f"{st} ({int(sel.sum())})")


def _scatter(ax, xinfo, y, ok, status, sample_col, samples, key, scale, raw=None):
    x, unit = xinfo
    if x is None:  # text values (JSON): one position per distinct value
        labels = list(dict.fromkeys(raw))
        x = np.array([labels.index(v) for v in raw], dtype=float)
        ax.set_xticks(range(len(labels)), [_short(v) for v in labels], rotation=20)
        scale = None
    for i, sample in enumerate(samples):
        sel = ok & (sample_col == sample)
        ax.plot(x[sel], y[sel], "o", ms=3.5, color=f"C{i}", alpha=0.8, ls="none",
                label=f"{sample} ok ({int(sel.sum())})" if len(samples) > 1 else
                f"ok ({int(sel.sum())})")
    _mark_failures(ax, x, y, status, ~ok & np.isfinite(y))
    _axes(ax, x, scale == "log", "x")
    _axes(ax, y, False, "y")
    ax.set_xlabel(_label(key, unit))
    ax.legend(fontsize="small")


def _axes(ax, values, log: bool, which: str) -> None:
    """The package's axis style: readable log ticks, no offset text."""
    from gsh_lab.result.plot import _log_axes, _no_offset

    finite = np.asarray(values, dtype=float)
    finite = finite[np.isfinite(finite)]
    seen = {which: [float(finite.min()), float(finite.max())]} if finite.size else {}
    if log:
        _log_axes(ax, which == "x", which == "y", seen=seen)
    else:
        _no_offset(ax, which != "x", which != "y")


def _short(text, width: int = 24) -> str:
    try:
        text = json.dumps(json.loads(text)) if isinstance(text, str) else str(text)
    except ValueError:
        text = str(text)
    return text if len(text) <= width else text[:width - 3] + "..."


def _design_plane(fig, ax, xs, keys, y, ok, status, scales, clabel):
    (x1, u1), (x2, u2) = xs[keys[0]], xs[keys[1]]
    good = ok & np.isfinite(y)
    sc = ax.scatter(x1[good], x2[good], c=y[good], s=14, cmap="viridis")
    fig.colorbar(sc, ax=ax, label=clabel)
    _mark_failures(ax, x1, x2, status, ~ok)
    _axes(ax, x1, scales.get(keys[0]) == "log", "x")
    _axes(ax, x2, scales.get(keys[1]) == "log", "y")
    ax.set_xlabel(_label(keys[0], u1))
    ax.set_ylabel(_label(keys[1], u2))
    if (~ok).any():
        ax.legend(fontsize="small")
    ax.set_title("design plane, colour: metric", fontsize="medium")


def _edges(values: np.ndarray, log: bool) -> np.ndarray:
    v = np.log(values) if log else values
    if len(v) == 1:
        mids = np.array([v[0] - 0.5, v[0] + 0.5]) if not log else np.array([v[0] - 0.1,
                                                                              v[0] + 0.1])
    else:
        inner = 0.5 * (v[1:] + v[:-1])
        mids = np.concatenate([[v[0] - (inner[0] - v[0])], inner, [v[-1] + (v[-1] - inner[-1])]])
    return np.exp(mids) if log else mids


def _heat_map(fig, ax, table, xs, keys, y, status, where, scales, clabel):
    (x1, u1), (x2, u2) = xs[keys[0]], xs[keys[1]]
    a, b = np.unique(x1[where]), np.unique(x2[where])
    grid = np.full((len(b), len(a)), np.nan)
    state = np.full((len(b), len(a)), "", dtype=object)
    for xi, yi, v, st in zip(x1[where], x2[where], y[where], status[where]):
        i, j = int(np.searchsorted(b, yi)), int(np.searchsorted(a, xi))
        grid[i, j], state[i, j] = v, st
    log1, log2 = scales.get(keys[0]) == "log", scales.get(keys[1]) == "log"
    mesh = ax.pcolormesh(_edges(a, log1), _edges(b, log2), np.ma.masked_invalid(grid),
                         cmap="viridis", shading="flat")
    fig.colorbar(mesh, ax=ax, label=clabel)
    finite = grid[np.isfinite(grid)]
    mid = 0.5 * (finite.min() + finite.max()) if finite.size else 0.0
    for i in range(len(b)):
        for j in range(len(a)):
            text = f"{grid[i, j]:.4g}" if np.isfinite(grid[i, j]) else "-"
            if state[i, j] and state[i, j] != "ok":
                text += f"\n{state[i, j]}"
            ax.text(a[j], b[i], text, ha="center", va="center", fontsize="small",
                    color="white" if np.isfinite(grid[i, j]) and grid[i, j] < mid else "black")
    if log1:
        ax.set_xscale("log")
    if log2:
        ax.set_yscale("log")
    ax.set_xticks(a, [f"{v:g}" for v in a])
    ax.set_yticks(b, [f"{v:g}" for v in b])
    ax.minorticks_off()
    ax.grid(False)
    ax.set_xlabel(_label(keys[0], u1))
    ax.set_ylabel(_label(keys[1], u2))

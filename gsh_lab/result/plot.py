"""Standard soil-mechanics plots of a result file.

:func:`plot_triaxial` draws, for every sample (stages joined): deviator stress
``q`` against axial strain, volumetric strain against axial strain (both
compression-positive, contraction up), void ratio against axial strain, and
the stress path ``q`` against ``p``. A stage that broke down is marked with a
cross at its last point.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _joined(stages, key):
    return np.concatenate([d[key] for _, _, d in stages if key in d and len(d[key])])


def plot_triaxial(result_path: str | Path, png_path: str | Path, title: str | None = None) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gsh_lab.result.hdf5 import read_result

    runs = read_result(result_path)
    fig, axes = plt.subplots(2, 2, figsize=(10, 8), constrained_layout=True)
    (ax_q, ax_v), (ax_e, ax_p) = axes
    for sample, stages in runs.items():
        ran = [s for s in stages if "time" in s[2]]
        if not ran:
            continue
        eps_a = 100 * _joined(ran, "eps_a")
        q = _joined(ran, "q") / 1e3
        p = _joined(ran, "p") / 1e3
        line, = ax_q.plot(eps_a, q, label=sample)
        ax_v.plot(eps_a, 100 * _joined(ran, "eps_v"), color=line.get_color())
        ax_e.plot(eps_a, _joined(ran, "void_ratio"), color=line.get_color())
        ax_p.plot(p, q, color=line.get_color())
        bad = [s for s in ran if s[1].get("status") not in ("completed",)]
        if bad:
            ax_q.plot(eps_a[-1], q[-1], "x", color=line.get_color(), ms=10,
                      label=f"{sample}: {bad[0][1].get('status')}")
    ax_q.set(xlabel="axial strain eps_a [%]", ylabel="deviator stress q [kPa]")
    ax_v.set(xlabel="axial strain eps_a [%]", ylabel="volumetric strain eps_v [%] (contraction +)")
    ax_e.set(xlabel="axial strain eps_a [%]", ylabel="void ratio e")
    ax_p.set(xlabel="mean stress p [kPa]", ylabel="deviator stress q [kPa]")
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
    ax_q.legend()
    if title:
        fig.suptitle(title)
    png_path = Path(png_path)
    fig.savefig(png_path, dpi=110)
    plt.close(fig)
    return png_path

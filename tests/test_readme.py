"""README's two set-up commands are exactly what CI runs."""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.skipif(not (ROOT / ".ci" / "run").exists(), reason="needs the source tree")
def test_ci_runs_the_readme_commands():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    block = readme.split("## Set-up: two commands", 1)[1].split("## ", 1)[0]
    commands = re.findall(r"```sh\n(.+?)\n```", block, flags=re.S)
    assert len(commands) == 2
    for cmd in commands:
        assert cmd.strip() in ci.splitlines(), cmd


def _python_blocks(section: str) -> list[str]:
    readme = (ROOT / "README.md").read_text()
    block = readme.split(f"## {section}", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.+?)\n```", block, flags=re.S)


def test_the_api_example_runs(tmp_path, monkeypatch, capsys):
    """README's "Python API" example, run as a notebook would (in a fresh folder with the
    shipped sweeps next to it). It uses DataFrames: it needs the pandas extra."""
    pytest.importorskip("pandas", reason="the README example uses gsh-lab[pandas]")
    blocks = _python_blocks("Python API")
    assert len(blocks) == 1
    (tmp_path / "sweeps").symlink_to(ROOT / "sweeps")
    monkeypatch.chdir(tmp_path)
    exec(compile(blocks[0], "README.md (Python API)", "exec"), {"__name__": "__readme__"})
    out = capsys.readouterr().out
    assert "<Result drained_triaxial (in memory): ok; set I, level hypoplastic" in out
    assert "{'ok': 4, 'breakdown': 2, 'invalid': 0, 'error': 0}" in out
    assert "2 breakdown dense/shear: stopped: yield" in out
    assert (tmp_path / "dense_loose.h5").exists() and (tmp_path / "grid_api.h5").exists()


def _outputs(cmd: str) -> list[str]:
    """The files a README command line writes (explicit -o/--plot/--csv/--json, and the
    default names of plot and export)."""
    words = cmd.split("#")[0].split()
    if len(words) < 2 or words[0] != "gsh-lab":
        return []
    out = [words[i + 1] for i, w in enumerate(words[:-1])
           if w in ("-o", "--output", "--plot", "--csv", "--json", "--critical-plot")]
    if words[1] in ("plot", "export") and not any(w in ("-o", "--output", "--csv")
                                                  for w in words):
        from gsh_lab.cli.plot import default_plot_name

        src = Path(words[2])
        run = words[words.index("--run") + 1] if "--run" in words else None
        run = f"{int(run):04d}" if run else None
        if words[1] == "plot":
            kind = words[words.index("--kind") + 1] if "--kind" in words else "auto"
            x = words[words.index("--x") + 1] if "--x" in words else None
            y = words[words.index("--y") + 1] if "--y" in words else None
            out.append(str(default_plot_name(src, run, kind, x, y)))
        else:
            out.append(str(src.with_name(src.stem + (f"_run{run}" if run else "") + ".csv")))
    return out


def test_readme_commands_run_in_order_do_not_collide():
    """Run top to bottom, no README command line writes a file an earlier one wrote (a
    --resume line continues its own interrupted sweep; --overwrite replaces on purpose)."""
    readme = (ROOT / "README.md").read_text()
    seen: dict[str, str] = {}
    for block in re.findall(r"```sh\n(.+?)\n```", readme, flags=re.S):
        for line in block.splitlines():
            if "--resume" in line or "--overwrite" in line:
                continue
            for target in [t for part in line.split("&&") for t in _outputs(part.strip())]:
                assert target not in seen, f"{line!r} writes {target}, as {seen[target]!r}"
                seen[target] = line
    assert "drained_triaxial.h5" in seen and "stiff.png" in seen and "grid.h5" in seen


def test_readme_run_lines_validate():
    """Every `gsh-lab run` line of README's command blocks whose protocol is shipped is
    accepted by `gsh-lab validate` with the same parameter set, overrides and level (a
    line a new user copies must not fail on its input)."""
    from click.testing import CliRunner

    from gsh_lab.cli import cli
    from gsh_lab.resources import shipped_files

    shipped = shipped_files("protocols")
    readme = (ROOT / "README.md").read_text()
    checked = 0
    for block in re.findall(r"```sh\n(.+?)\n```", readme, flags=re.S):
        for line in block.splitlines():
            for part in line.split("#")[0].split("&&"):
                words = part.split()
                if words[:2] != ["gsh-lab", "run"] or words[2] not in shipped:
                    continue
                args = ["validate", words[2]]
                for opt in ("--params", "--set", "--level"):
                    args += [w for i, w in enumerate(words[:-1]) if w == opt
                             for w in (w, words[i + 1])]
                res = CliRunner().invoke(cli, args)
                assert res.exit_code == 0, f"{line!r}: {res.output}"
                checked += 1
    assert checked >= 5

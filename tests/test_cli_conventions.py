"""CLI conventions: option names, -q, help texts, default names, progress lines."""

from pathlib import Path

import click
import pytest
from click.testing import CliRunner

from gsh_lab.cli import COMMANDS, cli

#: commands that write files (their main output is -o/--output)
WRITERS = ("run", "plot", "export", "sweep", "envelope", "fit", "figures", "bench", "summary")
#: commands whose whole output is what they print (no -q)
PRINTERS = ("validate", "params", "protocols")


def _command(name):
    return cli.get_command(click.Context(cli), name)


def _options(cmd) -> dict[str, click.Option]:
    return {o: p for p in cmd.params if isinstance(p, click.Option) for o in p.opts}


def test_every_command_is_listed_from_the_table_and_loads():
    res = CliRunner().invoke(cli, ["--help"])
    assert res.exit_code == 0
    listing = res.output.split("Commands:")[1].split("Exit codes")[0]
    for name, (_module, _attr, summary) in COMMANDS.items():
        assert f"{name}  " in listing and summary in " ".join(listing.split()), name
        cmd = _command(name)
        assert cmd is not None and cmd.name == name and cmd.short_help == summary
        assert len(summary) <= 80, name


@pytest.mark.parametrize("name", WRITERS)
def test_writers_take_dash_o_output_and_q(name):
    opts = _options(_command(name))
    assert "-o" in opts and "--output" in opts, name
    assert opts["-o"] is opts["--output"]
    assert "-q" in opts and "--quiet" in opts, name
    assert "--output-dir" not in opts


def test_help_texts_render_cleanly():
    """Every command's and subcommand's --help: exit 0, no '%%' (click does not
    %-format help), no unbalanced backquotes or stray escapes."""
    names = [(n,) for n in COMMANDS if n not in ("params", "protocols")]
    names += [("params", "list"), ("params", "show"), ("protocols", "list"),
              ("protocols", "show")]
    for args in names:
        res = CliRunner().invoke(cli, [*args, "--help"])
        assert res.exit_code == 0, (args, res.output)
        assert "%%" not in res.output and "\b" not in res.output, args
        assert res.output.count("`") % 2 == 0, args
    env = CliRunner().invoke(cli, ["envelope", "--help"]).output
    assert "1 % of p" in " ".join(env.split())


def test_plot_default_names_differ_by_kind_and_variables(tmp_path):
    from gsh_lab.cli.plot import default_plot_name

    r = tmp_path / "out.h5"
    names = {default_plot_name(r, None, "auto", None, None),
             default_plot_name(r, None, "stress-path", None, None),
             default_plot_name(r, None, "auto", "stage_time", "T_g"),
             default_plot_name(r, None, "auto", None, "q"),
             default_plot_name(r, "0042", "auto", None, None)}
    assert {p.name for p in names} == {"out.png", "out_stress-path.png",
                                       "out_T_g_vs_stage_time.png", "out_q_vs_time.png",
                                       "out_run0042.png"}


def test_plot_and_export_quiet_and_defaults(tmp_path):
    out = tmp_path / "r.h5"
    runner = CliRunner()
    assert runner.invoke(cli, ["run", "drained_triaxial", "-o", str(out), "-q"]).exit_code == 0
    res = runner.invoke(cli, ["plot", str(out), "--kind", "stress-path", "-q"])
    assert res.exit_code == 0 and res.output == ""
    assert (tmp_path / "r_stress-path.png").exists()
    res = runner.invoke(cli, ["export", str(out)])
    assert res.exit_code == 0 and (tmp_path / "r.csv").exists()
    res = runner.invoke(cli, ["export", str(out), "-q", "-o", str(tmp_path / "s.csv")])
    assert res.exit_code == 0 and res.output == "" and (tmp_path / "s.csv").exists()
    res = runner.invoke(cli, ["export", str(out), "--csv", str(tmp_path / "s.csv")])
    assert res.exit_code == 2 and "pass --overwrite" in res.output  # --csv: the same option


def test_bench_progress_counts_and_refuses_to_overwrite(tmp_path, monkeypatch):
    from gsh_lab import bench

    def fake(kind):
        def run(*args, progress=print, tick=None, **kw):
            for i in range(2):
                tick()
                progress(f"  {kind} item {i}")
            return []
        return run

    for name in ("work_precision", "stability_map", "jacobian_study", "level_chart"):
        monkeypatch.setattr(bench, name, fake(name))
    for name in ("plot_work_precision", "plot_stability_map", "plot_level_chart",
                 "_write_csv_json"):
        monkeypatch.setattr(bench, name, lambda *a, **k: None)
    lines = []
    bench.run_bench(tmp_path, quick=True, progress=lines.append)
    items = [ln for ln in lines if "item" in ln]
    # quick: 5 scenes x 6 methods x 3 rtols + 2 x 3 x 6 + 1 x 1 x 6 + 2 scenes = 134 points
    assert items[0].startswith("[1/134, ") and "elapsed" in items[0]
    assert "left]" in items[0]
    assert items[-1].startswith("[8/134, ")
    (tmp_path / "model_levels.png").write_text("x")
    res = CliRunner().invoke(cli, ["bench", "-o", str(tmp_path), "--quick"])
    assert res.exit_code == 2 and "model_levels.png: exists; pass --overwrite" in res.output


def test_countdown_estimates():
    from gsh_lab.progress import Countdown

    now = [0.0]
    c = Countdown(10, clock=lambda: now[0])
    assert c.tag() == "[0/10, 0 s elapsed]"
    now[0] = 4.0
    c.tick(2)
    assert c.tag() == "[2/10, 4 s elapsed, ~16 s left]"
    c = Countdown(100, at_most=True, clock=lambda: now[0])
    now[0] = 64.0
    c.tick(10)
    assert c.tag() == "[10/at most 100, 60 s elapsed, at most ~9.0 min left]"


def test_fit_prints_its_evaluations(tmp_path, monkeypatch):
    """fit says what it is doing: each model evaluation with a count (of at most
    max_nfev x (1 + parameters) + 2) and an estimate of the time left."""
    from gsh_lab.experiments import fit as fitmod

    calls = {}

    def fake_run_fit(spec, progress=None, dataset=None):
        calls["progress"] = progress
        for n in (1, 2):
            progress(n, {p.name: p.start for p in spec.parameters}, 10.0 / n)
        raise SystemExit(0)

    monkeypatch.setattr(fitmod, "run_fit", fake_run_fit)
    root = Path(__file__).resolve().parent.parent
    res = CliRunner().invoke(cli, ["fit", str(root / "fits" / "karlsruhe_set_I.yaml"), "-o",
                                   str(tmp_path / "f.yaml")])
    lines = [ln for ln in res.output.splitlines() if "evaluation" in ln]
    assert len(lines) == 2 and "evaluation 1: B0 = " in lines[0] and "cost 10" in lines[0]
    assert lines[0].startswith("[1/at most ") and "at most ~" in lines[1]


def test_bench_checks_its_folder_before_running(tmp_path):
    """As figures and export do (check_output_folder): a file in the way or a missing
    parent is exit 2 at once."""
    (tmp_path / "f").write_text("x")
    for target, says in ((tmp_path / "f", "exists and is not a folder"),
                         (tmp_path / "no" / "b", "does not exist")):
        res = CliRunner().invoke(cli, ["bench", "-o", str(target), "--quick"])
        assert res.exit_code == 2 and says in res.output, res.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f"]

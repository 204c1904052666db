from click.testing import CliRunner

from gsh_lab.cli import cli


def test_params_list():
    res = CliRunner().invoke(cli, ["params", "list"])
    assert res.exit_code == 0
    assert [ln.split()[0] for ln in res.output.splitlines()] == ["I", "II", "III",
                                                                 "karlsruhe_fine_sand_cs"]
    # the titles start in one column, however long a set's name
    assert len({ln.index(" Set ") for ln in res.output.splitlines()}) == 1


def test_params_show_values_provenance_and_derived():
    res = CliRunner().invoke(cli, ["params", "show", "I"])
    assert res.exit_code == 0, res.output
    assert "B0" in res.output and "2 GPa" in res.output
    assert "project choice: Anchored at e_min = 0.677" in res.output
    assert "rho_lp/rho_cp = 0.82675" in res.output
    assert "angle of stability [sb12]" in res.output and "37.76 deg" in res.output
    assert "critical states" in res.output


def test_params_show_with_override_and_errors():
    res = CliRunner().invoke(cli, ["params", "show", "I", "--set", "B_over_A=8"])
    assert res.exit_code == 0 and "override" in res.output
    res = CliRunner().invoke(cli, ["params", "show", "IV"])
    assert res.exit_code == 2
    assert "unknown parameter set 'IV'; valid: I, II, III" in res.output

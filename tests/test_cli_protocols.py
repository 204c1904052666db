from click.testing import CliRunner

from gsh_lab.cli import cli


def test_protocols_list_and_show():
    res = CliRunner().invoke(cli, ["protocols", "list"])
    assert res.exit_code == 0
    names = [ln.split()[0] for ln in res.output.splitlines()]
    assert "drained_triaxial" in names and names == sorted(names)
    res = CliRunner().invoke(cli, ["protocols", "show", "drained_triaxial"])
    assert res.exit_code == 0 and "stages:" in res.output
    res = CliRunner().invoke(cli, ["protocols", "show", "nope"])
    assert res.exit_code == 2 and "unknown protocol 'nope'" in res.output


def test_help_documents_exit_codes_and_layout():
    res = CliRunner().invoke(cli, ["--help"])
    assert res.exit_code == 0
    assert "Exit codes" in res.output and "/runs/<sample>/stages/<NN>_<stage>" in res.output

from click.testing import CliRunner

from gsh_lab.cli import cli
from gsh_lab.resources import shipped_files


def test_validate_shipped():
    res = CliRunner().invoke(cli, ["validate", "drained_triaxial"])
    assert res.exit_code == 0, res.output
    assert "drained_triaxial.yaml: ok" in res.output
    assert "model level:   hypoplastic" in res.output
    assert "sample dense: rho/rho_cp 0.9" in res.output


def test_validate_reports_the_first_error(tmp_path):
    text = shipped_files("protocols")["drained_triaxial"].read_text()
    p = tmp_path / "bad.yaml"
    p.write_text(text.replace("rises_to: 25 %", "rises_to: 25 kPa"))
    res = CliRunner().invoke(cli, ["validate", str(p)])
    assert res.exit_code == 2
    assert res.output.strip() == (
        "error: bad.yaml: stages[0].until[0].rises_to: unit 'kPa' is a pressure unit, "
        "expected a strain")


def test_validate_warns_where_the_critical_state_is_unstable(tmp_path):
    text = shipped_files("protocols")["drained_triaxial"].read_text()
    p = tmp_path / "low.yaml"
    p.write_text(text.replace("500 kPa", "100 kPa"))
    res = CliRunner().invoke(cli, ["validate", str(p)])
    assert res.exit_code == 0
    assert "warning:" in res.output and "lies outside (rho_lp, rho_cp)" in res.output


def test_held_stress_stage_needs_a_richer_level(tmp_path):
    text = shipped_files("protocols")["drained_triaxial"].read_text()
    p = tmp_path / "creep.yaml"
    p.write_text(text.replace("axial: {strain_rate: 1e-4 /s}", "axial: {stress: hold}")
                 .replace("until:\n      - {variable: eps_a, rises_to: 25 %}", "duration: 10 s"))
    res = CliRunner().invoke(cli, ["validate", str(p)])
    assert res.exit_code == 0, res.output
    assert "model level:   relaxational" in res.output
    assert "has no driving rate" in res.output
    res = CliRunner().invoke(cli, ["validate", str(p), "--level", "hypoplastic"])
    assert res.exit_code == 2
    assert "creep.yaml: stages[0].control:" in res.output
    assert "the hypoplastic level cannot describe it" in res.output


def test_validate_every_shipped_protocol():
    for name in shipped_files("protocols"):
        res = CliRunner().invoke(cli, ["validate", name])
        assert res.exit_code == 0, (name, res.output)
        assert f"{name}.yaml: ok" in res.output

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


def _with_first_stage(tmp_path, initial: str, first_stage: str):
    text = shipped_files("protocols")["drained_triaxial"].read_text()
    text = text.replace("isotropic: 500 kPa", f"isotropic: {initial}")
    text = text.replace("stages:\n", "stages:\n" + first_stage, 1)
    p = tmp_path / "two_stages.yaml"
    p.write_text(text)
    return CliRunner().invoke(cli, ["validate", str(p)])


def test_the_critical_state_check_reads_the_radial_stress_the_shear_starts_from(tmp_path):
    """A held sigma_r is the one the earlier stages leave, not the initial stress: compressed
    from 100 to 500 kPa first, the shear's critical state is reachable (no warning);
    unloaded from 500 to 100 kPa first, it is not (a warning)."""
    iso = ("  - name: consolidate\n    control:\n      axial: {{stress_rate: {0}}}\n"
           "      radial: {{stress_rate: {0}}}\n    duration: 100 s\n")
    up = _with_first_stage(tmp_path, "100 kPa", iso.format("4 kPa/s"))
    assert up.exit_code == 0, up.output
    assert "lies outside (rho_lp, rho_cp)" not in up.output
    down = _with_first_stage(tmp_path, "500 kPa", iso.format("-4 kPa/s"))
    assert down.exit_code == 0, down.output
    assert "shear), sample 'dense'" in down.output
    assert "sigma_r = 100 kPa lies outside (rho_lp, rho_cp)" in down.output
    ended = _with_first_stage(tmp_path, "500 kPa", iso.format("-4 kPa/s").replace(
        "duration: 100 s", "until:\n      - {variable: p, falls_to: 100 kPa}"))
    assert ended.exit_code == 0, ended.output  # ended by a condition: known from the run only
    assert "lies outside (rho_lp, rho_cp)" not in ended.output


def test_the_critical_state_check_is_silent_where_the_radial_stress_moves_first(tmp_path):
    """After a stage at a radial strain rate the held sigma_r is known only from the run."""
    moving = ("  - name: squeeze\n    control:\n      axial: {strain_rate: 1e-5 /s}\n"
              "      radial: {strain_rate: 1e-5 /s}\n    duration: 10 s\n")
    res = _with_first_stage(tmp_path, "100 kPa", moving)
    assert res.exit_code == 0, res.output
    assert "lies outside (rho_lp, rho_cp)" not in res.output

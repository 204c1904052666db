"""Protocol parsing: typed objects out, one-line located errors for bad input."""

import pytest

from gsh_lab.errors import InputError
from gsh_lab.protocol.parse import load_protocol, parse_protocol_text

GOOD = """\
name: t
material: {parameter_set: I, overrides: {B0: 2 GPa}}
samples:
  a:
    density: {void_ratio: 0.8}
    stress: {axial: 600 kPa, radial: 500 kPa}
  b:
    density: {relative_density: 70 %}
    stress: {isotropic: 0.5 MPa}
stages:
  - name: shear
    control:
      axial: {strain_rate: 6 %/min}
      radial: {stress: hold}
    until:
      - {variable: eps_a, rises_to: 10 %}
      - {variable: q, falls_to: 1 kPa}
    output: {every: 10 s}
  - name: unload
    control: {xx: {stress: hold}, yy: {stress_rate: -1 kPa/s}, zz: {strain_rate: -1e-4 /s}}
    duration: 100 s
"""


def test_good_protocol_is_typed_and_in_si():
    p = parse_protocol_text(GOOD, "t.yaml")
    a, b = p.samples
    assert a.stress == (5e5, 5e5, 6e5) and b.stress == (5e5, 5e5, 5e5)
    assert b.density.kind == "relative_density" and b.density.value == pytest.approx(0.7)
    s0, s1 = p.stages
    assert s0.controls[2].kind == "strain_rate" and s0.controls[2].value == pytest.approx(1e-3)
    assert s0.controls[0].kind == "stress" and s0.controls[0].value is None
    assert [c.kind for c in s0.until] == ["rises_to", "falls_to"]
    assert s0.until[1].value == 1e3 and s0.output.every == 10.0
    assert s1.controls[1].value == -1e3 and s1.duration == 100.0
    assert p.material.overrides == {"B0": "2 GPa"}
    assert p.solver.rtol == 1e-6


def _error(text: str) -> str:
    with pytest.raises(InputError) as err:
        parse_protocol_text(text, "protocol.yaml")
    msg = str(err.value)
    assert "\n" not in msg
    return msg


@pytest.mark.parametrize(
    "old, new, expected",
    [
        ("radial: {stress: hold}", "radial: {stress: 500 kpa}",
         "protocol.yaml: stages[0].control.radial.stress: unknown unit 'kpa' (did you mean 'kPa'?)"),
        ("output: {every: 10 s}", "outptu: {every: 10 s}",
         "protocol.yaml: stages[0].outptu: unknown key 'outptu' (did you mean 'output'?)"),
        ("stress: {isotropic: 0.5 MPa}", "stress: {isotropic: -0.5 MPa}",
         "protocol.yaml: samples.b.stress.isotropic: stress must be positive (compression)"),
        ("{variable: q, falls_to: 1 kPa}", "{variable: qq, falls_to: 1 kPa}",
         "protocol.yaml: stages[0].until[1].variable: unknown variable 'qq' (did you mean 'q'?)"),
        ("{variable: eps_a, rises_to: 10 %}", "{variable: eps_a, rises_to: 10 kPa}",
         "protocol.yaml: stages[0].until[0].rises_to: unit 'kPa' is a pressure unit"),
        ("axial: {strain_rate: 6 %/min}", "axial: {strain_rate: 6 %/min, stress: hold}",
         "protocol.yaml: stages[0].control.axial: give exactly one of"),
        ("radial: {stress: hold}", "xx: {stress: hold}",
         "protocol.yaml: stages[0].control: component yy has no control"),
        ("    duration: 100 s\n", "",
         "protocol.yaml: stages[1]: a stage needs a 'duration' or an 'until' condition"),
        ("density: {void_ratio: 0.8}", "density: {void_ratio: 0.8, density_ratio: 0.9}",
         "protocol.yaml: samples.a.density: give exactly one of"),
        ("name: unload", "name: shear", "protocol.yaml: stages[1].name: duplicate stage name"),
        ("  b:\n", "  a:\n", "protocol.yaml: line 7: duplicate key 'a'"),
        ("material:", "materials:", "protocol.yaml: materials: unknown key 'materials' (did you mean 'material'?)"),
    ],
)
def test_bad_input_is_located(old, new, expected):
    assert old in GOOD
    assert _error(GOOD.replace(old, new, 1)).startswith(expected)


def test_yaml_syntax_error_names_the_line():
    assert _error("name: [unclosed\n").startswith("protocol.yaml: line ")


def test_shipped_protocol_by_name_and_by_path():
    by_name = load_protocol("drained_triaxial")
    assert by_name.source == "drained_triaxial.yaml"
    assert [s.name for s in by_name.samples] == ["dense", "loose"]


def test_missing_file():
    with pytest.raises(InputError, match="no such file, and not a shipped protocol"):
        load_protocol("does/not/exist.yaml")


def test_a_missing_file_names_the_shipped_protocol_first():
    """The error line is capped at 300 characters: the likely shipped name comes first (a
    typo, or a shipped file's path given outside the repository), not a list cut short."""
    for given in ("elsewhere/protocols/drained_triaxial.yaml", "drained_triaxal"):
        with pytest.raises(InputError, match="did you mean the shipped protocol "
                                             "'drained_triaxial'"):
            load_protocol(given)
    with pytest.raises(InputError, match="'gsh-lab protocols list' shows the shipped ones"):
        load_protocol("does/not/exist.yaml")

"""Reading measured curves: the shipped Karlsruhe file, a mapped plain CSV, bad files."""

import math

import numpy as np
import pytest
from click.testing import CliRunner

from gsh_lab.cli import cli
from gsh_lab.errors import InputError
from gsh_lab.experiments.data import (
    parse_column_mapping,
    read_dataset,
    read_mapped_csv,
    shipped_data,
    to_model_convention,
)

KARLSRUHE = "karlsruhe_fine_sand_drained"


@pytest.fixture(scope="module")
def karlsruhe():
    return read_dataset(KARLSRUHE)


def test_shipped_file_is_found_with_its_licence(karlsruhe):
    path = shipped_data()[KARLSRUHE]
    assert path.name == "karlsruhe_fine_sand_drained.csv"
    assert (path.parent / "README.md").exists()
    assert (path.parent / "karlsruhe_fine_sand_drained.README.md").exists()
    assert karlsruhe.info["license"] == "CC-BY-4.0"
    assert karlsruhe.info["material_name"] == "Karlsruhe fine sand"
    assert "CC-BY-4.0" in (path.parent / "README.md").read_text()


def test_counts_and_initial_states(karlsruhe):
    assert len(karlsruhe.tests) == 15
    assert karlsruhe.ids[:3] == ["TMD2", "TMD3", "TMD4"]
    assert all(t.n_points == 201 for t in karlsruhe.tests)
    t = karlsruhe.test("TMD2")
    assert t.sigma_r0 == pytest.approx(100.2e3, rel=1e-12)  # kPa -> Pa
    assert t.sigma_a0 == pytest.approx(100.0e3, rel=1e-12)
    assert t.void_ratio0 == pytest.approx(0.9753)
    assert t.relative_density0 == pytest.approx(0.209)  # % -> fraction
    assert karlsruhe.index_properties["e_min"] == (0.677, "-")
    assert karlsruhe.index_properties["e_max"] == (1.054, "-")
    # every test: sigma_r0 near 100, 200 or 300 kPa
    for test in karlsruhe.tests:
        assert min(abs(test.sigma_r0 - s) for s in (100e3, 200e3, 300e3)) < 3e3


def test_units_and_strain_measure(karlsruhe):
    t = karlsruhe.test("TMD2")
    # 0 to 20 % engineering strain in 0.1 % steps, converted to log strain -ln(1 - eps)
    assert t.eps_a_source[-1] == pytest.approx(0.20)
    assert np.allclose(np.diff(t.eps_a_source), 0.001, atol=1e-12)
    assert t.eps_a[-1] == pytest.approx(-math.log(0.8), rel=1e-12)
    assert t.eps_v[1] == pytest.approx(-math.log1p(-0.000643), rel=1e-12)
    # row "TMD2,1,0.5234,99.95,206.51": stresses in Pa, q = sigma_v - sigma_r
    i = int(np.argmin(np.abs(t.eps_a_source - 0.01)))
    assert t.sigma_r[i] == pytest.approx(99.95e3)
    assert t.q[i] == pytest.approx(206.51e3 - 99.95e3)
    assert t.p[i] == pytest.approx((206.51e3 + 2 * 99.95e3) / 3)


def test_sign_convention_against_physical_facts(karlsruhe):
    for t in karlsruhe.tests:
        # compression: the axial stress exceeds the cell pressure, strains grow positive
        assert np.all(t.q[1:] > 0) and np.all(t.p > 0) and np.all(np.diff(t.eps_a) > 0)
        # drained test at constant cell pressure: sigma_r stays near sigma_r0 (it drifts
        # by up to 3.1 % in this file, TMD12)
        assert np.all(np.abs(t.sigma_r / t.sigma_r0 - 1) < 0.05)
        # every sample first contracts (eps_v > 0 is contraction)
        assert t.eps_v[5] > 0
    dense, loose = karlsruhe.test("TMD24"), karlsruhe.test("TMD2")  # e_0 = 0.697 / 0.975
    assert dense.eps_v[-1] < -0.05  # the dense sample dilates by more than 5 %
    assert loose.eps_v[-1] > 0  # the loose one ends contracted
    assert np.argmax(dense.q) < len(dense.q) - 20  # the dense one peaks, then softens
    # at 20 % the stress ratio is near the critical M = 6 sin(phi_c)/(3 - sin(phi_c)) of the
    # file's phi_c = 33.1 deg: within 4 % for the loose tests (at the critical state), within
    # 15 % for all (the denser ones still soften towards it)
    s = math.sin(math.radians(karlsruhe.index_properties["phi_c"][0]))
    M = 6 * s / (3 - s)
    for t in karlsruhe.tests:
        assert abs(t.stress_ratio[-1] / M - 1) < (0.04 if t.void_ratio0 > 0.95 else 0.15)


def test_model_convention_conversion_in_one_place():
    ea, ev, sa, sr = to_model_convention([-0.1], [0.02], [-300e3], [-100e3], "tension_positive",
                                         "engineering")
    assert ea[0] == pytest.approx(-math.log(0.9))
    assert ev[0] == pytest.approx(-math.log(1.02))
    assert (sa[0], sr[0]) == (300e3, 100e3)
    ea, *_ = to_model_convention([0.1], [0.0], [1.0], [1.0], "compression_positive",
                                 "logarithmic")
    assert ea[0] == 0.1


def _write(tmp_path, text, name="d.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_mapped_plain_csv(tmp_path):
    csv_text = (
        "test,axial strain,vol strain,dev\n"
        "A,0,0,0\nA,-1,0.2,-50\nA,-2,0.1,-80\n"
        "B,0,0,0\nB,-1,-0.3,-90\n"
    )
    mapping = parse_column_mapping({
        "test_id": "test",
        "eps_a": {"column": "axial strain", "unit": "%"},
        "eps_v": {"column": "vol strain", "unit": "%"},
        "q": {"column": "dev", "unit": "kPa"},
        "sigma_r0": "100 kPa", "void_ratio0": 0.8,
        "sign": "tension_positive", "strain_measure": "logarithmic",
    }, "map.yaml")
    ds = read_mapped_csv(_write(tmp_path, csv_text), mapping)
    assert ds.ids == ["A", "B"]
    a = ds.test("A")
    assert np.allclose(a.eps_a, [0, 0.01, 0.02]) and np.allclose(a.q, [0, 50e3, 80e3])
    assert np.allclose(a.eps_v, [0, -0.002, -0.001])  # tension-positive +0.2 % is dilation
    assert a.sigma_r0 == 100e3 and np.allclose(a.sigma_r, 100e3) and a.void_ratio0 == 0.8
    assert np.allclose(a.p, 100e3 + a.q / 3)
    # sigma_r0 given in the declared (tension-positive) convention: the same test
    mapping2 = parse_column_mapping({
        "test_id": "test",
        "eps_a": {"column": "axial strain", "unit": "%"},
        "eps_v": {"column": "vol strain", "unit": "%"},
        "q": {"column": "dev", "unit": "kPa"},
        "sigma_r0": "-100 kPa", "void_ratio0": 0.8,
        "sign": "tension_positive", "strain_measure": "logarithmic",
    }, "map.yaml")
    a2 = read_mapped_csv(_write(tmp_path, csv_text), mapping2).test("A")
    assert a2.sigma_r0 == 100e3 and np.allclose(a2.sigma_r, 100e3)
    assert np.allclose(a2.p, a.p)


def _one_line_error(func, *args):
    with pytest.raises(InputError) as info:
        func(*args)
    msg = str(info.value)
    assert "\n" not in msg
    return msg


def _karlsruhe_text():
    return shipped_data()[KARLSRUHE].read_text()


def test_bad_cell_names_file_row_and_column(tmp_path):
    text = _karlsruhe_text().replace("TMD2,0.1,0.0643,100.13,126.35", "TMD2,0.1,abc,100.13,126.35")
    lineno = next(i for i, line in enumerate(text.splitlines(), 1) if "abc" in line)
    path = _write(tmp_path, text)
    msg = _one_line_error(read_dataset, path)
    assert msg == f"{path}: row {lineno}, column 'eps_v[%]': not a number: 'abc'"


@pytest.mark.parametrize("change, expected", [
    (("TMD3,,triaxial", "TMD2,,triaxial"), "test 'TMD2' listed twice"),
    (("TMD2,0.2,0.1235", "TMD99,0.2,0.1235"), "test 'TMD99' is not in TEST_PROGRAMME"),
    (("TMD2,0.3,0.2098,100.09,155.68", "TMD2,0.05,0.2098,100.09,155.68"),
     "axial strain must increase"),
    (("TMD2,0.4,0.2792,99.99,165.93\n", ""), "n_points is 201 but TEST_DATA has 200 rows"),
    (("eps_a[%],eps_v[%],sigma_r[kPa]", "eps_a[%],eps_v[%],sigma_r[kN]"),
     "unit [kN] of column 'sigma_r[kN]' is not a pressure unit"),
    (("# ===== [6] TEST_DATA =====", "# ===== [6] RECORDS ====="), "missing section TEST_DATA"),
    (("TMD2,1,0.5234,99.95,206.51", "TMD2,1,0.5234,99.95"), "4 cells, the header of section"),
])
def test_bad_database_files(tmp_path, change, expected):
    text = _karlsruhe_text()
    assert change[0] in text
    msg = _one_line_error(read_dataset, _write(tmp_path, text.replace(change[0], change[1], 1)))
    assert expected in msg and str(tmp_path) in msg


def test_plain_csv_without_mapping_is_refused(tmp_path):
    msg = _one_line_error(read_dataset, _write(tmp_path, "a,b\n1,2\n"))
    assert "not a Sand Triaxial Test Database file" in msg


def test_bad_mapping_and_mapped_rows(tmp_path):
    msg = _one_line_error(parse_column_mapping, {"eps_a": {"column": "x", "unit": "%"},
                                                 "q": {"column": "q", "unit": "kpa"}}, "m.yaml")
    assert msg.startswith("m.yaml: q.unit: unit 'kpa' is not a pressure unit")
    mapping = parse_column_mapping({"eps_a": {"column": "x", "unit": "%"},
                                    "q": {"column": "q", "unit": "kPa"},
                                    "sigma_r0": "100 kPa", "void_ratio0": 0.8}, "m.yaml")
    path = _write(tmp_path, "x,q\n0,0\n1,\n")
    assert _one_line_error(read_mapped_csv, path, mapping) == (
        f"{path}: row 3, column 'q': empty cell (not available) where a value is needed")


def test_cli_bad_csv_one_line_exit_2(tmp_path):
    text = _karlsruhe_text().replace("TMD2,0.1,0.0643", "TMD2,zero,0.0643")
    path = _write(tmp_path, text)
    out = tmp_path / "p.yaml"
    res = CliRunner().invoke(cli, ["compare", "--make-protocol", str(path), "-o", str(out)])
    assert res.exit_code == 2
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {path}: row ")
    assert "column 'eps_a[%]': not a number: 'zero'" in lines[0]
    assert not out.exists()

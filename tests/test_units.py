import pytest

from gsh_lab.errors import InputError
from gsh_lab.units import format_quantity, parse_quantity


@pytest.mark.parametrize(
    "text, dim, expected",
    [
        ("500 kPa", "pressure", 5e5),
        ("2 GPa", "pressure", 2e9),
        ("1.5GPa", "pressure", 1.5e9),
        ("0.22 GPa", "pressure", 2.2e8),
        ("12 Pa", "pressure", 12.0),
        ("25 %", "strain", 0.25),
        (0.25, "strain", 0.25),
        ("1e-4 /s", "rate", 1e-4),
        ("-5e-5 /s", "rate", -5e-5),
        ("6 %/min", "rate", 1e-3),
        ("2 min", "time", 120.0),
        ("5/3", "dimensionless", 5 / 3),
        ("1e-6", "dimensionless", 1e-6),
        (3, "dimensionless", 3.0),
    ],
)
def test_parse(text, dim, expected):
    assert parse_quantity(text, dim) == pytest.approx(expected, rel=1e-15)


@pytest.mark.parametrize(
    "text, dim, fragment",
    [
        ("500 kpa", "pressure", "unknown unit 'kpa' (did you mean 'kPa'?)"),
        (500, "pressure", "missing unit"),
        ("500", "pressure", "missing unit"),
        ("25 %", "pressure", "is a strain unit"),
        ("1e-4 s", "rate", "is a time unit"),
        ("fast", "rate", "cannot read 'fast'"),
        (True, "strain", "expected a strain"),
        ("1/0", "dimensionless", "division by zero"),
    ],
)
def test_bad_units_say_what_and_where(text, dim, fragment):
    with pytest.raises(InputError) as err:
        parse_quantity(text, dim, path="stages[0].control.radial.stress")
    assert fragment in str(err.value)
    assert str(err.value).startswith("stages[0].control.radial.stress: ")


def test_format_round_numbers():
    assert format_quantity(5e5, "pressure") == "500 kPa"
    assert format_quantity(0.25, "strain") == "25 %"

"""Quantities with units, as written in protocols and parameter files.

A quantity is written ``<number> <unit>`` (the space is optional):
``500 kPa``, ``2 GPa``, ``25 %``, ``1e-4 /s``, ``0.5 %/min``, ``30 min``,
``200 kN/m^2``, ``3 bar``, ``50 psi``, ``2 d``. Units are case-sensitive
(``kpa`` is refused, ``kPa`` is not), so a typo is caught instead of guessed;
the error suggests a known unit only where it means the same up to case, or
where the typed unit's own size (read from its prefix and base, e.g. ``kpsi`` =
1000 psi) is within a factor of 10 of the suggestion's -- never ``kPa`` for
``kbar`` (a factor 1e5). Every value is converted to SI once, here: pressures to
Pa, times to s, rates to 1/s, strains to a plain fraction.

Dimensions
----------
``pressure``       Pa, kPa, MPa, GPa; N/m^2, kN/m^2, MN/m^2 (also written
                   ``kN m^-2``, ``kN/m²``); bar, kbar; psi, ksi (lbf/in^2);
                   atm (101325 Pa)
``time``           s, ms, min, h, d
``rate``           /s, 1/s, /min, 1/min, /h, 1/h, /d, 1/d, %/s, %/min, %/h, %/d
                   (a strain rate)
``strain``         a plain number (fraction) or %
``dimensionless``  a plain number, or a fraction like ``5/3``
``density``        kg/m^3, g/cm^3, t/m^3  (a mass density)

A stress rate is a pressure over a time (``1 kPa/s``, ``5 kN/m^2/min``, ``2 bar/h``;
read by the protocol parser with these tables). Plain numbers are accepted only for
``strain`` and ``dimensionless``; a stress or a rate without a unit is an error, not
an assumption.
"""

from __future__ import annotations

import math
import re
from difflib import SequenceMatcher

from gsh_lab.errors import InputError

#: pound-force per square inch [Pa]: 4.4482216152605 N / (0.0254 m)^2 (exact by definition)
PSI = 4.4482216152605 / 0.0254**2
_MINUTE, _HOUR, _DAY = 60.0, 3600.0, 86400.0

UNITS: dict[str, dict[str, float]] = {
    "pressure": {
        "Pa": 1.0, "kPa": 1e3, "MPa": 1e6, "GPa": 1e9,
        "N/m^2": 1.0, "kN/m^2": 1e3, "MN/m^2": 1e6,
        "N m^-2": 1.0, "kN m^-2": 1e3, "MN m^-2": 1e6,
        "bar": 1e5, "kbar": 1e8,
        "psi": PSI, "ksi": 1e3 * PSI,
        "atm": 101325.0,
    },
    "time": {"s": 1.0, "ms": 1e-3, "min": _MINUTE, "h": _HOUR, "d": _DAY},
    "rate": {
        "/s": 1.0, "1/s": 1.0,
        "/min": 1.0 / _MINUTE, "1/min": 1.0 / _MINUTE,
        "/h": 1.0 / _HOUR, "1/h": 1.0 / _HOUR,
        "/d": 1.0 / _DAY, "1/d": 1.0 / _DAY,
        "%/s": 1e-2, "%/min": 1e-2 / _MINUTE, "%/h": 1e-2 / _HOUR, "%/d": 1e-2 / _DAY,
    },
    "strain": {"": 1.0, "%": 1e-2},
    "dimensionless": {"": 1.0},
    "density": {"kg/m^3": 1.0, "g/cm^3": 1e3, "t/m^3": 1e3},
}

#: the SI unit each dimension is stored in (for display and HDF5 attributes)
SI_UNIT = {"pressure": "Pa", "time": "s", "rate": "1/s", "strain": "1", "dimensionless": "1",
           "density": "kg/m^3"}

_NUMBER = r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?"
_QUANTITY = re.compile(rf"^\s*({_NUMBER})\s*(.*?)\s*$")
_FRACTION = re.compile(rf"^\s*({_NUMBER})\s*/\s*({_NUMBER})\s*$")


def parse_quantity(value: object, dimension: str, path: str | None = None) -> float:
    """Convert a protocol or parameter value to a float in SI units.

    Parameters
    ----------
    value
        A number or a string ``"<number> <unit>"``.
    dimension
        One of the keys of :data:`UNITS`.
    path
        Key path used in the error message (for example ``stages[0].control.axial``).

    Raises
    ------
    InputError
        Unknown unit, missing unit, wrong dimension or not a number.
    """
    units = UNITS[dimension]
    if isinstance(value, bool):
        raise InputError(f"expected a {_describe(dimension)}, got {value!r}", path=path)
    if isinstance(value, (int, float)):
        if "" not in units:
            raise InputError(
                f"missing unit: expected a {_describe(dimension)} such as '{_example(dimension)}'",
                path=path,
            )
        try:
            return _finite(float(value), value, path)
        except OverflowError:  # an integer beyond any float
            raise InputError(f"{str(value)[:20]}... is not a finite number", path=path) from None
    if not isinstance(value, str):
        raise InputError(f"expected a {_describe(dimension)}, got {value!r}", path=path)
    if dimension == "dimensionless":
        m = _FRACTION.match(value)
        if m:
            den = float(m.group(2))
            if den == 0.0:
                raise InputError(f"division by zero in {value!r}", path=path)
            return _finite(float(m.group(1)) / den, value, path)
    m = _QUANTITY.match(value)
    if not m:
        raise InputError(
            f"cannot read {value!r} as a {_describe(dimension)} "
            f"(write e.g. '{_example(dimension)}')",
            path=path,
        )
    number, unit = float(m.group(1)), _normalise(m.group(2))
    if unit in units:
        return _finite(number * units[unit], value, path)
    if unit == "":
        raise InputError(
            f"missing unit in {value!r}: expected a {_describe(dimension)} "
            f"such as '{_example(dimension)}'",
            path=path,
        )
    for other, table in UNITS.items():
        if other != dimension and unit in table and unit != "":
            raise InputError(
                f"unit '{unit}' is a {other} unit, expected a {_describe(dimension)}", path=path
            )
    hint = suggest_unit(unit, dimension)
    hint_text = f" (did you mean '{hint}'?)" if hint else ""
    known = ", ".join(u for u in units if u)
    raise InputError(f"unknown unit '{unit}'{hint_text}; known: {known}", path=path)


def parse_stress_rate(value: object, path: str | None = None) -> float:
    """A stress rate [Pa/s]: a pressure over a time, ``'1 kPa/s'``, ``'5 kN/m^2/min'``,
    ``'2 bar/h'`` (the last ``/`` splits the two, each read with :func:`parse_quantity`)."""
    if isinstance(value, str) and "/" in value:
        head, _, tail = value.rpartition("/")
        seconds = parse_quantity("1 " + tail.strip(), "time", path)
        return parse_quantity(head.strip(), "pressure", path) / seconds
    raise InputError(f"expected a stress rate such as '1 kPa/s', got {value!r}", path=path)


def _normalise(unit: str) -> str:
    """The spellings that mean exactly a known unit: ``m²`` is ``m^2``, ``m⁻²`` is ``m^-2``."""
    return unit.replace("²", "^2").replace("⁻", "^-").replace("^-^2", "^-2")


#: SI prefixes, case-sensitive (``m`` milli, ``M`` mega); ``K`` is a common misspelling of k
_PREFIXES = {"n": 1e-9, "u": 1e-6, "µ": 1e-6, "m": 1e-3, "c": 1e-2, "d": 1e-1, "da": 1e1,
             "h": 1e2, "k": 1e3, "K": 1e3, "M": 1e6, "G": 1e9, "T": 1e12}
#: unit bases (compared ignoring case) and their size in SI, per dimension
_BASES = {
    "pressure": {"pa": 1.0, "n/m^2": 1.0, "n/m2": 1.0, "nm^-2": 1.0, "bar": 1e5, "psi": PSI,
                 "atm": 101325.0, "at": 98066.5, "torr": 101325.0 / 760.0},
    "time": {"s": 1.0, "sec": 1.0, "secs": 1.0, "second": 1.0, "seconds": 1.0,
             "min": _MINUTE, "mins": _MINUTE, "minute": _MINUTE, "minutes": _MINUTE,
             "h": _HOUR, "hr": _HOUR, "hrs": _HOUR, "hour": _HOUR, "hours": _HOUR,
             "d": _DAY, "day": _DAY, "days": _DAY},
}


def _size_of(unit: str, dimension: str) -> float | None:
    """The SI size of a unit that is not in :data:`UNITS`, read from its prefix and base
    (``kpsi`` -> 1000 psi, ``hr`` -> 3600 s, ``%/hr`` -> 0.01/3600 /s); None if unknown."""
    text = unit.replace(" ", "")
    if dimension == "rate":
        scale = 1.0
        if text.startswith("%"):
            scale, text = 1e-2, text[1:]
        if text.startswith("1/"):
            text = text[1:]
        if not text.startswith("/"):
            return None
        per = _size_of(text[1:], "time")
        return scale / per if per else None
    bases = _BASES.get(dimension)
    if bases is None:
        return None
    if text.lower() in bases:
        return bases[text.lower()]
    for prefix, factor in sorted(_PREFIXES.items(), key=lambda kv: -len(kv[0])):
        rest = text[len(prefix):]
        if text.startswith(prefix) and rest and rest.lower() in bases:
            return factor * bases[rest.lower()]
    return None


def suggest_unit(unit: str, dimension: str) -> str | None:
    """A known unit of ``dimension`` that the unknown ``unit`` probably means, or None.

    Suggested: a unit spelled the same up to case and spaces (``kpa`` -> ``kPa``); else
    a similar spelling whose size is within a factor of 10 of the typed unit's own size
    (:func:`_size_of`: ``kpsi`` -> ``ksi``, ``hr`` -> ``h``), or, where that size cannot
    be read, a one-letter typo (``kPaa`` -> ``kPa``). Never a unit a factor of 10 or
    more away (``mbar`` gets no suggestion: ``bar`` is 1000 times larger).
    """
    table = {u: f for u, f in UNITS.get(dimension, {}).items() if u}

    def squash(s: str) -> str:
        return s.replace(" ", "").lower()

    same = [u for u in table if squash(u) == squash(unit)]
    if len(same) >= 1 and len({table[u] for u in same}) == 1:
        return same[0]
    size = _size_of(unit, dimension)
    best, best_key = None, None
    for u, factor in table.items():
        similar = SequenceMatcher(None, squash(unit), squash(u)).ratio()
        if size is not None:
            ratio = max(size, factor) / min(size, factor) if size > 0 and factor > 0 else math.inf
            if ratio >= 10.0 or similar < 0.4:
                continue
            key = (ratio, -similar)
        else:
            if similar < 0.8:
                continue
            key = (1.0, -similar)
        if best_key is None or key < best_key:
            best, best_key = u, key
    return best


def _finite(x: float, raw, path) -> float:
    if not math.isfinite(x):
        raise InputError(f"{raw!r} is not a finite number", path=path)
    return x


def _describe(dimension: str) -> str:
    return {
        "pressure": "pressure",
        "time": "time",
        "rate": "strain rate",
        "strain": "strain",
        "dimensionless": "dimensionless number",
        "density": "mass density",
    }[dimension]


def _example(dimension: str) -> str:
    return {
        "pressure": "500 kPa",
        "time": "100 s",
        "rate": "1e-4 /s",
        "strain": "25 %",
        "dimensionless": "0.15",
        "density": "2650 kg/m^3",
    }[dimension]


def format_quantity(value: float, dimension: str) -> str:
    """Human-readable rendering of an SI value (for listings, not for parsing back)."""
    if dimension == "pressure":
        for unit, scale in (("GPa", 1e9), ("MPa", 1e6), ("kPa", 1e3)):
            if abs(value) >= scale:
                return f"{value / scale:.6g} {unit}"
        return f"{value:.6g} Pa"
    if dimension == "strain":
        return f"{value * 100:.6g} %"
    if dimension == "rate":
        return f"{value:.6g} /s"
    if dimension == "time":
        return f"{value:.6g} s"
    if dimension == "density":
        return f"{value:.6g} kg/m^3"
    return f"{value:.6g}"

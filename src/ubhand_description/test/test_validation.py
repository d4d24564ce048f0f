"""Schema validation refuses what it must and says why."""
import math

import pytest

from ubhand_description.core.validation import ConfigError, Field, validate

SCHEMA = {
    "gain": Field("float", positive=True, doc="[N m/rad]"),
    "count": Field("int", default=3, low=1, high=10),
    "mode": Field("str", default="a", choices=("a", "b")),
    "flag": Field("bool", default=False),
    "values": Field("float_list", default=[0.0, 0.0], length=2),
}


def test_defaults_fill_in_and_ints_pass_as_floats():
    assert validate("t", {"gain": 2}, SCHEMA) == {"gain": 2.0, "count": 3, "mode": "a",
                                                   "flag": False, "values": [0.0, 0.0]}


@pytest.mark.parametrize("data, message", [
    ({}, "required key 'gain' is missing"),
    ({"gain": 1.0, "gian": 1.0}, "unknown key.*'gian'"),
    ({"gain": 0.0}, "'gain' = 0.0 is out of range; expected float > 0"),
    ({"gain": math.nan}, "not finite"),
    ({"gain": True}, "has type bool"),
    ({"gain": 1.0, "count": 2.5}, "not an integer"),
    ({"gain": 1.0, "count": 11}, "out of range"),
    ({"gain": 1.0, "mode": "c"}, "not allowed"),
    ({"gain": 1.0, "flag": "yes"}, "not a boolean"),
    ({"gain": 1.0, "values": [1.0]}, "has 1 elements"),
    ({"gain": 1.0, "values": [1.0, "x"]}, r"'values\[1\]' = 'x' has type str"),
])
def test_bad_values_are_refused_by_name(data, message):
    with pytest.raises(ConfigError, match=message):
        validate("source.yaml", data, SCHEMA)


def test_the_source_is_named():
    with pytest.raises(ConfigError, match=r"^my_file.yaml: "):
        validate("my_file.yaml", {"gain": -1.0}, SCHEMA)

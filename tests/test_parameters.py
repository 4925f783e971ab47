import dataclasses
import math

import pytest

from rrp_arm.arm.parameters import Q_LOWER, Q_UPPER, ArmParameters, rod_mass
from rrp_arm.exceptions import ConfigError, ParameterError
from rrp_arm.study.config import from_dict


def test_rod_masses_match_the_report(params):
    # The report, section 2: m1 = 0.5513, m2 = 0.2068, m3 = 0.8270 kg (4 decimals).
    assert params.m1 == pytest.approx(0.5513, abs=5e-5)
    assert params.m2 == pytest.approx(0.2068, abs=5e-5)
    assert params.m3 == pytest.approx(0.8270, abs=5e-5)


def test_rod_mass_formula():
    assert rod_mass(2.0, 0.1, 1000.0) == pytest.approx(1000.0 * 2.0 * math.pi * 0.01 / 4, rel=1e-15)


def test_defaults(params):
    assert params.as_dict() == {
        "l1": 0.40,
        "l2": 0.15,
        "l": 0.60,
        "l4": 0.10,
        "d": 0.015,
        "rho": 7800.0,
        "M": 0.5,
        "g": 9.81,
        "effort_limit": [1.0, 8.0, 30.0],
        "velocity_limit": [3.0, 3.0, 1.0],
        "damping": [0.0, 0.0, 0.0],
        "friction": [0.0, 0.0, 0.0],
    }


def test_frozen(params):
    with pytest.raises(dataclasses.FrozenInstanceError):
        params.l1 = 1.0


def test_joint_limits_are_read_only():
    assert Q_LOWER.tolist() == [-math.pi, -math.pi / 2, 0.0]
    assert Q_UPPER.tolist() == [math.pi, math.pi / 2, 0.5]
    with pytest.raises(ValueError):
        Q_LOWER[0] = 0.0


@pytest.mark.parametrize(
    ("field", "value", "expected"),
    [
        ("l1", -0.4, "invalid parameter l1=-0.4: expected a length > 0 [m]"),
        ("l2", 0.0, "invalid parameter l2=0.0: expected a length > 0 [m]"),
        ("l", math.nan, "invalid parameter l=nan: expected a finite number"),
        ("d", -1.0, "invalid parameter d=-1.0: expected a diameter > 0 [m]"),
        ("rho", 0, "invalid parameter rho=0.0: expected a density > 0 [kg/m³]"),
        ("M", -0.1, "invalid parameter M=-0.1: expected a payload mass in [0, 1e+06] [kg]"),
        ("g", math.inf, "invalid parameter g=inf: expected a finite number"),
        ("l4", 0.7, "invalid parameter l4=0.7: expected a tip offset in [0, l=0.6] [m]"),
        ("l4", -0.01, "invalid parameter l4=-0.01: expected a tip offset in [0, l=0.6] [m]"),
        ("l1", "0.4", "invalid parameter l1='0.4': expected a real number"),
        ("M", True, "invalid parameter M=True: expected a real number"),
    ],
)
def test_invalid_values_name_the_field_and_the_value(field, value, expected):
    with pytest.raises(ParameterError) as info:
        ArmParameters(**{field: value})
    assert str(info.value) == expected
    assert info.value.field == field


def test_zero_payload_and_zero_gravity_are_allowed():
    p = ArmParameters(M=0.0, g=0.0)
    assert p.M == 0.0
    assert p.g == 0.0


def test_replace_validates_and_rejects_unknown_fields(params):
    assert params.replace(M=0.6).M == 0.6
    assert params.M == 0.5
    with pytest.raises(ParameterError, match="invalid parameter mass=1"):
        params.replace(mass=1)
    with pytest.raises(ParameterError, match="l1=-1"):
        params.replace(l1=-1)


def test_hashable_and_equal_by_value(params):
    # A cache key (with the plan): equal parameters hash alike.
    assert ArmParameters() == params and hash(ArmParameters()) == hash(params)
    assert {params: 1}[ArmParameters(M=0.5)] == 1
    assert params.replace(M=0.6) != params


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("l1", -0.4, "[arm] l1 = -0.4: expected a finite number > 0 [m]"),
        ("rho", 0.0, "[arm] rho = 0.0: expected a finite number > 0 [kg/m^3]"),
        ("l4", 0.7, "[arm] invalid parameter l4=0.7: expected a tip offset in [0, l=0.6] [m]"),
        ("M", 1e308, "[arm] M = 1e+308: expected a finite number in [0, 1e+06] [kg]"),
    ],
)
def test_the_arm_table_is_this_declaration(field, value, message):
    # One declaration: the [arm] table refuses what the class refuses, and builds the class.
    with pytest.raises(ParameterError):
        ArmParameters(**{field: value})
    with pytest.raises(ConfigError) as info:
        from_dict({"arm": {field: value}})
    assert message in str(info.value)
    assert from_dict({"arm": {"M": 0.6}}).arm == ArmParameters(M=0.6)

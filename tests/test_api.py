import importlib

import rrp_arm
from rrp_arm.exceptions import (
    ModelError,
    NonFiniteError,
    OutputError,
    ParameterError,
    RRPArmError,
    ShapeError,
    UnknownNameError,
)


def test_everything_in_all_exists():
    module = importlib.import_module("rrp_arm")
    missing = [name for name in rrp_arm.__all__ if not hasattr(module, name)]
    assert missing == []


def test_every_error_derives_from_one_base():
    for error in (ModelError, NonFiniteError, OutputError, ParameterError, ShapeError):
        assert issubclass(error, RRPArmError)
    assert issubclass(UnknownNameError, RRPArmError)


def test_unknown_name_lists_the_valid_ones():
    error = UnknownNameError("scenario", "nominl", ["nominal", "heavy-payload"])
    assert str(error) == "unknown scenario 'nominl': expected one of nominal, heavy-payload"
    assert error.valid == ("nominal", "heavy-payload")


def test_a_name_given_as_a_str_is_one_name_not_its_letters():
    study = rrp_arm.run_study(rrp_arm.RunConfig(), "nominal", "pd")
    assert list(study.runs) == ["nominal"]
    assert list(study.runs["nominal"]) == ["pd"]
    # README's table: nominal under PD ends at an error ratio of 1.099e-04
    assert abs(study.runs["nominal"]["pd"].ee_error_ratio[-1] - 1.099e-4) < 1e-7

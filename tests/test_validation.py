"""The one validation helper of every config (usv_mj/validation.py): what passes, what fails, what the message says."""

import math

import numpy as np
import pytest

from usv_mj.validation import check_bool, check_choice, check_interval, check_range


@pytest.mark.parametrize(("value", "kwargs"), [
    (0.0, {}), (1.0, {}), (0.5, dict(low_open=True, high_open=True)), (np.float64(0.3), {}), (1, {}),
    (np.int64(1), dict(integer=True)),
])
def test_values_inside_the_interval_pass_unchanged(value, kwargs):
    assert check_range("C", "x", value, 0.0, 1.0, **kwargs) is value


@pytest.mark.parametrize(("value", "kwargs", "message"), [
    (0.0, dict(low_open=True), r"^C\.x must be a finite number in \(0, 1\], got 0\.0$"),
    (1.0, dict(high_open=True), r"^C\.x must be a finite number in \[0, 1\), got 1\.0$"),
    (2.0, dict(unit="m/s"), r"^C\.x must be a finite number in \[0, 1\] m/s, got 2\.0$"),
    (math.nan, {}, r"got nan$"),
    (True, {}, r"got True$"),  # a bool is not a number here
    ("0.5", {}, r"got '0\.5'$"),
    (0.5, dict(integer=True), r"^C\.x must be an integer in \[0, 1\], got 0\.5$"),
])
def test_values_outside_fail_naming_the_field_and_the_range(value, kwargs, message):
    with pytest.raises(ValueError, match=message):
        check_range("C", "x", value, 0.0, 1.0, **kwargs)


def test_infinite_bounds_are_open_and_the_value_must_be_finite():
    assert check_range("C", "x", 1e300, 0.0, math.inf) == 1e300
    with pytest.raises(ValueError, match=r"in \[0, inf\), got inf"):
        check_range("C", "x", math.inf, 0.0, math.inf)
    with pytest.raises(ValueError, match=r"in \(-inf, inf\), got -inf"):
        check_range("C", "x", -math.inf, -math.inf, math.inf)


def test_bool_choice_and_interval():
    assert check_bool("C", "flag", False) is False
    with pytest.raises(ValueError, match=r"^C\.flag must be a bool, got 1$"):
        check_bool("C", "flag", 1)
    assert check_choice("C", "mode", "a", ("a", "b")) == "a"
    with pytest.raises(ValueError, match=r"^C\.mode must be one of \('a', 'b'\), got 'c'$"):
        check_choice("C", "mode", "c", ("a", "b"))
    with pytest.raises(ValueError, match=r"must be one of \{'a'\}, got \{\}"):
        check_choice("C", "mode", {}, {"a"})  # unhashable: not a member, not a TypeError
    assert check_interval("C", "r", (0.1, 0.2), 0.0, 2.0) == (0.1, 0.2)
    for bad in ((0.3, 0.1), (0.1, 3.0), (0.1,), (0.1, math.nan), "ab"):
        with pytest.raises(ValueError, match=r"^C\.r = .* must be a \(low, high\) pair with 0 <= low <= high <= 2 s$"):
            check_interval("C", "r", bad, 0.0, 2.0, unit="s")

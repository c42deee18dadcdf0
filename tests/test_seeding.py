import numpy as np
import pytest

from flynn import seeding


def test_same_arguments_same_stream():
    a = seeding.rng(3, "episodes", 7).random(5)
    b = seeding.rng(3, "episodes", 7).random(5)
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize(("other"), [(4, "episodes", 7), (3, "training", 7), (3, "episodes", 8)])
def test_any_difference_gives_another_stream(other):
    a = seeding.rng(3, "episodes", 7).random(5)
    b = seeding.rng(*other).random(5)
    assert not np.allclose(a, b)


def test_derived_seed_is_a_stable_non_negative_int():
    value = seeding.derived_seed(0, "torch")
    assert value == seeding.derived_seed(0, "torch")
    assert 0 <= value < 2**63
    assert value != seeding.derived_seed(1, "torch")


def test_purpose_key_is_crc32_not_python_hash():
    # A fixed value: Python's hash() of a str changes between processes.
    assert seeding.purpose_key("synthetic_connectome") == 0xBEB9CC0B


def test_negative_seed_rejected():
    with pytest.raises(ValueError, match="non-negative"):
        seeding.rng(-1, "x")


def test_training_runs_get_their_own_streams_and_run_zero_keeps_the_plain_one():
    assert seeding.training_purpose("model_init", 0) == "model_init"
    names = {seeding.training_purpose("model_init", k) for k in range(4)}
    assert len(names) == 4
    draws = [seeding.rng(0, seeding.training_purpose("x", k)).random(3) for k in range(3)]
    assert not np.allclose(draws[0], draws[1]) and not np.allclose(draws[1], draws[2])
    with pytest.raises(ValueError, match="non-negative"):
        seeding.training_purpose("x", -1)

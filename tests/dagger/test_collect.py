"""DAgger collection: the executed command's mix of teacher, student and noise, and the shard's
columns."""

import dataclasses

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import torch

from flynn.dagger import collect
from flynn.dagger.collect import STEP_COLUMNS, StepRow
from flynn.dagger.noise import executed_command
from flynn.dagger.settings import dagger_settings

from ..conftest import BearingPolicy


@pytest.mark.parametrize(
    ("teacher", "student", "beta", "noise", "expected"),
    [
        ([0.3, -0.2], None, 1.0, 0.0, [0.3, -0.2]),  # the teacher alone
        ([1.4, -1.2], None, 1.0, 0.0, [1.0, -1.0]),  # limited to the wheels' range
        ([1.0, 0.0], [0.0, 1.0], 0.5, 0.0, [0.5, 0.5]),  # half teacher, half student
        ([1.0, 0.0], [0.0, 1.0], 0.0, 0.0, [0.0, 1.0]),  # the student alone
        ([1.0, 0.0], [0.0, 1.0], 1.0, 0.0, [1.0, 0.0]),  # a student at beta = 1 counts nothing
        ([0.5, 0.5], None, 1.0, 0.2, [0.3, 0.7]),  # noise turns: right - left grows by 0.4
        ([0.9, 0.9], None, 1.0, 0.2, [0.6, 1.0]),  # both wheels shift to keep the turn
        ([1.5, 0.5], None, 1.0, 0.2, [0.8, 0.7]),  # the mix is limited before the noise
        ([0.0, 0.0], None, 1.0, -0.3, [0.3, -0.3]),  # negative noise turns the other way
    ],
)
def test_executed_command_mixes_then_adds_the_noise(teacher, student, beta, noise, expected):
    student = None if student is None else np.array(student)
    executed = executed_command(np.array(teacher), student, beta, noise)
    np.testing.assert_allclose(executed, expected, atol=1e-12)
    assert np.abs(executed).max() <= 1.0


def test_executed_command_keeps_the_mix_exactly_without_noise():
    teacher = np.float32([0.7, -0.1])
    student = np.float32([-0.4, 0.9])
    executed = executed_command(teacher, student, 0.5, 0.0)
    np.testing.assert_array_equal(executed, 0.5 * teacher + (1 - 0.5) * student)
    assert executed.dtype == np.float32  # float64 only where the noise was added


class Steady(BearingPolicy):
    """A student that turns towards the goal at a steady speed."""

    def __init__(self):
        super().__init__(gain=0.5)

    def step(self, compact, state):
        turn = self.gain * compact[:, 1:2]
        command = torch.cat([0.4 - turn, 0.4 + turn], dim=1).clamp(-1, 1)
        return command, {"h": state["h"] + 1}


@pytest.fixture
def short_settings(default_config):
    """Collection of 2 episodes of at most 30 steps (dagger.max_steps)."""
    config = {**default_config, "dagger": {**default_config["dagger"], "max_steps": 30}}
    settings = dagger_settings(config, "flynn")
    return dataclasses.replace(settings, episodes_per_iteration=2, shards=1)


@pytest.mark.parametrize("iteration", [1, 2])
def test_the_shard_has_one_column_per_step_row_field(short_settings, tmp_path, iteration):
    shard = tmp_path / "shard.parquet"
    summary = collect.collect_shard(short_settings, iteration, 0, Steady(), shard, lambda _: None)
    table = pq.read_table(shard)
    assert table.column_names == [*STEP_COLUMNS, "compact"]
    assert tuple(field.name for field in dataclasses.fields(StepRow)) == STEP_COLUMNS
    types = dict(zip(table.column_names, table.schema.types, strict=True))
    assert types["episode"] == pa.int64() and types["step"] == pa.int32()
    for name in ("teacher_left", "teacher_right", "executed_left", "executed_right"):
        assert types[name] == pa.float64(), name
    assert types["collision_left"] == types["collision_right"] == pa.bool_()
    assert types["x"] == types["y"] == types["yaw"] == pa.float32()
    assert types["beta"] == types["noise"] == pa.float64()
    assert types["compact"] == pa.list_(pa.float16(), 4)
    steps = table.drop(["compact"]).to_pandas()
    assert len(steps) == summary["steps"] == 2 * 30
    assert set(steps["beta"]) == {short_settings.beta_at(iteration)}
    # Lockstep: the rows go step by step, the two episodes in turn within a step.
    assert steps["step"].tolist() == [step for step in range(30) for _ in range(2)]
    assert steps["episode"].tolist() == summary["seeds"] * 30
    assert (steps[["executed_left", "executed_right"]].abs() <= 1).all().all()

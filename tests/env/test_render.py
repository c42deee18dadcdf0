"""Camera fields of view, checked by rendering a marker (the goal sphere) at known bearings."""

import math

import numpy as np
import pytest

from flynn.env.robot_env import NavigationEnv

from .test_env import _luma_by_product, clear_arena

DISTANCE = 6.0  # the 0.25 m sphere then spans +-2.4 degrees


@pytest.fixture(scope="module")
def env():
    env = NavigationEnv()
    env.reset(seed=0)
    clear_arena(env)
    return env


def seen(env, bearing_deg):
    """(left, right): does the marker at ``bearing_deg`` change each eye's image?"""
    angle = math.radians(bearing_deg)
    env.place_goal(np.zeros(2), height=-5.0)  # under the floor
    empty = env._eyes_gray()
    env.place_goal(np.array([DISTANCE * math.cos(angle), DISTANCE * math.sin(angle)]))
    marked = env._eyes_gray()
    return tuple(
        bool(np.abs(m.astype(int) - e.astype(int)).max() > 30)
        for m, e in zip(marked, empty, strict=True)
    )


@pytest.mark.parametrize(
    ("bearing", "expected"),
    [
        (0, (True, True)),
        (2, (True, True)),
        (-2, (True, True)),  # the 10-degree overlap
        (12, (True, False)),
        (-12, (False, True)),
        (108, (True, False)),
        (-108, (False, True)),  # each eye reaches 115 degrees out
        (122, (False, False)),
        (-122, (False, False)),
        (180, (False, False)),
    ],
)
def test_fields_of_view_overlap_by_10_degrees(env, bearing, expected):
    assert seen(env, bearing) == expected


def test_rendering_then_torch_checkpointing_does_not_crash():
    """Regression: Triton's LLVM loaded after Mesa's used to segfault the process."""
    import subprocess
    import sys

    script = (
        "import torch, numpy as np\n"
        "from flynn.env.robot_env import NavigationEnv\n"
        "env = NavigationEnv(); obs, _ = env.reset(seed=1)\n"
        "from torch.utils.checkpoint import checkpoint\n"
        "x = torch.ones(3, requires_grad=True)\n"
        "checkpoint(lambda t: (t * 2).sum(), x, use_reentrant=False).backward()\n"
        "print('ok', float(x.grad.sum()))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert "ok 6.0" in done.stdout


def test_envs_of_one_arena_share_a_render_context_and_see_their_own_layouts():
    from flynn.env import render

    envs = [NavigationEnv() for _ in range(3)]
    envs[0].reset(seed=0)
    key = envs[0]._renderer._key
    users = render._SHARED[key].users  # other envs of this arena (fixtures) may hold it too
    for seed, one in enumerate(envs[1:], start=1):
        one.reset(seed=seed)
    assert render._SHARED[key].users == users + 2
    assert envs[1]._renderer._context is envs[0]._renderer._context
    for one in envs:  # the same pixels as a renderer with contexts of its own
        alone = render.MultiCameraRenderer(one.model, one.image_size)
        expected = alone.render(one.data, one._eyes)
        alone.close()
        got = one._renderer.render(one.data, one._eyes)
        assert all((a == b).all() for a, b in zip(got, expected, strict=True))
    assert not (envs[0]._eyes_gray()[0] == envs[1]._eyes_gray()[0]).all()  # other layouts
    envs[0].close()
    assert render._SHARED[key].users == users + 1
    envs[1].step(np.array([0.2, 0.2]))  # the survivors still render
    for one in envs[1:]:
        one.close()
    assert render._SHARED[key].users == users - 1 if users > 1 else key not in render._SHARED


def test_the_last_user_frees_a_shared_context():
    from flynn.env import render

    env = NavigationEnv(fast_render=False)  # an arena no other test renders
    env.reset(seed=0)
    key = env._renderer._key
    assert render._SHARED[key].users == 1
    env.close()
    assert key not in render._SHARED


@pytest.mark.parametrize("texture", ["checker", "realistic"])
def test_the_bgra_read_back_gives_mujocos_rgb_bytes_and_their_luma(texture):
    """The eyes are read as BGRA: along a drive, the same pixels as mjr_readPixels' RGB, and
    the observation's luma is theirs."""
    import mujoco

    env = NavigationEnv(texture)
    env.reset(seed=3)
    renderer = None
    for step in range(12):
        env.step(np.array([0.7, 0.4 if step < 6 else -0.3]))
        renderer = env._renderer
        views = renderer.render(env.data, env._eyes)
        size = env.image_size
        rgb = np.empty((size, 2 * size, 3), dtype=np.uint8)
        mujoco.mjr_readPixels(rgb, None, mujoco.MjrRect(0, 0, 2 * size, size), renderer._context)
        assert np.array_equal(np.concatenate(views, axis=1), rgb[::-1]), step
        # the eyes' luma, converted from the BGRA bytes, is that of these RGB views
        expected = _luma_by_product(np.stack(views))
        assert np.array_equal(renderer.render_gray(env.data, env._eyes), expected), step
        left = renderer.render_gray(env.data, env._eyes[:1])
        assert np.array_equal(left, expected[:1]), step
        obs = env._observation()
        assert np.array_equal(np.stack([obs["left"], obs["right"]]), expected), step
    assert renderer._context.offSamples == 0  # the BGRA path, not mjr_readPixels' own
    env.close()


_DIGEST_OF_EYES = """
import hashlib, numpy as np
import flynn.env
from flynn.env.robot_env import NavigationEnv
digest = hashlib.sha256()
for texture in ("checker", "realistic"):
    env = NavigationEnv(texture)
    obs, _ = env.reset(seed=2)
    for k in range(10):
        obs, *_ = env.step(np.array([0.8, 0.5 + 0.02 * k]))
        digest.update(obs["left"].tobytes() + obs["right"].tobytes())
    env.close()
print(digest.hexdigest())
"""


def test_rasterising_in_the_rendering_thread_gives_the_thread_pools_pixels():
    """Portable mode sets LP_NUM_THREADS=0 (llvmpipe without its rasteriser threads): the
    eyes' bytes are those of the default pool, in fresh processes (llvmpipe reads it once)."""
    import os
    import subprocess
    import sys

    digests = {}
    for threads in ("0", None):
        environ = {k: v for k, v in os.environ.items() if k != "LP_NUM_THREADS"}
        if threads is not None:
            environ["LP_NUM_THREADS"] = threads
        done = subprocess.run(
            [sys.executable, "-c", _DIGEST_OF_EYES], env=environ, capture_output=True, text=True
        )
        assert done.returncode == 0, done.stderr[-2000:]
        digests[threads] = done.stdout.strip()
    assert len(digests["0"]) == 64 and digests["0"] == digests[None]

"""Offscreen rendering of several cameras into one framebuffer read.

A plain ``mujoco.Renderer`` loop pays, per camera, a full scene update, a render and a
framebuffer read. Here the scene is updated once per step; each further camera only moves the
scene's viewpoint (``mjv_updateCamera``) and draws into its own viewport of one offscreen
buffer; a single read returns all views (as BGRA bytes, converted to luma for the eyes).
Disabled cameras are skipped entirely.

Renderers of models compiled from the same MJCF and assets (``share_key``) share one GL
context and one ``MjrContext`` in a process: building the context (fonts, textures) costs
~0.1-0.2 s, paid once per job instead of once per episode. Each renderer keeps its own scene,
so per-episode layouts (mocap bodies, geom sizes) stay its own.
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.util
from collections.abc import Sequence

import mujoco
import numpy as np

from flynn.env import sensors


def _load_triton_first() -> None:
    """Load Triton's LLVM before Mesa's: torch's Triton (imported lazily by torch.utils.checkpoint
    and the optimisers through torch._dynamo) bundles its own LLVM, and loading it after
    llvmpipe has loaded the system LLVM into the process segfaults. Loading Triton first is
    safe both ways. A no-op where Triton is not installed."""
    if importlib.util.find_spec("triton") is not None:
        importlib.import_module("triton")


class _SharedContext:
    """One GL context and MjrContext, reference-counted by the renderers using it."""

    def __init__(self, model: mujoco.MjModel, width: int, height: int) -> None:
        self.gl = mujoco.GLContext(width, height)
        self.gl.make_current()
        _record_gl_strings()
        self.context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.context)
        self.users = 0

    def free(self) -> None:
        self.context.free()
        self.gl.free()


_SHARED: dict[tuple[str, int, int], _SharedContext] = {}
# Vendor, renderer and version of the GL driver this process rendered with (first context):
# llvmpipe JIT-compiles its shaders for the CPU, so the renderer is part of a job's
# numerical environment (flynn.numerics).
GL_STRINGS: dict[str, str | None] = {}


def _record_gl_strings() -> None:
    """Read the current context's GL strings once per process (PyOpenGL, MuJoCo's own)."""
    if GL_STRINGS:
        return
    try:
        from OpenGL import GL

        for name in ("vendor", "renderer", "version"):
            value = GL.glGetString(getattr(GL, f"GL_{name.upper()}"))
            GL_STRINGS[name] = value.decode("utf-8", "replace") if value else None
    except Exception as error:  # the record says why rather than failing a render
        GL_STRINGS["error"] = f"{type(error).__name__}: {error}"


class MultiCameraRenderer:
    """Renders named cameras of ``model`` side by side; views come back top-row first.

    ``share_key`` names the model's MJCF and assets (a digest of both): renderers with the same
    key share one GL/MjrContext. None gives the renderer contexts of its own.
    """

    def __init__(
        self, model: mujoco.MjModel, size: int, max_views: int = 2, share_key: str | None = None
    ) -> None:
        width, height = size * max_views, size
        if model.vis.global_.offwidth < width or model.vis.global_.offheight < height:
            raise ValueError(
                f"offscreen buffer {model.vis.global_.offwidth}x{model.vis.global_.offheight} "
                f"is smaller than {width}x{height}; raise <global offwidth/offheight>"
            )
        _load_triton_first()
        self.model = model
        self.size = size
        self.max_views = max_views
        self._key = None if share_key is None else (share_key, width, height)
        shared = _SHARED.get(self._key) if self._key else None
        if shared is None:
            shared = _SharedContext(model, width, height)
            if self._key:
                _SHARED[self._key] = shared
        shared.users += 1
        self._shared: _SharedContext | None = shared
        self._gl, self._context = shared.gl, shared.context
        self._scene = mujoco.MjvScene(model, maxgeom=500)
        self._option = mujoco.MjvOption()
        self._perturb = mujoco.MjvPerturb()
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED

    def render(self, data: mujoco.MjData, cameras: Sequence[int]) -> list[np.ndarray]:
        """RGB views (size, size, 3) uint8 of the camera ids, in order."""
        if not cameras:
            return []
        self._draw(data, cameras)
        size = self.size
        pixels = self._read(size * len(cameras), size)[::-1]  # OpenGL rows run bottom-up
        return [pixels[:, slot * size : (slot + 1) * size] for slot in range(len(cameras))]

    def render_gray(self, data: mujoco.MjData, cameras: Sequence[int]) -> np.ndarray:
        """(len(cameras), size, size) uint8 luma of the camera ids' views, in order: the values
        of ``sensors.to_gray`` of :meth:`render`'s views (tested), converted straight from the
        buffer's BGRA bytes rather than from a reordered RGB copy (0.28 -> 0.08 ms for two
        eyes here)."""
        size, views = self.size, len(cameras)
        if not cameras:
            return np.zeros((0, size, size), dtype=np.uint8)
        self._draw(data, cameras)
        if self._context.offSamples:
            gray = sensors.to_gray(self._read(size * views, size))
        else:
            gray = sensors.bgra_to_gray(self._read_bgra(size * views, size))
        # Rows bottom-up, views side by side -> (views, size, size), top row first.
        return np.ascontiguousarray(gray[::-1].reshape(size, views, size).swapaxes(0, 1))

    def _draw(self, data: mujoco.MjData, cameras: Sequence[int]) -> None:
        """Draw the cameras' views side by side into the offscreen buffer."""
        if len(cameras) > self.max_views:
            raise ValueError(f"at most {self.max_views} cameras per call, got {len(cameras)}")
        self._gl.make_current()
        size = self.size
        for slot, camera in enumerate(cameras):
            self._camera.fixedcamid = camera
            if slot == 0:
                mujoco.mjv_updateScene(
                    self.model,
                    data,
                    self._option,
                    self._perturb,
                    self._camera,
                    mujoco.mjtCatBit.mjCAT_ALL,
                    self._scene,
                )
            else:
                mujoco.mjv_updateCamera(self.model, data, self._camera, self._scene)
            mujoco.mjr_render(
                mujoco.MjrRect(slot * size, 0, size, size), self._scene, self._context
            )

    def _read(self, width: int, height: int) -> np.ndarray:
        """The buffer's (height, width, 3) RGB pixels, bottom row first.

        Read as BGRA, the renderbuffer's own layout, which llvmpipe copies as it is: 0.9 ms of
        the 3.4 ms that two eyes cost a step here (``benchmarks/hot_paths.py``), against
        ``mjr_readPixels``'s RGB, which it converts pixel by pixel. The same bytes (tested). A
        multisampled buffer is left to ``mjr_readPixels``, which resolves it first."""
        if self._context.offSamples:
            pixels = np.empty((height, width, 3), dtype=np.uint8)
            mujoco.mjr_readPixels(pixels, None, mujoco.MjrRect(0, 0, width, height), self._context)
            return pixels
        return self._read_bgra(width, height)[:, :, 2::-1]

    def _read_bgra(self, width: int, height: int) -> np.ndarray:
        """The (not multisampled) buffer's (height, width, 4) BGRA bytes, bottom row first."""
        from OpenGL import GL

        bgra = np.empty((height, width, 4), dtype=np.uint8)
        GL.glBindFramebuffer(GL.GL_READ_FRAMEBUFFER, self._context.offFBO)
        GL.glReadPixels(0, 0, width, height, GL.GL_BGRA, GL.GL_UNSIGNED_BYTE, bgra)
        return bgra

    def close(self) -> None:
        """Release the GL resources (also done when the object is garbage collected); shared
        ones are freed with their last user."""
        shared = getattr(self, "_shared", None)
        if shared is None:
            return
        self._shared = None
        shared.users -= 1
        if shared.users == 0:
            if _SHARED.get(self._key) is shared:
                del _SHARED[self._key]
            shared.free()

    def __del__(self) -> None:  # pragma: no cover - interpreter shutdown order varies
        with contextlib.suppress(Exception):
            self.close()

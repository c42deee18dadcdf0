"""Offscreen rendering of several cameras into one framebuffer read.

A plain ``mujoco.Renderer`` loop pays, per camera, a full scene update, a render and a
framebuffer read. Here the scene is updated once per step; each further camera only moves the
scene's viewpoint (``mjv_updateCamera``) and draws into its own viewport of one offscreen
buffer; a single ``mjr_readPixels`` returns all views. Disabled cameras are skipped entirely.
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.util
from collections.abc import Sequence

import mujoco
import numpy as np


def _load_triton_first() -> None:
    """Load Triton's LLVM before Mesa's: torch's Triton (imported lazily by torch.utils.checkpoint
    and the optimisers through torch._dynamo) bundles its own LLVM, and loading it after
    llvmpipe has loaded the system LLVM into the process segfaults. Loading Triton first is
    safe both ways. A no-op where Triton is not installed."""
    if importlib.util.find_spec("triton") is not None:
        importlib.import_module("triton")


class MultiCameraRenderer:
    """Renders named cameras of ``model`` side by side; views come back top-row first."""

    def __init__(self, model: mujoco.MjModel, size: int, max_views: int = 2) -> None:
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
        self._gl = mujoco.GLContext(width, height)
        self._gl.make_current()
        self._context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._context)
        self._scene = mujoco.MjvScene(model, maxgeom=500)
        self._option = mujoco.MjvOption()
        self._perturb = mujoco.MjvPerturb()
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED

    def render(self, data: mujoco.MjData, cameras: Sequence[int]) -> list[np.ndarray]:
        """RGB views (size, size, 3) uint8 of the camera ids, in order."""
        if not cameras:
            return []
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
        width = size * len(cameras)
        pixels = np.empty((size, width, 3), dtype=np.uint8)
        mujoco.mjr_readPixels(pixels, None, mujoco.MjrRect(0, 0, width, size), self._context)
        pixels = pixels[::-1]  # OpenGL rows run bottom-up
        return [pixels[:, slot * size : (slot + 1) * size] for slot in range(len(cameras))]

    def close(self) -> None:
        """Free the GL resources (also done when the object is garbage collected)."""
        if getattr(self, "_gl", None) is not None:
            self._context.free()
            self._gl.free()
            self._gl = None

    def __del__(self) -> None:  # pragma: no cover - interpreter shutdown order varies
        with contextlib.suppress(Exception):
            self.close()

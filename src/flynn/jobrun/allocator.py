"""Keep freed memory in the process instead of handing it back to the kernel (glibc malloc).

glibc serves every allocation above its mmap threshold (at most 32 MB, adjusted on the fly)
with a fresh ``mmap`` and unmaps it on free. A training step allocates and frees the same
activation buffers every iteration, so each step pays the kernel to zero and map them again:
at the paper's CNN micro-batch (64 chunks x 72 frames) 57-65 % of the step was system time
in page faults. Raising the mmap and trim thresholds makes glibc keep those pages on its heap
and reuse them. Results are unchanged (only where the bytes live); the cost is a resident
size that stays at the job's peak, and a peak 1.1-1.4x higher through heap fragmentation
(``benchmarks/policies.py`` reports both).

Other allocators (jemalloc, tcmalloc, musl) are left alone: ``mallopt`` is glibc's.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import logging
import os

LOGGER = logging.getLogger("flynn.jobrun.allocator")

# mallopt parameter numbers from glibc's <malloc.h>.
M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3
# glibc takes an int; the largest one keeps every buffer below 2 GiB on the heap.
KEEP_BYTES = 2**31 - 1
DISABLE_VARIABLE = "FLYNN_KEEP_FREED_MEMORY"

_applied: bool | None = None


def keep_freed_memory() -> bool:
    """Raise glibc's mmap and trim thresholds for this process (once); True when applied.

    ``FLYNN_KEEP_FREED_MEMORY=0`` turns it off (the benchmarks' baseline). A no-op returning
    False where the C library has no ``mallopt`` (not glibc).
    """
    global _applied
    if _applied is not None:
        return _applied
    _applied = False
    if os.environ.get(DISABLE_VARIABLE, "1") == "0":
        return False
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    # mallopt returns 1 on success; both must hold, or freed buffers still go back.
    _applied = bool(mallopt(M_MMAP_THRESHOLD, KEEP_BYTES)) and bool(
        mallopt(M_TRIM_THRESHOLD, KEEP_BYTES)
    )
    if not _applied:
        LOGGER.warning("glibc mallopt refused the thresholds; freed memory goes back as before")
    return _applied

import subprocess
import sys

import pytest

from flynn.jobrun import allocator

PROBE = """
import ctypes, ctypes.util
from flynn.jobrun.allocator import keep_freed_memory

class MallInfo2(ctypes.Structure):
    _fields_ = [(name, ctypes.c_size_t) for name in (
        "arena ordblks smblks hblks hblkhd usmblks fsmblks uordblks fordblks keepcost".split()
    )]

applied = keep_freed_memory()
libc = ctypes.CDLL(ctypes.util.find_library("c"))
libc.malloc.restype, libc.malloc.argtypes = ctypes.c_void_p, [ctypes.c_size_t]
libc.mallinfo2.restype = MallInfo2
block = libc.malloc(64 << 20)
print(applied, libc.mallinfo2().hblkhd >= 64 << 20)  # True: the block was mmap'ed
"""


def probe(env_value: str | None) -> list[str]:
    env = {"PATH": "/usr/bin:/bin"}
    if env_value is not None:
        env[allocator.DISABLE_VARIABLE] = env_value
    done = subprocess.run(
        [sys.executable, "-c", PROBE], capture_output=True, text=True, env=env, check=True
    )
    return done.stdout.split()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc mallopt")
def test_large_blocks_stay_on_the_heap_when_kept():
    assert probe(None) == ["True", "False"]  # served from the heap


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc mallopt")
def test_the_variable_turns_it_off():
    assert probe("0") == ["False", "True"]  # the default: a fresh mmap per large block

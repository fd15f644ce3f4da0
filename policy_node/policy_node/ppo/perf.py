"""Process-level speed settings for PPO on a small CPU (they change no numbers, only speed).

The update runs K=80 full-batch epochs over a few thousand transitions, so it allocates and
frees the same ~1-2 MB activation buffers thousands of times. glibc returns such blocks to
the kernel (mmap / heap trimming) and page-faults them back in on the next epoch; measured
here, that doubled the cost of elementwise ops such as tanh. Raising the mmap and trim
thresholds keeps the blocks in the heap. See docs/ppo.md, "Performance".
"""
from __future__ import annotations

import ctypes
import ctypes.util

import torch

_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
_MMAP_THRESHOLD_MAX = 32 * 1024 * 1024  # glibc's cap on 64-bit systems
_TRIM_THRESHOLD = 512 * 1024 * 1024


def keep_freed_memory() -> bool:
    """Ask glibc to keep freed blocks instead of unmapping them; False if not glibc."""
    name = ctypes.util.find_library("c")
    if not name:
        return False
    try:
        libc = ctypes.CDLL(name)
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    ok_mmap = mallopt(_M_MMAP_THRESHOLD, _MMAP_THRESHOLD_MAX)
    ok_trim = mallopt(_M_TRIM_THRESHOLD, _TRIM_THRESHOLD)
    return bool(ok_mmap and ok_trim)


def configure_torch(threads: int) -> None:
    """Thread count for intra-op parallelism, plus the allocator setting above."""
    torch.set_num_threads(int(threads))
    keep_freed_memory()

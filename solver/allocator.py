"""Keep freed heap memory for reuse while chunks are evaluated on threads (glibc's malloc).

A chunk of 1,024 systems allocates and frees arrays of up to about 14 MB: the sweep's
displacement phasors alone, (1,024, 62, 12) complex, are 12 MB. Evaluated again and again
in the main thread, such a batch took no new page; on two chunk threads, glibc's dynamic
mmap threshold and heap trimming gave much of the freed memory back to the kernel, so later
chunks took their pages afresh, each one a page fault and a zero-filled page.

Measured on the shipped study with the default search, on 2 threads (``python
bench/allocator.py``; docs/benchmarks.md, "Why a run is set up as it is"): by default
160,000–490,000 page faults and 0.6–1.2 s of kernel time per run; with ``M_MMAP_THRESHOLD``
= 32 MiB and ``M_TRIM_THRESHOLD`` = 1 GiB, 6,500–7,500 faults and 0.1–0.2 s, for about
26 MB more peak resident memory. The threshold alone was worse (1.5 million faults): the
blocks then came from the heap but were still trimmed from it after each chunk. Allocation
changes no arithmetic: the fronts stay bit-identical.
"""

from __future__ import annotations

import ctypes
import functools
import platform

#: glibc's mallopt parameters (malloc.h)
M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3
#: Above a chunk's largest array (about 14 MB); the most glibc's own dynamic threshold
#: reaches on 64-bit hosts (DEFAULT_MMAP_THRESHOLD_MAX).
MMAP_THRESHOLD_BYTES = 32 << 20
#: Freed memory kept at the top of a heap before it is returned to the kernel.
TRIM_THRESHOLD_BYTES = 1 << 30


@functools.cache
def keep_freed_memory() -> bool:
    """Set glibc's ``M_MMAP_THRESHOLD`` and ``M_TRIM_THRESHOLD`` for this process, once;
    True if glibc took both, False where it refused one or the C library is not glibc
    (nothing changes there). The setting is the whole process's, also of an API process
    that runs studies on its threads."""
    return _set_thresholds()


def _set_thresholds() -> bool:
    if platform.system() != "Linux" or platform.libc_ver()[0] != "glibc":
        return False
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    # both asked for, whatever the first answers: the trim threshold alone still keeps memory
    taken = [mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES), mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES)]
    return all(taken)

"""The CPU a benchmark ran on, as its results name it.

Machines of one model name differ: an "AMD EPYC" may be an AVX2 part or an AVX-512 one
with about twice the trainer's FLOPs (BENCHMARKS.md). So the name carries the CPU family
and the widest vector extension the kernels use, read from ``/proc/cpuinfo``.
"""

from __future__ import annotations

import platform
from pathlib import Path


def cpu_name() -> str:
    """``MODEL (family F, AVX-512)`` on Linux, else the platform's processor string."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return platform.processor() or "unknown CPU"
    fields: dict[str, str] = {}
    for line in text.splitlines():
        key, sep, value = line.partition(":")
        if sep and key.strip() not in fields:
            fields[key.strip()] = value.strip()
    model = fields.get("model name") or platform.processor() or "unknown CPU"
    flags = set(fields.get("flags", "").split())
    if "avx512f" in flags:
        isa = "AVX-512"
    elif "avx2" in flags:
        isa = "AVX2"
    else:  # another architecture (aarch64: its own name) or an x86 without AVX2
        isa = platform.machine() if platform.machine() not in ("x86_64", "i686") else "no AVX2"
    family = fields.get("cpu family")
    return f"{model} ({'family ' + family + ', ' if family else ''}{isa})"

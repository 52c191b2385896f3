"""The training device: whether it is there, and what it does with bf16 (its matrix units and
a short measured check).

bf16 network passes pay only on CPUs with bf16 matrix units (Intel AMX, or AVX512-BF16):
there a bf16 matmul runs several times faster than fp32, elsewhere torch emulates it and
it runs about 20× slower (measured on an AVX2-only AMD EPYC: 1.5 against 77 GFLOP/s).
``train`` refuses bf16 on a device without them unless forced, and ``--precision auto``
measures before it chooses. A missing GPU is checked first: it is wrong whatever the CPU.
"""

from __future__ import annotations

import platform
import time
from pathlib import Path
from typing import Any

import torch

MATMUL = (512, 256, 256)
"""The measured product's shape: a batch of 512 rows through a 256-wide layer, as the learner's."""
BF16_MIN_SPEEDUP = 1.2
"""``--precision auto`` takes bf16 only when its matmul is at least this much faster than fp32."""


def _probe(name: str) -> bool | None:
    probe = getattr(torch.cpu, name, None)  # private torch probes; None where this torch lacks them
    try:
        return bool(probe()) if probe is not None else None
    except RuntimeError:
        return None


def _cpuinfo(field: str) -> str | None:
    """The first ``field : value`` of ``/proc/cpuinfo`` (None where there is none)."""
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        return None
    return next((line.split(":", 1)[1].strip() for line in lines if line.startswith(field)), None)


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``; else what the platform says)."""
    return _cpuinfo("model name") or platform.processor() or platform.machine()


def capability() -> dict[str, Any]:
    """The CPU's model and what it offers torch: its SIMD level and bf16 matrix units."""
    flags = set((_cpuinfo("flags") or "").split())
    amx = _probe("_is_amx_tile_supported")
    avx512_bf16 = _probe("_is_avx512_bf16_supported")
    return {
        "cpu": cpu_model(),
        "torch_cpu_capability": torch.backends.cpu.get_cpu_capability(),
        "amx_bf16": amx if amx is not None else "amx_bf16" in flags,
        "avx512_bf16": avx512_bf16 if avx512_bf16 is not None else "avx512_bf16" in flags,
    }


def has_bf16_units(cap: dict[str, Any] | None = None) -> bool:
    """True where bf16 matmuls run on matrix units (AMX or AVX512-BF16)."""
    cap = capability() if cap is None else cap
    return bool(cap["amx_bf16"] or cap["avx512_bf16"])


def check_device(device: str) -> None:
    """A clear error for a device this machine lacks."""
    if device.startswith("cuda") and not torch.cuda.is_available():
        raise ValueError(f"--device {device}: torch sees no CUDA GPU on this machine")


def _gflops(dtype: torch.dtype, seconds: float, device: str) -> float:
    m, k, n = MATMUL
    gen = torch.Generator().manual_seed(0)
    a = torch.randn(m, k, generator=gen).to(device, dtype)
    b = torch.randn(k, n, generator=gen).to(device, dtype)
    cuda = device.startswith("cuda")
    torch.mm(a, b)  # warm-up
    if cuda:
        torch.cuda.synchronize()
    count, start = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - start) < seconds:
        torch.mm(a, b)
        count += 1
        if cuda:  # the GPU queues work: time what it finished
            torch.cuda.synchronize()
    return 2 * m * k * n * count / elapsed / 1e9


def measure_bf16(seconds: float = 0.3, device: str = "cpu") -> dict[str, float]:
    """fp32 and bf16 matmul throughput on ``device`` (at the current torch threads), and their ratio."""
    fp32 = _gflops(torch.float32, seconds, device)
    bf16 = _gflops(torch.bfloat16, seconds, device)
    return {"fp32_gflops": round(fp32, 2), "bf16_gflops": round(bf16, 2), "bf16_speedup": round(bf16 / fp32, 3)}


def bf16_check(device: str = "cpu") -> dict[str, Any]:
    """What ``--precision`` decides on: the device's name, whether it has bf16 matrix units,
    and the measured matmul rates. The device must be there (:func:`check_device`)."""
    if device.startswith("cuda"):
        name, units = torch.cuda.get_device_name(device), torch.cuda.is_bf16_supported()
    else:
        cap = capability()
        name, units = cap["cpu"], has_bf16_units(cap)
    return {"device": name, "units": units} | measure_bf16(device=device)

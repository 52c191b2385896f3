"""``--precision`` decides the same way on every CPU kind, whatever CPU runs the suite.

The decision reads two things: the CPU's bf16 matrix units (AMX, AVX512-BF16) and a short
measured bf16/fp32 matmul ratio. Both are stubbed here with the figures of four CPU kinds,
so refuse / allow / auto are each covered on an AMX Xeon, an AVX-512 CPU with and without
bf16, and an AVX2-only EPYC alike. And a missing GPU is named before any of it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import torch

from qcsac._cli import UsageError
from qcsac.learn import hardware
from qcsac.train import main as train_main
from qcsac.train import resolve_precision

# (cpu, torch SIMD level, AMX, AVX512-BF16, measured fp32 and bf16 GFLOP/s at one thread)
CPU_KINDS: dict[str, tuple[str, str, bool, bool, float, float]] = {
    "amx": ("Intel(R) Xeon(R) Platinum 8480+", "AVX512", True, True, 90.0, 540.0),
    "avx512-bf16": ("AMD EPYC 9654", "AVX512", False, True, 110.0, 180.0),
    "avx512": ("Intel(R) Xeon(R) Gold 6338", "AVX512", False, False, 95.0, 4.0),
    "avx2": ("AMD EPYC", "AVX2", False, False, 77.0, 1.5),
}
HAS_UNITS = {"amx", "avx512-bf16"}


def stub_cpu(monkeypatch: pytest.MonkeyPatch, kind: str) -> None:
    cpu, simd, amx, avx512_bf16, fp32, bf16 = CPU_KINDS[kind]
    cap = {"cpu": cpu, "torch_cpu_capability": simd, "amx_bf16": amx, "avx512_bf16": avx512_bf16}
    monkeypatch.setattr(hardware, "capability", lambda: dict(cap))
    rates = {"fp32_gflops": fp32, "bf16_gflops": bf16, "bf16_speedup": round(bf16 / fp32, 3)}
    monkeypatch.setattr(hardware, "measure_bf16", lambda seconds=0.3, device="cpu": dict(rates))


@pytest.mark.parametrize("kind", CPU_KINDS)
def test_bf16_is_allowed_exactly_where_there_are_matrix_units(monkeypatch: pytest.MonkeyPatch, kind: str) -> None:
    stub_cpu(monkeypatch, kind)
    given: dict[str, Any] = {"precision": "bf16"}
    if kind in HAS_UNITS:
        check = resolve_precision(given, force=False)
        assert check is not None and check["units"] and check["device"] == CPU_KINDS[kind][0]
    else:
        with pytest.raises(UsageError, match=r"has no bf16 matrix units.*x slower than fp32.*--force-precision"):
            resolve_precision(given, force=False)
    # Forced, bf16 is allowed everywhere, and the measured check is kept for config.json.
    check = resolve_precision({"precision": "bf16"}, force=True)
    assert check is not None and check["bf16_speedup"] == round(CPU_KINDS[kind][5] / CPU_KINDS[kind][4], 3)
    assert given["precision"] == "bf16"


@pytest.mark.parametrize("kind", CPU_KINDS)
def test_auto_chooses_by_the_measured_ratio(monkeypatch: pytest.MonkeyPatch, kind: str) -> None:
    stub_cpu(monkeypatch, kind)
    given: dict[str, Any] = {"precision": "auto"}
    check = resolve_precision(given, force=False)
    expected = "bf16" if kind in HAS_UNITS else "fp32"  # the four kinds' ratios: 6.0, 1.6, 0.04, 0.02
    assert given["precision"] == check["chose"] == expected  # type: ignore[index]


def test_auto_measures_rather_than_trusting_the_units(monkeypatch: pytest.MonkeyPatch) -> None:
    """Matrix units whose bf16 matmul is no faster here (a busy or throttled core): fp32."""
    stub_cpu(monkeypatch, "amx")
    rates = {"fp32_gflops": 90.0, "bf16_gflops": 95.0, "bf16_speedup": round(95 / 90, 3)}
    monkeypatch.setattr(hardware, "measure_bf16", lambda seconds=0.3, device="cpu": dict(rates))
    given: dict[str, Any] = {"precision": "auto"}
    resolve_precision(given, force=False)
    assert given["precision"] == "fp32"


def test_fp32_measures_nothing(monkeypatch: pytest.MonkeyPatch) -> None:
    def never(*_: Any, **__: Any) -> Any:
        raise AssertionError("fp32 needs no check")

    monkeypatch.setattr(hardware, "measure_bf16", never)
    assert resolve_precision({"precision": "fp32"}, force=False) is None


@pytest.mark.skipif(torch.cuda.is_available(), reason="needs a machine without a CUDA GPU")
@pytest.mark.parametrize("kind", CPU_KINDS)
@pytest.mark.parametrize("precision", ["bf16", "auto", "fp32"])
def test_a_missing_gpu_is_named_first_on_every_cpu(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str], kind: str, precision: str
) -> None:
    stub_cpu(monkeypatch, kind)
    out = tmp_path / "run"
    assert train_main(["--precision", precision, "--device", "cuda", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--device cuda" in err and "GPU" in err and "bf16" not in err, err
    assert not out.exists()


def test_the_real_probe_agrees_with_itself() -> None:
    """Unstubbed, on whatever CPU runs the suite: the check is consistent with the capability."""
    check = hardware.bf16_check("cpu")
    assert check["units"] == hardware.has_bf16_units(hardware.capability())
    assert check["fp32_gflops"] > 0 and check["bf16_gflops"] > 0 and check["device"] == hardware.cpu_model()

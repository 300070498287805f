"""The `lerobot-train` flags of the fastest training path on this machine, shared by `make demo` and the
experiments (measured by benchmarks/pipeline_speed.py; figures in benchmarks/RESULTS.md).

bf16 autocast (`--policy.use_amp=true`) pays on GPUs and on CPUs with native bf16 kernels (AMX or
AVX512-BF16, which oneDNN uses); elsewhere on a CPU it is emulated and slower than fp32. The policy's
decoded-frame cache is on by default and needs no flag.
"""

import torch


def native_cpu_bf16() -> bool:
    """True where this CPU has bf16 instructions (AMX tiles or AVX512-BF16). oneDNN's own
    `_is_mkldnn_bf16_supported` also says yes on plain AVX512, where bf16 is emulated: measured on a
    2-core AVX512 Xeon without either, a bf16 conv step took 1.7x the fp32 one."""
    try:
        return bool(torch.cpu._is_amx_tile_supported() or torch.cpu._is_avx512_bf16_supported())
    except (AttributeError, RuntimeError):
        return False


def fast_train_flags(device: str) -> list[str]:
    """Flags for `lerobot-train` of point_bc or ACT (`use_amp` is LeRobot's) on `device` ("cpu", "cuda")."""
    amp = device == "cuda" or native_cpu_bf16()
    # On a CPU the step is compute-bound and the cached frames leave little to load: worker processes
    # would only take cores from the step.
    workers = 0 if device == "cpu" else 4
    return [f"--policy.use_amp={str(amp).lower()}", f"--num_workers={workers}"]

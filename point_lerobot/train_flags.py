"""The `lerobot-train` flags of the fastest training path on this machine, shared by `make demo` and the
experiments (measured by benchmarks/pipeline_speed.py; figures in benchmarks/RESULTS.md).

bf16 autocast (`--policy.use_amp=true`) pays on GPUs and on CPUs with native bf16 kernels (AMX or
AVX512-BF16, which oneDNN uses); elsewhere on a CPU it is emulated and slower than fp32. The policy's
decoded-frame cache is on by default and needs no flag.
"""

import torch


def native_cpu_bf16() -> bool:
    """True where oneDNN has native bf16 kernels on this CPU."""
    try:
        return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())
    except (AttributeError, RuntimeError):
        return False


def fast_train_flags(device: str) -> list[str]:
    """Flags for `lerobot-train --policy.type=point_bc` on `device` ("cpu" or "cuda")."""
    amp = device == "cuda" or native_cpu_bf16()
    # On a CPU the step is compute-bound and the cached frames leave little to load: worker processes
    # would only take cores from the step.
    workers = 0 if device == "cpu" else 4
    return [f"--policy.use_amp={str(amp).lower()}", f"--num_workers={workers}"]

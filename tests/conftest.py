"""Shared test setup: offline Hub, headless SDL, and one small scripted dataset (with MCAP logs) that
the collector, converter and validator tests all read."""

import os

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

SCRIPTED_TASK = "MR-T1D-v0"


@pytest.fixture
def one_torch_thread():
    """The policy tests' models and batches are tiny: on shared cores one torch thread is several times
    faster than two fighting the load."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


SCRIPTED_EPISODES = 4


@pytest.fixture(scope="session")
def scripted_run(tmp_path_factory) -> dict[str, Path]:
    """4 successful expert episodes, 2 workers, PNG storage, MCAP logs; built once per session."""
    from collect._cli import run
    from collect.scripted import main

    base = tmp_path_factory.mktemp("scripted")
    root, logs = base / "ds", base / "logs"
    argv = [
        "--task",
        SCRIPTED_TASK,
        "--episodes",
        str(SCRIPTED_EPISODES),
        "--root",
        str(root),
        "--workers",
        "2",
        "--mcap",
        str(logs),
        "--noise",
        "0.1",
    ]
    assert run(main, argv) == 0
    return {"root": root, "logs": logs}

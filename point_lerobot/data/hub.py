"""Pushes a checked dataset to the Hugging Face Hub with LeRobot's `push_to_hub` (card and version tag);
without a token or a reachable Hub it refuses in one line and touches nothing."""

from pathlib import Path

from point_lerobot.data.errors import DataError
from point_lerobot.data.validate import load_dataset, validate_dataset

TAGS = ["LeRobot", "point-lerobot"]


def check_hub() -> str:
    """The token huggingface_hub would use (HF_TOKEN or the saved login), once the Hub answers."""
    from huggingface_hub import HfApi, constants, get_token

    token = get_token()
    if not token:
        raise DataError("no Hugging Face token: set HF_TOKEN or run `hf auth login`; nothing was pushed")
    if constants.HF_HUB_OFFLINE:
        raise DataError("HF_HUB_OFFLINE is set, so the Hub cannot be reached; nothing was pushed")
    try:
        HfApi(endpoint=constants.ENDPOINT).whoami(token=token)
    except Exception as e:  # connection refused, DNS failure, 401: all mean no push is possible
        raise DataError(
            f"cannot use the Hub at {constants.ENDPOINT}: {type(e).__name__}: {e}; nothing was pushed"
        ) from None
    return token


def push_dataset(root: str | Path, repo_id: str, private: bool = False, branch: str | None = None) -> str:
    root = Path(root)
    report = validate_dataset(root)
    if report.problems:
        raise DataError(f"{root} has problems, not pushing: {'; '.join(report.problems)}")
    check_hub()
    ds = load_dataset(root, repo_id)
    ds.push_to_hub(branch=branch, private=private, tags=TAGS)
    where = f"{repo_id}@{branch}" if branch else repo_id
    return f"pushed {report.episodes} episodes ({report.frames} frames) to https://huggingface.co/datasets/{where}"

"""Load a trained policy as lerobot-eval does, for the analyses that read checkpoints."""

import contextlib
import sys
from pathlib import Path


def load_policy(path: str | Path, device: str = "cpu"):
    """(policy in eval mode, preprocessor) from a `pretrained_model` folder; the preprocessor moves
    batches to `device` whatever device the checkpoint was trained on (as lerobot-eval overrides it).
    LeRobot's loading messages go to stderr, so that an analysis's stdout holds only its result."""
    from lerobot.configs.policies import PreTrainedConfig
    from lerobot.policies.factory import get_policy_class, make_pre_post_processors
    from lerobot.utils.import_utils import register_third_party_plugins

    register_third_party_plugins()
    with contextlib.redirect_stdout(sys.stderr):
        cfg = PreTrainedConfig.from_pretrained(path)
        cfg.device = device
        policy = get_policy_class(cfg.type).from_pretrained(path, config=cfg)
        preprocessor, _ = make_pre_post_processors(
            cfg,
            pretrained_path=str(path),
            preprocessor_overrides={"device_processor": {"device": device}},
        )
    policy.eval()
    return policy, preprocessor

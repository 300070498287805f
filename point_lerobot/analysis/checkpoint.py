"""Load a trained policy as lerobot-eval does, for the analyses that read checkpoints."""

from pathlib import Path


def load_policy(path: str | Path, device: str = "cpu"):
    """(policy in eval mode, preprocessor) from a `pretrained_model` folder."""
    from lerobot.configs.policies import PreTrainedConfig
    from lerobot.policies.factory import get_policy_class, make_pre_post_processors
    from lerobot.utils.import_utils import register_third_party_plugins

    register_third_party_plugins()
    cfg = PreTrainedConfig.from_pretrained(path)
    cfg.device = device
    policy = get_policy_class(cfg.type).from_pretrained(path, config=cfg)
    policy.eval()
    preprocessor, _ = make_pre_post_processors(cfg, pretrained_path=str(path))
    return policy, preprocessor

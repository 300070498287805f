"""LeRobot env configs, so `--env.type=magical` and `--env.type=point_arm` work in lerobot-train and
lerobot-eval.

Importing this module (the installed policy plugin does) registers the types with LeRobot's draccus
registry. A comma-separated `--env.task` builds one vector env per task, so the eval loop reports each.
"""

from dataclasses import dataclass, field
from typing import ClassVar

import gymnasium as gym
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig
from lerobot.utils.constants import ACTION, OBS_IMAGE, OBS_IMAGES, OBS_STATE

from point_lerobot.envs.arm.physics import FPS as ARM_FPS
from point_lerobot.envs.arm.tasks import MAX_DISTRACTORS as ARM_MAX_DISTRACTORS
from point_lerobot.envs.episode_log import EpisodeLog
from point_lerobot.envs.layout_seeds import LayoutSeeds, read_seeds
from point_lerobot.envs.magical.physics import FPS
from point_lerobot.envs.magical.tasks import MAX_DISTRACTORS
from point_lerobot.envs.world import WorldSpec
from point_lerobot.envs.worlds import ARM, MAGICAL


def _vector_env(
    gym_id: str, n_envs: int, use_async: bool, kwargs: dict, episode_log: str | None, seeds: list[int] | None
) -> gym.vector.VectorEnv:
    def make_one():
        import point_lerobot  # noqa: F401  (registers the ids inside forkserver workers)

        env = gym.make(gym_id, disable_env_checker=True, **kwargs)
        if seeds:
            env = LayoutSeeds(env, seeds)
        return EpisodeLog(env, episode_log, gym_id.split("/")[-1]) if episode_log else env

    if use_async and n_envs > 1:
        return gym.vector.AsyncVectorEnv(
            [make_one] * n_envs, autoreset_mode=gym.vector.AutoresetMode.SAME_STEP, context="forkserver"
        )
    return gym.vector.SyncVectorEnv([make_one] * n_envs, autoreset_mode=gym.vector.AutoresetMode.SAME_STEP)


@dataclass
class SimulatedEnvConfig(EnvConfig):
    """What the project's worlds share: a comma-separated task list, the episode log, chosen layouts.

    Args:
        episode_log: a JSON-lines file that gets each finished episode's task, seed, steps, final score
            and `progress` (LeRobot's eval loop keeps only rewards and success).
        layout_seeds: a JSON file with a list of layout seeds; evaluation episode i (seed
            `point_lerobot.seeds.LEROBOT_EVAL_SEED` + i) then plays the layout of the i-th seed, e.g. a
            dataset's training layouts.
        action_encoding: `id` (default: the policy emits one action id, as point_bc does) or `onehot`
            (one score per action, as ACT and diffusion trained on a `--action-encoding onehot` dataset
            do; the env plays the argmax). LeRobot's eval sizes a policy's action output from this.
    """

    episode_log: str | None = None
    layout_seeds: str | None = None
    action_encoding: str = "id"
    world: ClassVar[WorldSpec]

    @property
    def tasks(self) -> list[str]:
        return [t.strip() for t in (self.task or "").split(",") if t.strip()]

    @property
    def package_name(self) -> str:
        return self.world.namespace

    def _check_and_set_features(self, view: str) -> None:
        """Checks the tasks, then sets LeRobot's features: the discrete action, the world's state and one
        image or its named cameras."""
        for task in self.tasks:
            self.world.check_task(task)
        if self.action_encoding not in ("id", "onehot"):
            raise ValueError(
                f"`action_encoding` must be one of ['id', 'onehot']. Got {self.action_encoding!r}."
            )
        cameras, state_dim = self.world.cameras(view), self.world.state_dim
        image = PolicyFeature(type=FeatureType.VISUAL, shape=(self.image_size, self.image_size, 3))
        self.features = {
            ACTION: PolicyFeature(
                type=FeatureType.ACTION,
                shape=(self.world.n_actions,) if self.action_encoding == "onehot" else (1,),
            ),
            "agent_pos": PolicyFeature(type=FeatureType.STATE, shape=(state_dim,)),
        }
        self.features_map = {ACTION: ACTION, "agent_pos": OBS_STATE}
        if cameras is None:
            self.features["pixels"] = image
            self.features_map["pixels"] = OBS_IMAGE
            return
        for camera in cameras:
            self.features[f"pixels/{camera}"] = image
            self.features_map[f"pixels/{camera}"] = f"{OBS_IMAGES}.{camera}"

    def create_envs(
        self, n_envs: int, use_async_envs: bool = False
    ) -> dict[str, dict[int, gym.vector.VectorEnv]]:
        """{task: {0: vector env}}: one suite per task, so results are reported per task."""
        seeds = read_seeds(self.layout_seeds) if self.layout_seeds else None
        return {
            task: {
                0: _vector_env(
                    f"{self.package_name}/{task}",
                    n_envs,
                    use_async_envs,
                    self.gym_kwargs,
                    self.episode_log,
                    seeds,
                )
            }
            for task in self.tasks
        }


@EnvConfig.register_subclass("magical")
@dataclass
class MagicalEnv(SimulatedEnvConfig):
    """MAGICAL-style MatchRegion.

    Args:
        task: one task (`MR-T1D-v0`) or a comma-separated list (`MR-T1-v0,MR-T1D-v0`) for per-task results.
        image_size: side of the square camera images (64 as in the POINT paper, or 96 as in MAGICAL).
        view: `allo` (whole arena), `ego` (turns with the robot) or `both` (two cameras).
        n_distractors: overrides the task's distractor count (the paper tests 0-3 on a model trained with 1).
        render_size: side of the frames `render()` gives for eval videos.
        episode_log, layout_seeds: see `SimulatedEnvConfig`.
    """

    task: str | None = "MR-T1-v0"
    fps: int = FPS
    image_size: int = 64
    view: str = "allo"
    n_distractors: int | None = None
    render_size: int = 256
    features: dict[str, PolicyFeature] = field(default_factory=dict)
    features_map: dict[str, str] = field(default_factory=dict)

    world: ClassVar[WorldSpec] = MAGICAL

    def __post_init__(self):
        self.world.check_view(self.view)
        if self.n_distractors is not None and not 0 <= self.n_distractors <= MAX_DISTRACTORS:
            raise ValueError(f"`n_distractors` must be in [0, {MAX_DISTRACTORS}]. Got {self.n_distractors}.")
        self._check_and_set_features(self.view)

    @property
    def gym_kwargs(self) -> dict:
        kwargs = {"image_size": self.image_size, "view": self.view, "render_size": self.render_size}
        if self.n_distractors is not None:
            kwargs["n_distractors"] = self.n_distractors
        return kwargs


@EnvConfig.register_subclass("point_arm")
@dataclass
class PointArmEnv(SimulatedEnvConfig):
    """The simulated tabletop arm (the POINT paper's real-robot test): two cameras, gripper height and
    finger opening as the state, 8 discrete actions.

    Args:
        task: `PickPlace-v0` (or a comma-separated list of tasks).
        n_distractors: overrides the task's distractor count (1); the paper trains with 1 and tests 0-3.
        image_size: side of both square camera images (64 as in the paper).
        render_size: side of the frames `render()` gives for eval videos (workspace view, gripper inset).
        episode_log, layout_seeds: see `SimulatedEnvConfig`.
    """

    task: str | None = "PickPlace-v0"
    fps: int = ARM_FPS
    n_distractors: int | None = None
    image_size: int = 64
    render_size: int = 256
    features: dict[str, PolicyFeature] = field(default_factory=dict)
    features_map: dict[str, str] = field(default_factory=dict)

    world: ClassVar[WorldSpec] = ARM

    def __post_init__(self):
        if self.n_distractors is not None and not 0 <= self.n_distractors <= ARM_MAX_DISTRACTORS:
            raise ValueError(
                f"`n_distractors` must be in [0, {ARM_MAX_DISTRACTORS}]. Got {self.n_distractors}."
            )
        self._check_and_set_features("allo")

    @property
    def gym_kwargs(self) -> dict:
        kwargs = {"image_size": self.image_size, "render_size": self.render_size}
        if self.n_distractors is not None:
            kwargs["n_distractors"] = self.n_distractors
        return kwargs

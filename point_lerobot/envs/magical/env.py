"""The MatchRegion gymnasium env: a layout, the physics, the cameras and the score put together."""

import math
from typing import Any

import numpy as np
from gymnasium import spaces

from point_lerobot.envs.magical.layout import Layout, sample_layout
from point_lerobot.envs.magical.physics import FPS, N_ACTIONS, World
from point_lerobot.envs.magical.render import Renderer
from point_lerobot.envs.magical.scoring import Scorer
from point_lerobot.envs.magical.tasks import MAX_DISTRACTORS, task_description
from point_lerobot.envs.scored_env import ScoredEnv

VIEWS = ("allo", "ego", "both")
MIN_IMAGE_SIZE = 16


class MatchRegionEnv(ScoredEnv):
    """MAGICAL's MatchRegion: push every green block into the green goal region, ignoring the others.

    ## Action Space
    Discrete(18): id = grip * 9 + move * 3 + turn, with grip 0 open / 1 close, move none / forward /
    backward, turn none / left / right.

    ## Observation Space
    Dict: `pixels`, a (S, S, 3) uint8 camera (`view="allo"` the whole arena, `"ego"` a window that turns
    with the robot), or a dict {"allo", "ego"} of both; `agent_pos`, the robot's x, y, cos and sin of its
    heading (heading 0 faces +y).

    ## Rewards
    The change of `score` each step, so an episode's return is its final score.

    ## Success Criteria
    `info["score"]` = targets in the goal / targets; `info["is_success"]` when it is 1, which also ends
    the episode. `info["magical_score"]` applies MAGICAL's distractor penalty; `info["progress"]` is the
    mean fraction of each target's initial distance to the goal that has been closed.

    ## Reset Arguments
    `seed` draws the layout (goal position and size, robot pose, every block); `options={"layout": L}`
    starts from a given `Layout` instead.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": FPS}

    def __init__(
        self,
        n_targets: int = 1,
        n_distractors: int = 0,
        image_size: int = 64,
        view: str = "allo",
        render_mode: str | None = "rgb_array",
        render_size: int = 256,
    ):
        if not isinstance(n_distractors, int) or not 0 <= n_distractors <= MAX_DISTRACTORS:
            raise ValueError(
                f"`n_distractors` must be an integer in [0, {MAX_DISTRACTORS}]. Got {n_distractors!r}."
            )
        if not isinstance(image_size, int) or image_size < MIN_IMAGE_SIZE:
            raise ValueError(
                f"`image_size` must be an integer >= {MIN_IMAGE_SIZE} (64 or 96). Got {image_size!r}."
            )
        if view not in VIEWS:
            raise ValueError(f"`view` must be one of {list(VIEWS)}. Got {view!r}.")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"`render_mode` must be 'rgb_array' or None. Got {render_mode!r}.")
        self.n_targets, self.n_distractors = n_targets, n_distractors
        self.view, self.render_mode = view, render_mode
        self.cameras = ("allo", "ego") if view == "both" else (view,)
        image = spaces.Box(0, 255, (image_size, image_size, 3), np.uint8)
        pixels = spaces.Dict({c: image for c in self.cameras}) if view == "both" else image
        state = spaces.Box(-1.0, 1.0, (4,), np.float32)
        self.observation_space = spaces.Dict({"pixels": pixels, "agent_pos": state})
        self.action_space = spaces.Discrete(N_ACTIONS)
        self._camera = Renderer(image_size)
        self._big = Renderer(render_size)
        self.layout: Layout | None = None
        self.world: World | None = None

    @property
    def task_description(self) -> str:
        return task_description(self.n_targets, self.n_distractors)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        layout = (options or {}).get("layout")
        if layout is None:
            layout = sample_layout(self.np_random, self.n_targets, self.n_distractors)
        self.layout = layout
        self.world = World(layout.robot, [(b.shape, b.colour, b.x, b.y, b.angle) for b in layout.blocks])
        self._scorer = Scorer(self.world.blocks, layout.goal, layout.goal_colour)
        self._info = self._scorer.info()
        return self._observation(), dict(self._info)

    def _observation(self) -> dict[str, Any]:
        frames = {
            c: self._camera.draw(self.world, self.layout.goal, self.layout.goal_colour, c)
            for c in self.cameras
        }
        body = self.world.robot.body
        x, y = body.position
        state = np.clip(np.array([x, y, math.cos(body.angle), math.sin(body.angle)], dtype=np.float32), -1, 1)
        return {"pixels": frames if self.view == "both" else frames[self.view], "agent_pos": state}

    def render(self) -> np.ndarray:
        """The allocentric camera at `render_size`, for videos and people."""
        return self._big.draw(self.world, self.layout.goal, self.layout.goal_colour, "allo")

"""The PickPlace gymnasium env: a layout, the physics, the two cameras and the score put together."""

from typing import Any

import numpy as np
from gymnasium import spaces

from point_lerobot.envs.arm.layout import Layout, sample_layout
from point_lerobot.envs.arm.physics import FPS, N_ACTIONS, OPEN_MAX, Z_MAX, World
from point_lerobot.envs.arm.render import Renderer
from point_lerobot.envs.arm.scoring import Scorer
from point_lerobot.envs.arm.tasks import MAX_DISTRACTORS
from point_lerobot.envs.scored_env import ScoredEnv

CAMERAS = ("workspace", "gripper")
MIN_IMAGE_SIZE = 16
INSET = 3 / 8
"""Side of the gripper camera's picture-in-picture in `render()`, as a fraction of the frame."""


class PickPlaceEnv(ScoredEnv):
    """The POINT paper's real-robot test in simulation: put the red cube into the green area.

    ## Action Space
    Discrete(8), one per step, as on the paper's robot: 0 / 1 move the gripper +x / -x by 2 cm, 2 / 3 +y /
    -y, 4 / 5 up / down (z), 6 opens the fingers by 1 cm (and releases a held cube), 7 closes them by 1 cm.

    ## Observation Space
    Dict: `pixels` = {"workspace": a fixed camera in front of and above the table, "gripper": a wrist
    camera looking straight down whose view narrows as the gripper descends}, both (S, S, 3) uint8;
    `agent_pos` = (fingertip height z, finger opening) in metres, the proprioception the paper's robot
    gave (x and y are left to the cameras, which is what spatial generalisation is about).

    ## Rewards
    The change of `score` each step, so an episode's return is its final score.

    ## Success Criteria
    `info["score"]` is 1 when the cube rests on the table, released, with its centre inside the green area;
    `info["is_success"]` then, which also ends the episode. `info["progress"]` is the fraction of the
    cube's initial distance to the area that has been closed (1 once placed).

    ## Reset Arguments
    `seed` draws the layout (area position and size, cube pose, each distractor's pose, size, height and
    colour, the gripper's start); `options={"layout": L}` starts from a given `Layout` instead.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": FPS}

    def __init__(
        self,
        n_distractors: int = 1,
        image_size: int = 64,
        render_mode: str | None = "rgb_array",
        render_size: int = 256,
    ):
        if not isinstance(n_distractors, int) or not 0 <= n_distractors <= MAX_DISTRACTORS:
            raise ValueError(
                f"`n_distractors` must be an integer in [0, {MAX_DISTRACTORS}]. Got {n_distractors!r}."
            )
        if not isinstance(image_size, int) or image_size < MIN_IMAGE_SIZE:
            raise ValueError(f"`image_size` must be an integer >= {MIN_IMAGE_SIZE} (64). Got {image_size!r}.")
        if not isinstance(render_size, int) or render_size < MIN_IMAGE_SIZE:
            raise ValueError(f"`render_size` must be an integer >= {MIN_IMAGE_SIZE}. Got {render_size!r}.")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"`render_mode` must be 'rgb_array' or None. Got {render_mode!r}.")
        self.n_distractors, self.render_mode = n_distractors, render_mode
        image = spaces.Box(0, 255, (image_size, image_size, 3), np.uint8)
        state = spaces.Box(np.zeros(2, np.float32), np.array([Z_MAX, OPEN_MAX], np.float32), dtype=np.float32)
        self.observation_space = spaces.Dict(
            {"pixels": spaces.Dict({c: image for c in CAMERAS}), "agent_pos": state}
        )
        self.action_space = spaces.Discrete(N_ACTIONS)
        self._camera = Renderer(image_size)
        self._big, self._inset = (
            Renderer(render_size),
            Renderer(max(MIN_IMAGE_SIZE, int(render_size * INSET))),
        )
        self.layout: Layout | None = None
        self.world: World | None = None

    @property
    def task_description(self) -> str:
        return "pick up the red cube and put it in the green area"

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        layout = (options or {}).get("layout")
        if layout is None:
            layout = sample_layout(self.np_random, self.n_distractors)
        self.layout = layout
        items = [(i.kind, i.colour, i.x, i.y, i.angle, i.size, i.height) for i in layout.items]
        self.world = World(layout.gripper, items)
        self._scorer = Scorer(self.world, layout.area, sum(i.kind != "cube" for i in layout.items))
        self._info = self._scorer.info()
        return self._observation(), dict(self._info)

    def _observation(self) -> dict[str, Any]:
        area, g = self.layout.area, self.world.gripper
        pixels = {
            "workspace": self._camera.draw_workspace(self.world, area),
            "gripper": self._camera.draw_gripper(self.world, area),
        }
        state = np.array([min(max(g.z, 0.0), Z_MAX), min(max(g.opening, 0.0), OPEN_MAX)], dtype=np.float32)
        return {"pixels": pixels, "agent_pos": state}

    def render(self) -> np.ndarray:
        """The workspace camera at `render_size` with the gripper camera inset at the top right."""
        frame = self._big.draw_workspace(self.world, self.layout.area)
        inset = self._inset.draw_gripper(self.world, self.layout.area)
        n = inset.shape[0]
        frame[: n + 2, -n - 2 :] = 255
        frame[1 : n + 1, -n - 1 : -1] = inset
        return frame

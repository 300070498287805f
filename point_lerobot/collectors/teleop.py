"""A person drives an env in a pygame window and keeps or discards each episode; kept ones go through
the recorder into the dataset and the MCAP log.

Held keys are tracked from KEYDOWN/KEYUP events (not `key.get_pressed()`), so a test that posts events
under SDL_VIDEODRIVER=dummy drives exactly the code a person does.
"""

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from point_lerobot.collectors.world import make_env, schema_of
from point_lerobot.data.recorder import EpisodeRecorder, recorded_seeds
from point_lerobot.data.schema import Frame
from point_lerobot.envs.world import WorldSpec
from point_lerobot.seeds import KEYBOARD_START as DEFAULT_SEED

CONTROL_KEYS = {
    "return": "keep the episode",
    "backspace": "discard the episode",
    "r": "restart the same layout",
    "escape": "quit (kept episodes stay)",
}
WINDOW = 512
LINE_HEIGHT = 20
TEXT_COLOURS = ((200, 220, 160), (230, 230, 230), (160, 160, 160))
STATUS_HEIGHT = 4 + LINE_HEIGHT * len(TEXT_COLOURS)


def keys_help(world: WorldSpec) -> str:
    held = ", ".join(f"{k}: {v}" for k, v in world.keyboard.drive_keys.items())
    control = ", ".join(f"{'enter' if k == 'return' else k}: {v}" for k, v in CONTROL_KEYS.items())
    return f"{held}; {control}"


@dataclass(frozen=True)
class TeleopConfig:
    world: WorldSpec
    task: str
    root: Path
    repo_id: str
    seed: int = DEFAULT_SEED
    image_size: int = 64
    view: str = "allo"
    video: bool = False
    mcap: Path | None = None
    resume: bool = False
    action_encoding: str = "id"


class Teleop:
    """One window, one env, one recorder; `run()` loops at the env's frame rate until Esc."""

    def __init__(self, cfg: TeleopConfig):
        import pygame

        self.cfg, self.pg = cfg, pygame
        self.env = make_env(cfg.world, cfg.task, cfg.image_size, cfg.view)
        self.schema = schema_of(cfg.world, self.env, cfg.view, cfg.action_encoding)
        self.keyboard = cfg.world.keyboard
        self.fps = int(self.env.metadata["render_fps"])
        header = {
            "env": cfg.world.name,
            "task_id": cfg.task,
            "image_size": cfg.image_size,
            "view": cfg.view,
            "collector": "keyboard",
        }
        self.recorder = EpisodeRecorder(
            cfg.root,
            cfg.repo_id,
            self.schema,
            self.fps,
            self.env.unwrapped.task_description,
            cfg.world.robot_type,
            video=cfg.video,
            resume=cfg.resume,
            mcap_path=cfg.mcap,
            log_header=header,
        )
        seeds = [s for s in recorded_seeds(cfg.root, cfg.repo_id) if s >= cfg.seed] if cfg.resume else []
        self.next_seed = max(seeds) + 1 if seeds else cfg.seed
        self.held: set[str] = set()
        self.episode = 0

    def _new_episode(self, seed: int | None = None) -> None:
        if seed is None:
            seed, self.next_seed = self.next_seed, self.next_seed + 1
        self.seed = seed
        self.obs, self.info = self.env.reset(seed=seed)
        self.held -= self.keyboard.toggle_keys  # a toggled gripper starts each episode open
        self.recorder.start(seed)
        self.started = self.done = False
        self.step_count = 0

    def _key(self, event) -> bool:
        """Handles one KEYDOWN; returns False to quit."""
        name = self.pg.key.name(event.key)
        if name in self.keyboard.toggle_keys:
            self.held ^= {name}
            self.started = True
        elif name in self.keyboard.drive_keys:
            self.held.add(name)
            self.started = True
        elif name in ("return", "enter") and self.recorder.frames:
            self.recorder.keep()
            self.episode += 1
            self._new_episode()
        elif name == "backspace":
            self.recorder.discard()
            self.episode += 1
            self._new_episode()
        elif name == "r":
            self.recorder.discard()
            self._new_episode(self.seed)
        elif name == "escape":
            return False
        return True

    def _step(self) -> None:
        action = self.keyboard.action(frozenset(self.held))
        obs, _, terminated, truncated, info = self.env.step(action)
        self.recorder.add(
            Frame(
                self.schema.split_pixels(self.obs["pixels"]),
                self.obs["agent_pos"],
                action,
                action,
                float(info["score"]),
                bool(info["is_success"]),
            )
        )
        self.obs, self.info, self.done = obs, info, terminated or truncated
        self.step_count += 1

    def status_lines(self) -> list[str]:
        """The window's text under the scene: the task, where the episode stands, the keys."""
        state = (
            "over: enter keeps, backspace discards"
            if self.done
            else ("driving" if self.started else "press a drive key to start")
        )
        limit = self.env.spec.max_episode_steps if self.env.spec else None
        steps = f"step {self.step_count}" + (f"/{limit} ({limit - self.step_count} left)" if limit else "")
        grip = "closed" if self.keyboard.grip_key in self.held else "open"
        return [
            self.env.unwrapped.task_description,
            f"episode {self.episode}  {steps}  score {self.info['score']:.2f}  gripper {grip}  "
            f"kept {self.recorder.kept}  {state}",
            f"{self.keyboard.line}  enter keep  backspace discard  r restart  esc quit",
        ]

    def _draw(self, screen, font) -> None:
        pg = self.pg
        image = np.ascontiguousarray(self.env.render().swapaxes(0, 1))
        screen.blit(pg.transform.scale(pg.surfarray.make_surface(image), (WINDOW, WINDOW)), (0, 0))
        screen.fill((20, 20, 20), (0, WINDOW, WINDOW, STATUS_HEIGHT))
        for i, (text, colour) in enumerate(zip(self.status_lines(), TEXT_COLOURS, strict=True)):
            screen.blit(font.render(text, True, colour), (6, WINDOW + 4 + LINE_HEIGHT * i))

    def run(self, before_frame: Callable[[int], None] | None = None) -> int:
        """Returns the number of episodes kept; `before_frame(tick)` lets a test post key events."""
        pg = self.pg
        os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
        pg.display.init()
        pg.font.init()
        try:
            screen = pg.display.set_mode((WINDOW, WINDOW + STATUS_HEIGHT))
            pg.display.set_caption(f"{self.cfg.task} -> {self.cfg.root}   " + keys_help(self.cfg.world))
            font, clock = pg.font.Font(None, 20), pg.time.Clock()
            with self.recorder:
                self._new_episode()
                tick, running = 0, True
                while running:
                    if before_frame is not None:
                        before_frame(tick)
                    for event in pg.event.get():
                        if event.type == pg.QUIT:
                            running = False
                        elif event.type == pg.KEYDOWN:
                            running = running and self._key(event)
                        elif (
                            event.type == pg.KEYUP and pg.key.name(event.key) not in self.keyboard.toggle_keys
                        ):
                            self.held.discard(pg.key.name(event.key))
                    if running and self.started and not self.done:
                        self._step()
                    self._draw(screen, font)
                    pg.display.flip()
                    clock.tick(self.fps)
                    tick += 1
            return self.recorder.kept
        finally:
            pg.display.quit()
            pg.font.quit()

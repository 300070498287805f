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

from point_lerobot.data.env_table import EnvEntry
from point_lerobot.data.recorder import EpisodeRecorder, recorded_seeds
from point_lerobot.data.schema import Frame

DEFAULT_SEED = 10_000_000
"""Keyboard layouts start far from the scripted collector's (100000 + 1000 * episode) and from the
evaluation seeds (1000 + i)."""
CONTROL_KEYS = {
    "return": "keep the episode",
    "backspace": "discard the episode",
    "r": "restart the same layout",
    "escape": "quit (kept episodes stay)",
}
WINDOW = 512
STATUS_HEIGHT = 44


def keys_help(entry: EnvEntry) -> str:
    held = ", ".join(f"{k}: {v}" for k, v in entry.drive_keys.items())
    control = ", ".join(f"{'enter' if k == 'return' else k}: {v}" for k, v in CONTROL_KEYS.items())
    return f"{held}; {control}"


@dataclass(frozen=True)
class TeleopConfig:
    entry: EnvEntry
    task: str
    root: Path
    repo_id: str
    seed: int = DEFAULT_SEED
    image_size: int = 64
    view: str = "allo"
    video: bool = False
    mcap: Path | None = None
    resume: bool = False


class Teleop:
    """One window, one env, one recorder; `run()` loops at the env's frame rate until Esc."""

    def __init__(self, cfg: TeleopConfig):
        import pygame

        self.cfg, self.pg = cfg, pygame
        self.env = cfg.entry.make_env(cfg.task, cfg.image_size, cfg.view)
        self.schema = cfg.entry.schema(self.env, cfg.view)
        self.fps = int(self.env.metadata["render_fps"])
        header = {
            "env": cfg.entry.name,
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
            cfg.entry.robot_type,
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
        self.held -= self.cfg.entry.toggle_keys  # a toggled gripper starts each episode open
        self.recorder.start(seed)
        self.started = self.done = False
        self.step_count = 0

    def _key(self, event) -> bool:
        """Handles one KEYDOWN; returns False to quit."""
        name = self.pg.key.name(event.key)
        if name in self.cfg.entry.toggle_keys:
            self.held ^= {name}
            self.started = True
        elif name in self.cfg.entry.drive_keys:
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
        action = self.cfg.entry.action_from_keys(frozenset(self.held))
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

    def _draw(self, screen, font) -> None:
        pg = self.pg
        image = np.ascontiguousarray(self.env.render().swapaxes(0, 1))
        screen.blit(pg.transform.scale(pg.surfarray.make_surface(image), (WINDOW, WINDOW)), (0, 0))
        screen.fill((20, 20, 20), (0, WINDOW, WINDOW, STATUS_HEIGHT))
        state = (
            "over: enter keeps, backspace discards"
            if self.done
            else ("driving" if self.started else "press a drive key to start")
        )
        line = (
            f"episode {self.episode}  step {self.step_count}  score {self.info['score']:.2f}  "
            f"kept {self.recorder.kept}  {state}"
        )
        keys = f"{self.cfg.entry.keys_line}  enter keep  backspace discard  r restart  esc quit"
        screen.blit(font.render(line, True, (230, 230, 230)), (6, WINDOW + 4))
        screen.blit(font.render(keys, True, (160, 160, 160)), (6, WINDOW + 24))

    def run(self, before_frame: Callable[[int], None] | None = None) -> int:
        """Returns the number of episodes kept; `before_frame(tick)` lets a test post key events."""
        pg = self.pg
        os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
        pg.display.init()
        pg.font.init()
        try:
            screen = pg.display.set_mode((WINDOW, WINDOW + STATUS_HEIGHT))
            pg.display.set_caption(f"{self.cfg.task} -> {self.cfg.root}   " + keys_help(self.cfg.entry))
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
                            event.type == pg.KEYUP
                            and pg.key.name(event.key) not in self.cfg.entry.toggle_keys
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

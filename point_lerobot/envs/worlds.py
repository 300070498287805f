"""Every world by its name: one more world is one more entry here."""

from point_lerobot.envs.arm.spec import SPEC as ARM
from point_lerobot.envs.magical.spec import SPEC as MAGICAL
from point_lerobot.envs.world import WorldSpec

WORLDS: dict[str, WorldSpec] = {spec.name: spec for spec in (MAGICAL, ARM)}


def get_world(name: str) -> WorldSpec:
    if name not in WORLDS:
        raise ValueError(f"unknown env {name!r}; known envs: {', '.join(WORLDS)}")
    return WORLDS[name]

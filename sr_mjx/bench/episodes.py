"""Benchmark episodes: one (scene, pick order, pipeline, seed), its picks in order, and the state
it carries between picks (where physics left every object; which were removed). World frame,
poses ``[x y z qx qy qz qw]``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..common.errors import SrMjxError

ORDERS = ("nearest_first", "random")


@dataclass(frozen=True, order=True)
class EpisodeKey:
    scene_id: int
    order: str
    pipeline: str
    seed: int
    seed_pipeline: str = field(default="", compare=False)  # whose seeds it draws (unset: its own pipeline's)

    @property
    def name(self) -> str:
        return self._name(self.pipeline)

    def _name(self, pipeline: str) -> str:
        return f"scene{self.scene_id:03d}-{self.order}-{pipeline}-seed{self.seed}"

    def rng_seed(self, pick_index: int, salt: int = 0) -> int:
        """A seed of its own for each (episode, pick, purpose): perception draws and planning; an
        episode with a ``seed_pipeline`` draws the seeds of that pipeline's episode."""
        h = 0
        for ch in f"{self._name(self.seed_pipeline or self.pipeline)}/{pick_index}/{salt}":
            h = (h * 131 + ord(ch)) % (2**31 - 1)
        return h


def parse_orders(text: str) -> tuple[str, ...]:
    orders = tuple(s.strip() for s in str(text).split(",") if s.strip())
    bad = [o for o in orders if o not in ORDERS]
    if not orders or bad:
        raise SrMjxError(f"unknown pick order(s) {bad or [text]}; expected a comma-separated subset of {', '.join(ORDERS)}")
    return orders


def pick_order(scene, order: str) -> list[str]:
    """The scene's object ids in pick order ``order`` (``nearest_first`` or ``random``)."""
    if order == "nearest_first":
        return list(scene.order_near_to_far)
    if order == "random":
        return list(scene.order_random)
    raise SrMjxError(f"unknown pick order {order!r}; expected one of {', '.join(ORDERS)}")


@dataclass
class EpisodeState:
    """An episode between picks: the scene, the objects' current poses (by body name), the ones
    removed from the table (picked into the bin, or fallen off) and the next pick's index."""

    key: EpisodeKey
    scene: object  # scenes.files.Scene
    order: list[str]
    poses: dict[str, np.ndarray]
    removed: set[str] = field(default_factory=set)
    next_pick: int = 0

    @classmethod
    def start(cls, key: EpisodeKey, scene) -> "EpisodeState":
        return cls(key, scene, pick_order(scene, key.order), {o.object_id: np.asarray(o.pose, float) for o in scene.objects})

    @property
    def done(self) -> bool:
        return self.next_pick >= len(self.order)

    @property
    def target(self) -> str:
        return self.order[self.next_pick]

    def on_table(self) -> list[str]:
        """Object ids still on the table, in the scene's order."""
        return [o.object_id for o in self.scene.objects if o.object_id not in self.removed]

    def table_truth(self, reset_between_picks: bool) -> dict[str, np.ndarray]:
        """The true poses of the objects on the table as this pick finds them: where physics left
        them, or the scene's own poses under ``reset_between_picks``; in the scene's order."""
        source = {o.object_id: np.asarray(o.pose, float) for o in self.scene.objects} if reset_between_picks else self.poses
        return {o: source[o] for o in self.on_table()}

    def replay(self, row: dict, where: str) -> None:
        """Advance past the current pick by its stored record ``row`` (``records.parse_row``'s),
        refused (an error starting with ``where``) when the record is not of this episode's pick:
        another episode's label, another object than the pick order has here, or ids the scene
        does not hold."""
        if row["episode"] != self.key.name:
            raise SrMjxError(f"{where} is labelled episode {row['episode']!r}")
        if self.done or row["object"] != self.target:
            raise SrMjxError(f"{where} records object {row['object']!r}; the episode's pick order has "
                             f"{self.target if not self.done else 'no such pick'!r} there")
        strangers = sorted((set(row["poses_after"]) | set(row["removed_after"])) - set(self.poses))
        if strangers:
            raise SrMjxError(f"{where} names object(s) {strangers} that scene {self.key.scene_id} does not hold")
        self.advance(row["poses_after"], row["removed_after"])

    def advance(self, poses_after: dict, removed_after) -> None:
        """Move past the current pick: the objects' poses after it (id -> pose) and the removed ids."""
        self.poses.update({o: np.asarray(p, float) for o, p in poses_after.items()})
        self.removed = set(removed_after)
        self.next_pick += 1


def episode_keys(scenes, orders, pipeline: str, seeds: int, seed_pipeline: str = "") -> list[EpisodeKey]:
    return sorted(EpisodeKey(s.scene_id, o, pipeline, k, seed_pipeline) for s in scenes for o in orders for k in range(seeds))

"""A demonstration as it was recorded: the arm's motion at 50 Hz and the scene before and after.

Saved as one `.npz` file: the time series as arrays and everything else (perceived states, block
observations, zones) as a JSON document in the `meta` entry.
"""

from __future__ import annotations

import io
import json
import zipfile
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from demoplan.errors import InputError
from demoplan.files import write_atomically
from demoplan.perception.observe import Observation
from demoplan.robots.base import Robot
from demoplan.scene.model import Shape, Zone
from demoplan.world.model import State
from demoplan.world.serialize import state_from_json, state_to_json

SERIES = ("t", "ee_position", "ee_rotation", "joints", "suction")
FORMAT = "demoplan-recording-1"


@dataclass(frozen=True)
class Recording:
    """Time series (N samples) and the perceived scene around them."""

    t: np.ndarray  # (N,) seconds
    ee_position: np.ndarray  # (N, 3)
    ee_rotation: np.ndarray  # (N, 3, 3)
    joints: np.ndarray  # (N, 7)
    suction: np.ndarray  # (N,) bool
    before: State
    after: State
    before_blocks: tuple[Observation, ...]
    after_blocks: tuple[Observation, ...]
    zones: tuple[Zone, ...]
    action: str = "moveObject"
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def rate(self) -> float:
        """Samples per second."""
        return float((len(self.t) - 1) / (self.t[-1] - self.t[0])) if len(self.t) > 1 else 0.0

    def save(self, path: str | Path) -> Path:
        return write_atomically(Path(path), self.to_bytes())

    def to_bytes(self) -> bytes:
        """The `.npz` file's content."""
        meta = {
            "format": FORMAT,
            "action": self.action,
            "before": state_to_json(self.before),
            "after": state_to_json(self.after),
            "before_blocks": [_observation_data(o) for o in self.before_blocks],
            "after_blocks": [_observation_data(o) for o in self.after_blocks],
            "zones": [asdict(z) for z in self.zones],
            "meta": self.meta,
        }
        buffer = io.BytesIO()
        np.savez_compressed(
            buffer,
            t=self.t,
            ee_position=self.ee_position,
            ee_rotation=self.ee_rotation,
            joints=self.joints,
            suction=self.suction,
            meta=np.array(json.dumps(meta)),
        )
        return buffer.getvalue()

    @classmethod
    def load(cls, path: str | Path) -> Recording:
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as archive:
                missing = [k for k in (*SERIES, "meta") if k not in archive.files]
                if missing:
                    raise InputError(
                        path, None, f"not a demonstration recording: missing {', '.join(missing)}"
                    )
                arrays = {k: archive[k] for k in SERIES}
                meta = json.loads(str(archive["meta"]))
        except FileNotFoundError:
            raise InputError(path, None, "no such file") from None
        except (OSError, ValueError, zipfile.BadZipFile, json.JSONDecodeError) as exc:
            raise InputError(
                path, None, f"not a demonstration recording (.npz from `demoplan`): {exc}"
            ) from None
        if meta.get("format") != FORMAT:
            raise InputError(
                path, None, f"unknown recording format {meta.get('format')!r}; expected {FORMAT}"
            )
        n = len(arrays["t"])
        shapes = {
            "ee_position": (n, 3),
            "ee_rotation": (n, 3, 3),
            "joints": (n, 7),
            "suction": (n,),
        }
        for key, shape in shapes.items():
            if arrays[key].shape != shape:
                raise InputError(
                    path, None, f"'{key}' has shape {arrays[key].shape}, expected {shape}"
                )
        try:
            return cls(
                t=arrays["t"],
                ee_position=arrays["ee_position"],
                ee_rotation=arrays["ee_rotation"],
                joints=arrays["joints"],
                suction=arrays["suction"].astype(bool),
                before=state_from_json(meta["before"]),
                after=state_from_json(meta["after"]),
                before_blocks=tuple(_observation(o) for o in meta["before_blocks"]),
                after_blocks=tuple(_observation(o) for o in meta["after_blocks"]),
                zones=tuple(Zone(**z) for z in meta["zones"]),
                action=meta.get("action", "moveObject"),
                meta=meta.get("meta", {}),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(path, None, f"the recording's metadata is incomplete: {exc}") from None


class Recorder:
    """Samples the robot after every control step while attached (50 Hz in the cell)."""

    def __init__(self) -> None:
        self.samples: list[tuple[float, np.ndarray, np.ndarray, np.ndarray, bool]] = []

    def __call__(self, robot: Robot) -> None:
        pose = robot.ee_pose()
        self.samples.append(
            (robot.time, pose.position, pose.rotation, robot.joint_positions(), robot.suction)
        )

    def series(self) -> dict[str, np.ndarray]:
        if not self.samples:
            return {
                "t": np.zeros(0), "ee_position": np.zeros((0, 3)),
                "ee_rotation": np.zeros((0, 3, 3)), "joints": np.zeros((0, 7)),
                "suction": np.zeros(0, bool),
            }  # fmt: skip
        t, position, rotation, joints, suction = zip(*self.samples, strict=True)
        return {
            "t": np.array(t),
            "ee_position": np.array(position),
            "ee_rotation": np.array(rotation),
            "joints": np.array(joints),
            "suction": np.array(suction, dtype=bool),
        }


def recording_from(
    recorder: Recorder,
    before: State,
    after: State,
    before_blocks: Sequence[Observation],
    after_blocks: Sequence[Observation],
    zones: Sequence[Zone],
    **meta: Any,
) -> Recording:
    series = recorder.series()
    return Recording(
        t=series["t"],
        ee_position=series["ee_position"],
        ee_rotation=series["ee_rotation"],
        joints=series["joints"],
        suction=series["suction"],
        before=before,
        after=after,
        before_blocks=tuple(before_blocks),
        after_blocks=tuple(after_blocks),
        zones=tuple(zones),
        meta=dict(meta),
    )


def _observation_data(obs: Observation) -> dict[str, Any]:
    return {**asdict(obs), "shape": obs.shape.value if obs.shape is not None else None}


def _observation(data: dict[str, Any]) -> Observation:
    shape = data.get("shape")
    return Observation(**{**data, "shape": Shape(shape) if shape is not None else None})

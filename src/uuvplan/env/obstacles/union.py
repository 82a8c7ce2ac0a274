"""The union of several obstacle fields."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from uuvplan.env.obstacles._common import FloatArray
from uuvplan.env.obstacles.base import ObstacleField
from uuvplan.errors import DataFormatError


@dataclass(frozen=True, eq=False)
class ObstacleUnion(ObstacleField):
    """All obstacles of several fields (circles concatenated in field order)."""

    fields: Sequence[ObstacleField]

    def __post_init__(self) -> None:
        object.__setattr__(self, "fields", tuple(self.fields))

    @property
    def count(self) -> int:
        return sum(f.count for f in self.fields)

    def circles(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        parts = [f.circles(t) for f in self.fields if f.count]
        if not parts:
            shape = (*np.shape(t), 0)
            return np.zeros(shape), np.zeros(shape), np.zeros(shape)
        return tuple(np.concatenate([p[i] for p in parts], axis=-1) for i in range(3))  # type: ignore[return-value]

    def predicted(self, t_now: float) -> ObstacleUnion:
        return ObstacleUnion(tuple(f.predicted(t_now) for f in self.fields))

    def to_dict(self) -> dict[str, Any]:
        return {"type": "union", "fields": [f.to_dict() for f in self.fields]}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ObstacleUnion:
        """Inverse of :meth:`to_dict`."""
        # The package's dispatcher (serial imports every model, this one included): through the
        # package, when first needed, so the modules form no import circle.
        from uuvplan.env.obstacles import obstacles_from_dict

        try:
            return cls(tuple(obstacles_from_dict(d) for d in data["fields"]))
        except (KeyError, TypeError) as exc:
            raise DataFormatError(f"ObstacleUnion: bad or missing key ({exc}); expected 'fields'") from exc

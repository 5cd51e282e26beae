"""PID gains of a population: ``(B, n)`` arrays of Kp, Ki, Kd, batch first."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pidga.exceptions import ConfigError


def _numbers(value: object, name: str) -> np.ndarray:
    """``value`` as a float array, or a :class:`ConfigError` naming ``name`` (text, ``None``,
    complex numbers and ragged lists are refused)."""
    if value is None:
        raise ConfigError(name, "must be numbers, got None")
    raw = np.asarray(value)
    if raw.dtype.kind not in "biuf":
        raise ConfigError(name, f"must be real numbers, got {raw.dtype.name} values")
    return np.array(raw, dtype=float)


@dataclass(frozen=True)
class Gains:
    """PID gains for B individuals and n joints.

    Attributes:
        kp: Proportional gains ``(B, n)`` [N*m/rad or N/m].
        ki: Integral gains ``(B, n)`` [N*m/(rad*s) or N/(m*s)].
        kd: Derivative gains ``(B, n)`` [N*m*s/rad or N*s/m].
    """

    kp: np.ndarray
    ki: np.ndarray
    kd: np.ndarray

    def __post_init__(self) -> None:
        arrays = []
        for name in ("kp", "ki", "kd"):
            value = _numbers(getattr(self, name), name)
            if value.ndim == 1:
                value = value[None, :]
            if value.ndim != 2:
                raise ConfigError(name, f"must have shape (population, joints), got {value.shape}")
            if not np.all(np.isfinite(value)):
                raise ConfigError(name, "gains must be finite numbers (found nan or inf)")
            value.setflags(write=False)
            arrays.append(value)
        if not (arrays[0].shape == arrays[1].shape == arrays[2].shape):
            raise ConfigError("gains", f"kp, ki, kd shapes differ: {[a.shape for a in arrays]}")
        for name, value in zip(("kp", "ki", "kd"), arrays, strict=True):
            object.__setattr__(self, name, value)

    @property
    def batch(self) -> int:
        """Number of individuals B."""
        return int(self.kp.shape[0])

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.kp.shape[1])

    @classmethod
    def from_vector(cls, vector: Sequence[float] | np.ndarray, n: int | None = None) -> Gains:
        """Build gains from the paper's order ``Kp1, Ki1, Kd1, Kp2, Ki2, Kd2, ...``.

        Args:
            vector: ``(3n,)`` for one individual or ``(B, 3n)`` for a population.
            n: Expected number of joints; checked when given.
        """
        arr = _numbers(vector, "gains")
        if arr.ndim == 1:
            arr = arr[None, :]
        if arr.ndim == 2 and arr.shape[0] == 0:
            raise ConfigError("gains", "need at least one gain set (the batch is empty)")
        if arr.ndim != 2 or arr.shape[1] % 3 != 0 or arr.shape[1] == 0:
            raise ConfigError("gains", f"need 3 values per joint (Kp,Ki,Kd,...), got {arr.shape[-1]} values")
        if n is not None and arr.shape[1] != 3 * n:
            raise ConfigError("gains", f"need {3 * n} values (Kp,Ki,Kd for each of {n} joints), got {arr.shape[1]}")
        per = arr.reshape(arr.shape[0], -1, 3)
        return cls(kp=per[:, :, 0], ki=per[:, :, 1], kd=per[:, :, 2])

    def to_vector(self) -> np.ndarray:
        """Gains in the paper's order, ``(B, 3n)``."""
        return np.stack([self.kp, self.ki, self.kd], axis=2).reshape(self.batch, -1)

    def row(self, index: int) -> Gains:
        """The gains of one individual, as a batch of one."""
        return Gains(self.kp[index : index + 1], self.ki[index : index + 1], self.kd[index : index + 1])

    @classmethod
    def stack(cls, items: Sequence[Gains]) -> Gains:
        """Concatenate several gain batches along the population axis."""
        return cls(
            kp=np.concatenate([g.kp for g in items]),
            ki=np.concatenate([g.ki for g in items]),
            kd=np.concatenate([g.kd for g in items]),
        )

    def by_joint(self, joint_names: Sequence[str], index: int = 0) -> dict[str, dict[str, float]]:
        """One gain set (row ``index``) by joint name: ``{joint: {"kp", "ki", "kd"}}``."""
        if len(joint_names) != self.n:
            raise ConfigError("joint_names", f"{len(joint_names)} names for {self.n} joints of gains")
        return {
            str(name): {"kp": float(self.kp[index, j]), "ki": float(self.ki[index, j]), "kd": float(self.kd[index, j])}
            for j, name in enumerate(joint_names)
        }

    def as_dict(self) -> dict[str, list[list[float]]]:
        """JSON-friendly ``{"kp": [[...]], "ki": ..., "kd": ...}``."""
        return {"kp": self.kp.tolist(), "ki": self.ki.tolist(), "kd": self.kd.tolist()}

"""What an evaluation keeps: each classified trial, the evaluation of one design, and
the trials CSV written from them.

:class:`TrialRecord` and :class:`Evaluation` are the records the store keeps and the jobs
write (``gripopt evaluate --json``, ``trials.csv``); they hold numbers only, so reading one
back needs no simulator and no finger geometry (:mod:`gripopt.evaluation.evaluator` makes
them).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from gripopt.common.perturb import AXES
from gripopt.geometry.finger import EXACT_PIECES
from gripopt.task import Design

#: The collision model of an evaluation stored before evaluations named theirs.
NOT_RECORDED = "not recorded"


@dataclass(frozen=True)
class TrialRecord:
    """One classified trial, with the object's pose in the user's (mesh) frame."""

    index: int
    variant: int
    is_reference: bool
    delta: tuple[float, ...]  # (6,) m, rad
    status: str
    pose_after_close: tuple[float, ...]  # (7,) object (mesh frame) in the TCP frame
    pose_after_motion: tuple[float, ...]
    rotation_error_close: float  # rad, vs the task's grasp orientation
    rotation_error_motion: float
    max_penetration: float  # m
    n_contacts: int
    sim_time: float  # s
    wall_time: float  # s
    epsilon: float = 0.0  # Ferrari–Canny ε of the final contacts (held trials), for W

    def as_dict(self) -> dict:
        return {
            "index": self.index,
            "variant": self.variant,
            "is_reference": self.is_reference,
            "delta": dict(zip(AXES, self.delta)),
            "status": self.status,
            "pose_after_close": list(self.pose_after_close),
            "pose_after_motion": list(self.pose_after_motion),
            "rotation_error_close": self.rotation_error_close,
            "rotation_error_motion": self.rotation_error_motion,
            "max_penetration": self.max_penetration,
            "n_contacts": self.n_contacts,
            "sim_time": self.sim_time,
            "wall_time": self.wall_time,
            "epsilon": self.epsilon,
        }

    @classmethod
    def from_dict(cls, document: dict) -> TrialRecord:
        """Rebuild a record from :meth:`as_dict` output (e.g. read back from the store)."""
        return cls(
            index=document["index"],
            variant=document["variant"],
            is_reference=document["is_reference"],
            delta=tuple(document["delta"][axis] for axis in AXES),
            status=document["status"],
            pose_after_close=tuple(document["pose_after_close"]),
            pose_after_motion=tuple(document["pose_after_motion"]),
            rotation_error_close=document["rotation_error_close"],
            rotation_error_motion=document["rotation_error_motion"],
            max_penetration=document["max_penetration"],
            n_contacts=document["n_contacts"],
            sim_time=document["sim_time"],
            wall_time=document["wall_time"],
            epsilon=document.get("epsilon", 0.0),
        )


@dataclass(frozen=True)
class Evaluation:
    """Everything an engineer decides by for one design on one trial set."""

    design: Design
    indices: dict[str, float]  # S C A W R T V K, each in [0, 1] (R is NaN when not computed)
    objective: float
    counts: dict[str, int]  # perturbed trials per status
    fractions: dict[str, float]
    intervals: dict[str, tuple[float, float]]  # 95 % intervals (S)
    n_trials: int  # perturbed trials (references excluded)
    seed: int
    trial_set_hash: str
    key: str  # content hash of (physics, object, design, trial set)
    finger_volume: float  # m^3 of one finger
    zero_reasons: tuple[str, ...] = ()  # why f = 0: one sentence per zero weighted index
    n_approach_poses: int = 0  # distinct approach poses sampled (C's denominator)
    records: tuple[TrialRecord, ...] = field(repr=False, default=())
    #: How the fingers became collision shapes: ``exact`` or the fallbacks taken
    #: (geometry.finger.collision_model_name); ``not recorded`` in results stored before
    #: the name was kept.
    collision_model: str = EXACT_PIECES

    def document(self, with_trials: bool = True) -> dict:
        """The JSON document of ``gripopt evaluate --json``."""
        doc = {
            "design": {"family": self.design.family, **self.design.values()},
            "counts": self.counts,
            "fractions": self.fractions,
            "n_trials": self.n_trials,
            "seed": self.seed,
            "trial_set": self.trial_set_hash,
            "key": self.key,
            "indices": {k: (None if math.isnan(v) else v) for k, v in self.indices.items()},
            "intervals": {k: list(v) for k, v in self.intervals.items()},
            "objective": self.objective,
            "finger_volume": self.finger_volume,
            "zero_reasons": list(self.zero_reasons),
            "n_approach_poses": self.n_approach_poses,
            "collision_model": self.collision_model,
        }
        if with_trials:
            doc["trials"] = [r.as_dict() for r in self.records]
        return doc

    @classmethod
    def from_document(
        cls, document: dict, design: Design, records: tuple[TrialRecord, ...] = ()
    ) -> Evaluation:
        """Rebuild an evaluation from :meth:`document` output and its stored trials."""
        return cls(
            design=design,
            indices={k: math.nan if v is None else v for k, v in document["indices"].items()},
            objective=document["objective"],
            counts=document["counts"],
            fractions=document["fractions"],
            intervals={k: tuple(v) for k, v in document["intervals"].items()},
            n_trials=document["n_trials"],
            seed=document["seed"],
            trial_set_hash=document["trial_set"],
            key=document["key"],
            finger_volume=document["finger_volume"],
            zero_reasons=tuple(document.get("zero_reasons", ())),
            n_approach_poses=document.get("n_approach_poses", 0),
            records=records,
            collision_model=document.get("collision_model", NOT_RECORDED),
        )


TRIALS_CSV_COLUMNS = (
    "index",
    "variant",
    "is_reference",
    "status",
    "x_m",
    "y_m",
    "z_m",
    "Rx_rad",
    "Ry_rad",
    "Rz_rad",
    "rotation_error_close_rad",
    "rotation_error_motion_rad",
    "max_penetration_m",
    "collision_model",
)


def trial_rows(trials: Sequence[dict], collision_model: str) -> list[dict]:
    """One row per trial, keyed by :data:`TRIALS_CSV_COLUMNS`, from
    :meth:`TrialRecord.as_dict` dicts; ``collision_model`` is the evaluation's."""
    return [
        dict(
            zip(
                TRIALS_CSV_COLUMNS,
                (
                    t["index"],
                    t["variant"],
                    int(t["is_reference"]),
                    t["status"],
                    *(t["delta"][axis] for axis in AXES),
                    t["rotation_error_close"],
                    t["rotation_error_motion"],
                    t["max_penetration"],
                    collision_model,
                ),
            )
        )
        for t in trials
    ]


def trials_csv(trials: Sequence[dict], collision_model: str) -> str:
    """``trials.csv``: :func:`trial_rows` as CSV (SI units in the header)."""
    lines = [",".join(TRIALS_CSV_COLUMNS)]
    for row in trial_rows(trials, collision_model):
        lines.append(",".join(v if isinstance(v, str) else repr(v) for v in row.values()))
    return "\n".join(lines) + "\n"

"""The engine interface: one :class:`TrialSpec` in, one :class:`TrialResult` out, per engine.

Two engines run the same protocol (:mod:`gripopt.sim.protocol`): ``"pybullet"``
(:mod:`gripopt.sim.trial`, the project's engine and the default) and ``"mujoco"``
(:mod:`gripopt.sim.mujoco_trial`, the second opinion of ``gripopt crosscheck``). Callers
name the engine; nothing outside ``gripopt.sim`` imports either of them.
"""

from __future__ import annotations

from collections.abc import Sequence

from gripopt.sim.protocol import Watch
from gripopt.sim.spec import TrialResult, TrialSpec

ENGINES = ("pybullet", "mujoco")
DEFAULT_ENGINE = "pybullet"


def _check(engine: str) -> None:
    if engine not in ENGINES:
        raise ValueError(f"unknown engine {engine!r}; expected one of {', '.join(ENGINES)}")


def run_trial(
    spec: TrialSpec, engine: str = DEFAULT_ENGINE, watch: Watch | None = None
) -> TrialResult:
    """Simulate one grasp trial on ``engine`` ("pybullet" | "mujoco"); ``watch(attempt)``
    sees each attempt's phases and steps (:data:`gripopt.sim.protocol.Watch`)."""
    _check(engine)
    if engine == "mujoco":
        from gripopt.sim import mujoco_trial

        return mujoco_trial.run_trial(spec, watch)
    from gripopt.sim import trial

    return trial.run_trial(spec, watch)


def run_trials(specs: Sequence[TrialSpec], engine: str = DEFAULT_ENGINE) -> list[TrialResult]:
    """A chunk of trials on ``engine``; bit-identical to ``run_trial`` on each spec."""
    _check(engine)
    if engine == "mujoco":
        from gripopt.sim import mujoco_trial

        return mujoco_trial.run_trials(specs)
    from gripopt.sim import trial

    return trial.run_trials(specs)


def engine_version(engine: str) -> str:
    """``"name version"`` of an engine, as it enters every evaluation key."""
    _check(engine)
    if engine == "mujoco":
        from gripopt.sim import mujoco_trial

        return f"mujoco {mujoco_trial.version()}"
    from importlib.metadata import version

    return f"pybullet {version('pybullet')}"

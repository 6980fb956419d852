"""Headless pictures of a grasp trial (pybullet TinyRenderer), for reports and debugging.

The frames come from the very protocol of :func:`gripopt.sim.trial.run_trial` -- the
renderer only hooks a per-step callback into it -- so what is drawn is what is scored
(at the spec's timestep; the invalid-retry is not replayed).
"""

from __future__ import annotations

import numpy as np

from gripopt.sim import bodies, world
from gripopt.sim.spec import TrialSpec
from gripopt.sim.trial import simulate

# Both cameras look at the TCP and follow it through the lift and the motion sequence;
# directions of the eye from the TCP (scaled by the camera distance) and the up vector
# per view.
VIEWS = (
    ((0.0, -1.0, 0.0), (0.0, 0.0, 1.0)),  # side view along the finger width: closing, slip
    ((0.67, -0.67, 0.5), (0.0, 0.0, 1.0)),  # oblique view from above
)
FIELD_OF_VIEW = 40.0
"""deg, vertical field of view of both cameras."""


def render_trial(
    spec: TrialSpec,
    n_frames: int = 24,
    size: tuple[int, int] = (320, 240),
    camera_distance: float = 0.3,
    moments: list[tuple[float, tuple[float, float, float]]] | None = None,
) -> list[np.ndarray]:
    """Replay a trial and return RGB frames, two viewpoints side by side.

    Parameters
    ----------
    spec : TrialSpec
    n_frames : int
        Frames wanted, evenly spaced over the trial's steps (an interfering start: 1
        frame).
    size : (int, int), pixels
        (width, height) of ONE viewpoint.
    camera_distance : float, m
        Distance of both cameras from the TCP (a few part diameters frames the part).
    moments : list or None
        When given, receives per frame its simulated time (s) and the TCP's position in
        the world (m): what a caption needs to name the phase.

    Returns
    -------
    list of (height, 2 * width, 3) uint8
    """
    width, height = size
    n_frames = max(1, int(n_frames))
    # A trial is deterministic: a first run without pictures gives the steps the replay
    # takes, which the skipped cruises and approach make far fewer than the protocol's
    # longest. Rounded down, so that the last frame falls within them.
    n_steps = simulate(spec, spec.timestep, is_visual=True).n_steps
    interval = max(1, n_steps // max(1, n_frames - 1))
    frames: list[np.ndarray] = []

    def capture(client: int, sim_time: float, tcp: world.Pose) -> None:
        step = int(round(sim_time / spec.timestep))
        if step % interval or len(frames) >= n_frames:
            return
        target = np.asarray(tcp.position)
        views = [
            world.camera_image(
                client,
                width,
                height,
                target + camera_distance * np.asarray(direction),
                target,
                up,
                FIELD_OF_VIEW,
            )
            for direction, up in VIEWS
        ]
        frames.append(np.concatenate(views, axis=1))
        if moments is not None:
            moments.append((sim_time, tuple(float(v) for v in tcp.position)))

    result = simulate(spec, spec.timestep, on_step=capture, is_visual=True)
    if result.status == "interference":
        # No step was taken; show the start pose that interferes.
        with world.connect() as client:
            simulate(spec, spec.timestep, is_visual=True, client=client)
            capture(client, 0.0, world.Pose((0.0, 0.0, 0.0), bodies.TCP_ORIENTATION))
    return frames

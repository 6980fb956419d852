"""Trial sets: which perturbed grasps of which part variant an evaluation simulates.

docs/concepts.md. A trial set is generated once per run from the seed and reused for every
design (common random numbers): differences between designs are then not sampling
noise. A perturbation δ = (x, y, z, Rx, Ry, Rz) (m, rad; XYZ fixed-axis rotation) is
applied in the object frame to the object's pose relative to the TCP.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import warnings
from dataclasses import dataclass

import numpy as np

AXES = ("x", "y", "z", "Rx", "Ry", "Rz")
TRUNCATION = (
    3.0  # Gaussian perturbations are truncated at ±3σ (a vision system's outliers are rejected)
)


def make_rng(seed: int) -> np.random.Generator:
    """The one seeding path: every stochastic function takes the Generator this returns."""
    return np.random.default_rng(seed)


@dataclass(frozen=True, eq=False)
class TrialSet:
    """Perturbed grasps over variants, plus one unperturbed reference per variant.

    Trials are ordered variant by variant; within a variant the reference comes first.
    """

    variants: np.ndarray  # (n,) int, 0 = nominal part, i = the i-th variant
    deltas: np.ndarray  # (n, 6) perturbation, m and rad
    is_reference: np.ndarray  # (n,) bool
    bounds: np.ndarray  # (6,) the generator's bounds (half-range or σ)
    distribution: str  # "uniform" | "gaussian"
    generator: str
    seed: int

    def __len__(self) -> int:
        return len(self.variants)

    @property
    def axes_perturbed(self) -> np.ndarray:
        """(6,) bool: the axes with a non-zero bound."""
        return self.bounds > 0

    def subset(self, mask: np.ndarray) -> TrialSet:
        """The trials where ``mask`` (n,) bool is true, in order (same generator)."""
        mask = np.asarray(mask, dtype=bool)
        return dataclasses.replace(
            self,
            variants=self.variants[mask],
            deltas=self.deltas[mask],
            is_reference=self.is_reference[mask],
        )

    def digest(self) -> str:
        """Content hash of the trial set (part of every evaluation's key)."""
        digest = hashlib.sha256()
        for array in (self.variants, self.deltas, self.is_reference):
            digest.update(np.ascontiguousarray(array).tobytes())
        return digest.hexdigest()


def perturbations(
    generator: str,
    bounds: np.ndarray,
    distribution: str,
    n_samples: int,
    rng: np.random.Generator,
    sweep_points: int = 11,
) -> np.ndarray:
    """Draw perturbations δ, (k, 6) m and rad.

    Parameters
    ----------
    generator : {"sobol", "random", "sweep", "factorial"}
        ``sobol`` (scrambled, quasi-random) and ``random`` draw ``n_samples``; ``sweep``
        offsets one axis at a time over ``sweep_points`` values in [-bound, bound];
        ``factorial`` takes every ±bound combination of the perturbed axes (2^k).
    bounds : (6,) float
        Half-range (uniform) or σ (Gaussian) per axis x, y, z, Rx, Ry, Rz; 0 = fixed.
    distribution : {"uniform", "gaussian"}
        Used by ``sobol`` and ``random``.
    """
    bounds = np.asarray(bounds, float)
    active = np.flatnonzero(bounds > 0)
    if len(active) == 0:
        return np.zeros((n_samples if generator in ("sobol", "random") else 1, 6))
    if generator == "sweep":
        rows = []
        for axis in active:
            for offset in np.linspace(-bounds[axis], bounds[axis], sweep_points):
                row = np.zeros(6)
                row[axis] = offset
                rows.append(row)
        return np.array(rows)
    if generator == "factorial":
        signs = np.array(list(itertools.product((-1.0, 1.0), repeat=len(active))))
        deltas = np.zeros((len(signs), 6))
        deltas[:, active] = signs * bounds[active]
        return deltas
    if generator == "sobol":
        # Imported here: scipy.stats is the slowest import of a worker, which never draws.
        from scipy.stats import qmc

        sampler = qmc.Sobol(d=len(active), scramble=True, rng=rng)
        with warnings.catch_warnings():
            # Any n is fine here: the balance of 2^m points is a bonus, not a requirement.
            warnings.filterwarnings(
                "ignore", message="The balance properties", category=UserWarning
            )
            unit = sampler.random(n_samples)
    elif generator == "random":
        unit = rng.random((n_samples, len(active)))
    else:
        raise ValueError(f"unknown generator {generator!r}")
    if distribution == "uniform":
        scaled = (2.0 * unit - 1.0) * bounds[active]
    elif distribution == "gaussian":
        # Inverse CDF of the normal truncated at ±TRUNCATION σ.
        from scipy.stats import norm

        low = norm.cdf(-TRUNCATION)
        scaled = norm.ppf(low + unit * (1 - 2 * low)) * bounds[active]
    else:
        raise ValueError(f"unknown distribution {distribution!r}")
    deltas = np.zeros((n_samples, 6))
    deltas[:, active] = scaled
    return deltas


#: Generators whose trial set the bounds alone fix: the seed draws nothing, so no other
#: set of the same kind exists (a validation cannot draw a fresh one).
SEEDLESS_GENERATORS = ("sweep", "factorial")


def for_every_variant(per_variant: np.ndarray, n_variants: int) -> dict[str, np.ndarray]:
    """The layout of every trial set: the same (n, 6) deltas for each variant in turn, the
    first of each (zero) its reference. Returns ``variants``, ``deltas`` and
    ``is_reference``, the fields of :class:`TrialSet` it fixes."""
    n = len(per_variant)
    return {
        "variants": np.repeat(np.arange(n_variants), n),
        "deltas": np.tile(per_variant, (n_variants, 1)),
        "is_reference": np.tile(np.arange(n) == 0, n_variants),
    }


def trial_set(
    n_variants: int,
    generator: str,
    bounds: np.ndarray,
    distribution: str,
    n_samples: int,
    seed: int,
    sweep_points: int = 11,
    scale: float = 1.0,
) -> TrialSet:
    """The trial set of a run: the same perturbations for every variant, plus references.

    ``scale`` multiplies the bounds (the robustness set R uses ``robustness_scale``); a
    scaled set draws from its own stream so it is not the nominal set stretched.
    """
    stream = 0 if scale == 1.0 else 1
    rng = make_rng(np.random.SeedSequence([seed, stream]).generate_state(1)[0])
    scaled_bounds = np.asarray(bounds, float) * scale
    deltas = perturbations(generator, scaled_bounds, distribution, n_samples, rng, sweep_points)
    return TrialSet(
        **for_every_variant(np.vstack([np.zeros((1, 6)), deltas]), n_variants),
        bounds=scaled_bounds,
        distribution=distribution,
        generator=generator,
        seed=seed,
    )

"""Tracking metrics: the paper's per-step RMSE / NLL / entropy and the reference code's aggregation.

Two families live here, because the paper's text and the numbers in its Table come from different
computations (see docs/deviations.md):

* **Paper formulas** (section "Episode-Averaged Results"), one value per timestep over the detected set
  I^(D); undetected existing targets count as N(0, Sigma_bar):
  ``step_metrics`` (one step, the env calls it every step) and ``batch_step_metrics`` (a whole episode).
* **Reference terms** (``evals/eval_core.py`` of the released code): per slot squared error, NLL and
  differential entropy of the raw Kalman belief with eigenvalues clipped to [1e-3^2, 250^2];
  ``reference_step_terms``. ``reference_target_averages`` + ``pool_targets`` is the notebook aggregation
  that reproduces the paper's Table (per-target time average over *all* timesteps, pooled over targets,
  population std); ``reference_episode_means`` is what the released eval scripts print.

Pure numpy, no torch / lerobot imports. Units: world pixels.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

_LOG_2PI = math.log(2.0 * math.pi)
_LOG_2PI_E = math.log(2.0 * math.pi * math.e)
# Reference clipping (eval_core.clip_cov2d): eigenvalues in [1e-3^2, cap^2], then + 1e-9 I.
_REF_EIG_MIN = 1e-3**2
_REF_JITTER = 1e-9


@dataclass(frozen=True)
class StepMetrics:
    """The paper's per-step metrics (lower is better).

    ``rmse``: mean Euclidean error ||y - mu|| over the detected set (the paper's formula, which despite its
    name averages norms, not squares); NaN when nothing is detected. ``nll``: sum over existing targets of
    -log N(y | mu, Sigma) (detected) or -log N(y | 0, Sigma_bar) (undetected). ``entropy``: sum of
    log det Sigma over detected targets plus (N_y - |I^(D)|) log det Sigma_bar (the paper's formula uses
    log det, not the differential entropy). ``n_detected`` = |I^(D)|.
    """

    rmse: float
    nll: float
    entropy: float
    n_detected: int


@dataclass(frozen=True)
class ReferenceTerms:
    """Per-slot terms of the reference evaluation, arrays of shape (..., K); NaN for non-existent slots."""

    sq_error: np.ndarray
    nll: np.ndarray
    entropy: np.ndarray


@dataclass(frozen=True)
class EpisodeSeries:
    """``batch_step_metrics`` output: the per-step paper metrics of a whole episode, arrays (T,)."""

    rmse: np.ndarray
    nll: np.ndarray
    entropy: np.ndarray
    n_detected: np.ndarray


@dataclass(frozen=True)
class TargetAverages:
    """Per-target time averages of one episode (reference notebook), arrays (n_targets,)."""

    rmse: np.ndarray
    nll: np.ndarray
    entropy: np.ndarray


@dataclass(frozen=True)
class Summary:
    """mean ± std over ``n`` finite values (``ddof`` as used for the std); NaN mean/std when n == 0."""

    mean: float
    std: float
    n: int
    ddof: int


def _check_sigma_bar(sigma_bar_px: float) -> float:
    value = float(sigma_bar_px)
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f"sigma_bar_px must be a finite positive number, got {sigma_bar_px!r}")
    return value


def step_metrics(
    target_pos: np.ndarray,
    exists: np.ndarray,
    mu: np.ndarray,
    cov: np.ndarray,
    detected: np.ndarray,
    sigma_bar_px: float,
) -> StepMetrics:
    """The paper's per-step RMSE / NLL / entropy for one timestep.

    target_pos (K, 2) true positions (rows of non-existent slots are ignored, may be NaN), exists (K,)
    bool, mu (K, 2), cov (K, 2, 2), detected (K,) bool = I^(D) (slots that do not exist are ignored),
    Sigma_bar = sigma_bar_px**2 * I.
    """
    s2 = _check_sigma_bar(sigma_bar_px) ** 2
    # A scalar loop over the K (<= ~10) slots: numpy's per-call overhead makes the vectorised version
    # ~8x slower at K = 6 (measured: docs/benchmarks.md, "Cost of the metrics"); batch_step_metrics is
    # the vectorised (T, K) form.
    pos = np.asarray(target_pos, dtype=np.float64).tolist()
    ex = np.asarray(exists, dtype=bool).tolist()
    means = np.asarray(mu, dtype=np.float64).tolist()
    covs = np.asarray(cov, dtype=np.float64).tolist()
    det_flags = np.asarray(detected, dtype=bool).tolist()
    if not (len(pos) == len(ex) == len(means) == len(covs) == len(det_flags)):
        raise ValueError(
            "step_metrics: target_pos, exists, mu, cov and detected must have the same number of slots, got "
            f"{len(pos)}, {len(ex)}, {len(means)}, {len(covs)}, {len(det_flags)}"
        )
    logdet_bar = math.log(s2 * s2)
    nll = 0.0
    entropy = 0.0
    err_sum = 0.0
    n_det = 0
    for j, slot_exists in enumerate(ex):
        if not slot_exists:
            continue
        yx, yy = pos[j]
        if det_flags[j]:
            (a, b), (_, d) = covs[j]
            dx = yx - means[j][0]
            dy = yy - means[j][1]
            det = a * d - b * b
            if not det > 0.0:
                raise ValueError(f"step_metrics: cov[{j}] is not positive definite (det = {det!r})")
            logdet = math.log(det)
            nll += 0.5 * ((d * dx * dx - 2.0 * b * dx * dy + a * dy * dy) / det + logdet) + _LOG_2PI
            entropy += logdet
            err_sum += math.hypot(dx, dy)
            n_det += 1
        else:
            nll += 0.5 * ((yx * yx + yy * yy) / s2 + logdet_bar) + _LOG_2PI
            entropy += logdet_bar
    rmse = err_sum / n_det if n_det else math.nan
    return StepMetrics(rmse=rmse, nll=nll, entropy=entropy, n_detected=n_det)


def batch_step_metrics(
    target_pos: np.ndarray,
    exists: np.ndarray,
    mu: np.ndarray,
    cov: np.ndarray,
    detected: np.ndarray,
    sigma_bar_px: float,
) -> EpisodeSeries:
    """``step_metrics`` for T timesteps at once: inputs (T, K, 2), (T, K), (T, K, 2), (T, K, 2, 2), (T, K)."""
    s2 = _check_sigma_bar(sigma_bar_px) ** 2
    pos = np.asarray(target_pos, dtype=np.float64)
    ex = np.asarray(exists, dtype=bool)
    m = np.asarray(mu, dtype=np.float64)
    c = np.asarray(cov, dtype=np.float64)
    det_set = np.asarray(detected, dtype=bool) & ex
    und = ex & ~det_set
    if pos.ndim != 3 or c.shape != (*pos.shape, 2) or m.shape != pos.shape or ex.shape != pos.shape[:2]:
        raise ValueError(
            "batch_step_metrics: expected target_pos (T, K, 2), exists (T, K), mu (T, K, 2), "
            f"cov (T, K, 2, 2); got {pos.shape}, {ex.shape}, {m.shape}, {c.shape}"
        )
    dx = np.where(det_set, pos[..., 0] - m[..., 0], 0.0)
    dy = np.where(det_set, pos[..., 1] - m[..., 1], 0.0)
    a, b, d = c[..., 0, 0], c[..., 0, 1], c[..., 1, 1]
    det = np.where(det_set, a * d - b * b, 1.0)
    if np.any(det <= 0.0):
        t, j = np.argwhere(det <= 0.0)[0]
        raise ValueError(f"batch_step_metrics: cov[{t}, {j}] is not positive definite")
    logdet = np.log(det)
    maha = (d * dx * dx - 2.0 * b * dx * dy + a * dy * dy) / det
    nll_det = np.where(det_set, 0.5 * (maha + logdet) + _LOG_2PI, 0.0)
    logdet_bar = math.log(s2 * s2)
    yx = np.where(und, pos[..., 0], 0.0)
    yy = np.where(und, pos[..., 1], 0.0)
    nll_und = np.where(und, 0.5 * ((yx * yx + yy * yy) / s2 + logdet_bar) + _LOG_2PI, 0.0)
    n_det = det_set.sum(axis=1)
    err = np.where(det_set, np.hypot(dx, dy), 0.0).sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        rmse = np.where(n_det > 0, err / np.maximum(n_det, 1), np.nan)
    entropy = np.where(det_set, logdet, 0.0).sum(axis=1) + und.sum(axis=1) * logdet_bar
    return EpisodeSeries(
        rmse=rmse, nll=(nll_det + nll_und).sum(axis=1), entropy=entropy, n_detected=n_det.astype(np.int64)
    )


def reference_step_terms(
    target_pos: np.ndarray,
    exists: np.ndarray,
    mu: np.ndarray,
    cov: np.ndarray,
    cov_cap_px: float = 250.0,
) -> ReferenceTerms:
    """Per-slot terms of the released evaluation (``evals/eval_core.py``) on the raw Kalman belief.

    Shapes (..., K, 2), (..., K), (..., K, 2), (..., K, 2, 2); any leading dims (one step or a whole
    episode). The covariance S is the symmetric part of ``cov`` with eigenvalues clipped to
    [1e-3^2, cov_cap_px^2] plus 1e-9 I; sq_error = ||y - mu||^2, nll = (d' S^-1 d + log det S) / 2 + log 2 pi,
    entropy = log det(2 pi e S) / 2. Non-existent slots are NaN.
    """
    cap = float(cov_cap_px)
    if not (math.isfinite(cap) and cap > 0.0):
        raise ValueError(f"cov_cap_px must be a finite positive number, got {cov_cap_px!r}")
    pos = np.asarray(target_pos, dtype=np.float64)
    m = np.asarray(mu, dtype=np.float64)
    c = np.asarray(cov, dtype=np.float64)
    ex = np.asarray(exists, dtype=bool)
    if m.shape != pos.shape or c.shape != (*pos.shape, 2) or ex.shape != pos.shape[:-1]:
        raise ValueError(
            "reference_step_terms: expected target_pos (..., K, 2), exists (..., K), mu (..., K, 2), "
            f"cov (..., K, 2, 2); got {pos.shape}, {ex.shape}, {m.shape}, {c.shape}"
        )
    d = pos - m
    a = c[..., 0, 0]
    b = 0.5 * (c[..., 0, 1] + c[..., 1, 0])
    dd = c[..., 1, 1]
    # Closed-form eigen decomposition of the symmetric 2x2 [[a, b], [b, dd]]; phi is the angle of the
    # eigenvector of the larger eigenvalue.
    half_tr = 0.5 * (a + dd)
    rad = np.hypot(0.5 * (a - dd), b)
    lam1 = np.clip(half_tr + rad, _REF_EIG_MIN, cap * cap) + _REF_JITTER
    lam2 = np.clip(half_tr - rad, _REF_EIG_MIN, cap * cap) + _REF_JITTER
    phi = 0.5 * np.arctan2(2.0 * b, a - dd)
    cphi, sphi = np.cos(phi), np.sin(phi)
    p1 = cphi * d[..., 0] + sphi * d[..., 1]
    p2 = -sphi * d[..., 0] + cphi * d[..., 1]
    logdet = np.log(lam1) + np.log(lam2)
    sq = d[..., 0] ** 2 + d[..., 1] ** 2
    nll = 0.5 * (p1 * p1 / lam1 + p2 * p2 / lam2 + logdet) + _LOG_2PI
    entropy = _LOG_2PI_E + 0.5 * logdet
    nan = np.nan
    return ReferenceTerms(
        sq_error=np.where(ex, sq, nan), nll=np.where(ex, nll, nan), entropy=np.where(ex, entropy, nan)
    )


def reference_target_averages(terms: ReferenceTerms, exists: np.ndarray) -> TargetAverages:
    """Per-target time averages of one episode, as the notebook that produced the paper's Table.

    ``terms`` holds (T, K) arrays over all recorded timesteps (spawn state included), ``exists`` (K,) or
    (T, K). For every slot that exists at some step: over the timesteps where it exists and the term is
    finite, rmse = sqrt(mean sq_error), nll = mean nll, entropy = mean entropy. Undetected timesteps count
    (there mu is the prior mean and S the clipped prior), which is why this metric barely separates methods.
    """
    sq = np.asarray(terms.sq_error, dtype=np.float64)
    if sq.ndim != 2:
        raise ValueError(f"reference_target_averages: terms must be (T, K) arrays, got shape {sq.shape}")
    ex = np.broadcast_to(np.asarray(exists, dtype=bool), sq.shape)
    out: dict[str, list[float]] = {"rmse": [], "nll": [], "entropy": []}
    for k in np.flatnonzero(ex.any(axis=0)):
        for name, values in (("rmse", sq), ("nll", terms.nll), ("entropy", terms.entropy)):
            col = np.asarray(values, dtype=np.float64)[:, k]
            col = col[ex[:, k] & np.isfinite(col)]
            mean = float(col.mean()) if col.size else math.nan
            out[name].append(math.sqrt(mean) if name == "rmse" else mean)
    return TargetAverages(
        rmse=np.asarray(out["rmse"]), nll=np.asarray(out["nll"]), entropy=np.asarray(out["entropy"])
    )


def reference_episode_means(terms: ReferenceTerms, exists: np.ndarray) -> dict[str, float]:
    """What the released eval scripts print per episode: means over all existing (t, k) pairs.

    ``rmse`` = sqrt(mean sq_error), ``nll`` and ``entropy`` = plain means over
    the same pairs, as the released eval scripts compute them.
    """
    sq = np.asarray(terms.sq_error, dtype=np.float64)
    ex = np.broadcast_to(np.asarray(exists, dtype=bool), sq.shape)
    result: dict[str, float] = {}
    for name, values in (("rmse", sq), ("nll", terms.nll), ("entropy", terms.entropy)):
        arr = np.asarray(values, dtype=np.float64)
        sel = arr[ex & np.isfinite(arr)]
        mean = float(sel.mean()) if sel.size else math.nan
        result[name] = math.sqrt(mean) if name == "rmse" else mean
    return result


def paper_episode_means(series: EpisodeSeries) -> dict[str, float]:
    """Episode value of the paper's formulas: time average of the per-step metrics.

    RMSE averages only the timesteps with at least one detected target (NaN if there were none).
    """
    rmse = np.asarray(series.rmse, dtype=np.float64)
    finite = rmse[np.isfinite(rmse)]
    return {
        "rmse": float(finite.mean()) if finite.size else math.nan,
        "nll": float(np.mean(series.nll)),
        "entropy": float(np.mean(series.entropy)),
    }


def summarize(values: Sequence[float] | np.ndarray, ddof: int = 0) -> Summary:
    """mean ± std of the finite entries (``ddof`` = 0: population std, as ``np.std`` in the reference)."""
    if ddof not in (0, 1):
        raise ValueError(f"ddof must be 0 or 1, got {ddof!r}")
    arr = np.asarray(values, dtype=np.float64).ravel()
    arr = arr[np.isfinite(arr)]
    n = int(arr.size)
    if n == 0:
        return Summary(mean=math.nan, std=math.nan, n=0, ddof=ddof)
    std = float(arr.std(ddof=ddof)) if n > ddof else math.nan
    return Summary(mean=float(arr.mean()), std=std, n=n, ddof=ddof)


def pool_targets(per_episode: Sequence[TargetAverages]) -> dict[str, Summary]:
    """The paper's Table: pool the per-target averages of all episodes, mean ± population std, N targets."""
    result: dict[str, Summary] = {}
    for name in ("rmse", "nll", "entropy"):
        parts = [np.asarray(getattr(ep, name), dtype=np.float64) for ep in per_episode]
        result[name] = summarize(np.concatenate(parts) if parts else np.empty(0), ddof=0)
    return result

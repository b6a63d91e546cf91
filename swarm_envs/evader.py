"""Voronoi evader of Zhou et al. (2016), batched over env copies.

Zhou, Z., Zhang, W., Ding, J., Huang, H., Stipanovic, D. M., Tomlin, C. J. (2016): "Cooperative pursuit with
Voronoi partitions", Automatica 72. The evader maximises the area of its Voronoi cell; the thesis (4.4.3, A.5.2)
and its original code (deep_rl_for_swarms, ``ma_envs``) use the move rule derived from the ridge the evader
shares with its *closest* pursuer. This module reproduces that rule exactly (see ``golden/README.md`` §2.7).

Public API
----------
``voronoi_direction(evader_pos, pursuer_pos, alive=None, *, obs_radius, world_size, torus, max_considered=10)``
    -> unit move direction, shape ``(..., 2)``; ``(0, 0)`` when the evader stands still.
``evader_velocity(evader_pos, pursuer_pos, alive=None, *, obs_radius, max_speed, world_size, torus,
max_considered=10)``
    -> ``max_speed * voronoi_direction(...)``, shape ``(..., 2)`` (units/s; the world integrates it).

Shapes: ``evader_pos (..., 2)``, ``pursuer_pos (..., N, 2)``, ``alive (..., N)`` bool (``None`` = all alive);
the leading shapes broadcast against each other (e.g. ``(E, 2)`` with ``(E, N, 2)``; for M evaders per copy
``(E, M, 2)`` with ``(E, 1, N, 2)``). ``obs_radius`` is a scalar or broadcasts to the leading shape.
Positions of alive pursuers and of the evader must lie in ``[0, world_size]²``; dead pursuers are ignored
(their positions may hold anything, NaN included).

The rule (reference conventions)
--------------------------------
1. Candidates. Walls: the pursuers themselves, bounding box ``[0, W]²``. Torus: the evader is shifted to its
   copy ``e* = e + W·[e < W/2]`` (per coordinate, so ``e* ∈ [W/2, 3W/2]²``), the pursuers are tiled at the
   offsets ``(0,0), (W,0), (0,W), (W,W)`` and the bounding box is ``[0, 2W]²``. The tiles contain every
   minimal image, so for ``obs_radius ≤ W/2`` this is exactly minimal-image geometry; for larger radii a
   pursuer can appear through two images, as in the reference. The torus cell is bounded by that
   ``[0, 2W]²`` box rather than by the evader's own images — a reference artifact that only shows when few
   pursuers are in range (the ridge length, hence the sideways component, depends on where ``e*`` sits).
2. The evader considers the candidates at distance ``< obs_radius`` (strict) from ``e*``; of these, at most
   ``max_considered`` nearest. None in range -> direction ``(0, 0)``.
3. Its Voronoi cell (considered pursuers + the bounding box; the reference builds it with Qhull from the point
   set mirrored across the four box sides, which yields the same cell) shares a ridge ``[a, b]`` with the
   closest pursuer ``p``. With ``ξ = p − e*``, ``η_h = ξ/|ξ|``, ``η_v = η_h`` rotated by +90°, ``L = |b − a|``
   and ``l`` the length of the ridge part on the ``−η_v`` side of the midpoint ``(e* + p)/2``:
   ``α_h = −L/2``, ``α_v = (l² − (L − l)²)/(2|ξ|)``, direction ``(α_h η_h − α_v η_v)/√(α_h² + α_v²)``.

Instead of a full Voronoi diagram, only that ridge is computed: the bisector of ``e*`` and ``p`` is
parametrised as ``m + t·η_v`` and clipped (1-D interval clipping) by the bisector half-planes of the other
considered pursuers and by the bounding box, all in numpy over the batch. The midpoint always lies on the ridge
(it is at distance ``|ξ|/2`` from ``e*`` and at least that from any other pursuer), so ``l = −t_min``; only
round-off can push it outside, where ``l`` is clipped to ``[0, L]``.

Conventions where the reference is silent or breaks: a closest pursuer coinciding with the evader, or a
zero-length ridge, gives direction ``(0, 0)`` (the reference would divide by zero); an evader coordinate of
exactly ``W/2`` on the torus is not shifted (the reference crashes); ties for the closest pursuer pick the
lowest candidate index (the reference picks one by Qhull's ridge order); ties at the ``max_considered`` cut-off
are broken arbitrarily (as by the reference's ``argsort``). Output is float64.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["evader_velocity", "ridge_interval", "voronoi_direction"]

_TILE_OFFSETS = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])


def _positive_scalar(name: str, value: Any, *, allow_inf: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive number, got {value!r}") from None
    if not (v > 0) or (np.isinf(v) and not allow_inf):
        kind = "positive number" if allow_inf else "positive finite number"
        raise ValueError(f"{name} must be a {kind}, got {value!r}")
    return v


def _float_array(name: str, value: Any) -> np.ndarray:
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a numeric array, got {type(value).__name__}") from None


def _prepare(
    evader_pos: Any, pursuer_pos: Any, alive: Any, obs_radius: Any, world_size: float, max_considered: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, tuple[int, ...]]:
    """Validate inputs; return flattened ``e (B,2)``, ``P (B,N,2)``, ``alive (B,N)``, ``r (B,) or (1,)``, lead."""
    e = _float_array("evader_pos", evader_pos)
    p = _float_array("pursuer_pos", pursuer_pos)
    if e.ndim < 1 or e.shape[-1] != 2:
        raise ValueError(f"evader_pos must have shape (..., 2), got {e.shape}")
    if p.ndim < 2 or p.shape[-1] != 2:
        raise ValueError(f"pursuer_pos must have shape (..., N, 2), got {p.shape}")
    n = p.shape[-2]
    if alive is None:
        a = np.ones(p.shape[:-1], dtype=bool)
    else:
        a = np.asarray(alive)
        if a.dtype != np.bool_:
            raise ValueError(f"alive must be a bool array, got dtype {a.dtype}")
        if a.ndim < 1 or a.shape[-1] != n:
            raise ValueError(f"alive must have shape (..., {n}) matching pursuer_pos (..., N, 2), got {a.shape}")
    if not isinstance(max_considered, (int, np.integer)) or isinstance(max_considered, bool) or max_considered < 1:
        raise ValueError(f"max_considered must be a positive int, got {max_considered!r}")
    try:
        lead = np.broadcast_shapes(e.shape[:-1], p.shape[:-2], a.shape[:-1])
    except ValueError:
        raise ValueError(
            f"leading shapes do not broadcast: evader_pos {e.shape}, pursuer_pos {p.shape}, alive {a.shape}"
        ) from None
    r = _float_array("obs_radius", obs_radius)
    if r.ndim:
        try:
            r = np.broadcast_to(r, lead)
        except ValueError:
            raise ValueError(f"obs_radius with shape {r.shape} does not broadcast to the batch shape {lead}") from None
    if not (r > 0).all():
        raise ValueError(f"obs_radius must be > 0 (inf allowed), got {obs_radius!r}")
    half = 0.5 * world_size
    if not (np.abs(e - half) <= half).all():  # also catches NaN
        if not np.isfinite(e).all():
            raise ValueError("evader_pos contains NaN or inf")
        raise ValueError(f"evader_pos must lie in [0, world_size={world_size}]^2")
    b = math.prod(lead)
    if e.shape[:-1] != lead:
        e = np.broadcast_to(e, (*lead, 2))
    if p.shape[:-2] != lead:
        p = np.broadcast_to(p, (*lead, n, 2))
    if a.shape[:-1] != lead:
        a = np.broadcast_to(a, (*lead, n))
    e, p, a = e.reshape(b, 2), p.reshape(b, n, 2), a.reshape(b, n)
    if alive is not None:
        p = np.where(a[..., None], p, 0.0)  # dead pursuers may hold anything
    if not (np.abs(p - half) <= half).all():
        if not np.isfinite(p).all():
            raise ValueError("pursuer_pos contains NaN or inf for an alive pursuer")
        raise ValueError(f"pursuer_pos of alive pursuers must lie in [0, world_size={world_size}]^2")
    return e, p, a, r.reshape(-1 if r.ndim else 1), lead


def voronoi_direction(
    evader_pos: Any,
    pursuer_pos: Any,
    alive: Any = None,
    *,
    obs_radius: Any,
    world_size: float,
    torus: bool,
    max_considered: int = 10,
) -> np.ndarray:
    """Unit move direction of the Voronoi evader (``(0, 0)`` if no pursuer is in range), shape ``(..., 2)``."""
    w = _positive_scalar("world_size", world_size)
    e, p, alive_b, r, lead = _prepare(evader_pos, pursuer_pos, alive, obs_radius, w, max_considered)
    bsz, n = alive_b.shape
    out = np.zeros((bsz, 2))
    if bsz == 0 or n == 0:
        return out.reshape(*lead, 2)

    if torus:
        e = e + w * (e < 0.5 * w)
        cand = (p[:, None, :, :] + w * _TILE_OFFSETS[None, :, None, :]).reshape(bsz, 4 * n, 2)
        cand_alive = None if alive is None else np.concatenate([alive_b] * 4, axis=1)
        hi = 2.0 * w
    else:
        cand, cand_alive, hi = p, alive_b, w

    rel = cand - e[:, None, :]  # (B, C, 2)
    dist = np.sqrt(np.einsum("bck,bck->bc", rel, rel))
    in_range = dist < r[:, None]
    if cand_alive is not None:
        in_range &= cand_alive
    dist = np.where(in_range, dist, np.inf)

    # keep the max_considered nearest candidates in range
    rows = np.arange(bsz)
    if dist.shape[1] > max_considered:
        keep = np.argpartition(dist, max_considered - 1, axis=1)[:, :max_considered]
        # restore candidate order so that ties resolve by the lowest candidate index
        keep.sort(axis=1)
        dist = dist[rows[:, None], keep]
        rel = rel[rows[:, None], keep]
    valid = dist < np.inf  # (B, K)
    closest = np.argmin(dist, axis=1)
    xi_norm = dist[rows, closest]
    active = valid[rows, closest] & (xi_norm > 0)
    if not active.any():
        return out.reshape(*lead, 2)

    safe_norm = np.where(active, xi_norm, 1.0)
    ridges = ridge_interval(e, rel, valid, closest[:, None], safe_norm[:, None], hi)
    eta_h, eta_v, lower, upper = (x[:, 0] for x in ridges)

    ridge = np.maximum(upper - lower, 0.0)
    l_minus = np.clip(-lower, 0.0, ridge)
    alpha_h = -0.5 * ridge
    alpha_v = (l_minus**2 - (ridge - l_minus) ** 2) / (2.0 * safe_norm)
    norm = np.hypot(alpha_h, alpha_v)
    ok = active & (norm > 0)
    safe = np.where(ok, norm, 1.0)
    d = (alpha_h[:, None] * eta_h - alpha_v[:, None] * eta_v) / safe[:, None]
    out[ok] = d[ok]
    return out.reshape(*lead, 2)


def ridge_interval(
    e: np.ndarray, rel: np.ndarray, valid: np.ndarray, sel: np.ndarray, norm: np.ndarray, hi: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The ridges between a point and some of its Voronoi neighbours, as intervals on the bisectors.

    ``e (B, 2)`` is the cell's site (inside the box ``[0, hi]^2``), ``rel (B, C, 2)`` the other sites
    minus ``e``, ``valid (B, C)`` which of them count, ``sel (B, S)`` the indices of the sites whose
    ridge is wanted and ``norm (B, S)`` their distances ``|rel|`` (any positive value where a site
    coincides with ``e``). The bisector of ``e`` and site ``p = e + xi`` is ``m + t * eta_v`` with
    ``m = e + xi/2``, ``eta_h = xi/|xi|`` and ``eta_v`` = ``eta_h`` rotated by +90 deg; it is clipped by
    the half-planes of the other valid sites and by the box. Returns ``eta_h, eta_v (B, S, 2)`` and
    ``lower, upper (B, S)``: the ridge is ``t`` in ``[lower, upper]`` (empty where ``upper < lower``).
    """
    rows = np.arange(rel.shape[0])[:, None]
    xi = rel[rows, sel]  # (B, S, 2)
    eta_h = xi / norm[..., None]
    eta_v = np.stack([-eta_h[..., 1], eta_h[..., 0]], axis=-1)
    mid = e[:, None, :] + 0.5 * xi  # point of the bisector on the segment e -> p

    # half-plane of site q (n_q = q - e): (x - (e + q)/2) . n_q <= 0; on x = mid + t eta_v:
    #   t * (eta_v . n_q) <= ((q - p)/2) . n_q
    coef = np.einsum("bsk,bck->bsc", eta_v, rel)
    rhs = 0.5 * np.einsum("bsck,bck->bsc", rel[:, None, :, :] - xi[:, :, None, :], rel)
    others = np.broadcast_to(valid[:, None, :], coef.shape).copy()
    np.put_along_axis(others, sel[..., None], False, axis=2)
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = rhs / coef
    upper = np.where(others & (coef > 0), bound, np.inf).min(axis=2)
    lower = np.where(others & (coef < 0), bound, -np.inf).max(axis=2)
    # a parallel constraint (coef == 0) keeps the whole bisector or none of it; for the closest site
    # it always keeps it (the midpoint satisfies every constraint)
    cut = (others & (coef == 0) & (rhs < 0)).any(axis=2)
    upper, lower = np.where(cut, -np.inf, upper), np.where(cut, np.inf, lower)

    # bounding box [0, hi]^2
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = (0.0 - mid) / eta_v
        t1 = (hi - mid) / eta_v
    moving = eta_v != 0
    upper = np.minimum(upper, np.where(moving, np.maximum(t0, t1), np.inf).min(axis=2))
    lower = np.maximum(lower, np.where(moving, np.minimum(t0, t1), -np.inf).max(axis=2))
    return eta_h, eta_v, lower, upper


def evader_velocity(
    evader_pos: Any,
    pursuer_pos: Any,
    alive: Any = None,
    *,
    obs_radius: Any,
    max_speed: float,
    world_size: float,
    torus: bool,
    max_considered: int = 10,
) -> np.ndarray:
    """Evader velocity ``max_speed * voronoi_direction(...)``, shape ``(..., 2)``."""
    speed = _positive_scalar("max_speed", max_speed)
    direction = voronoi_direction(
        evader_pos,
        pursuer_pos,
        alive,
        obs_radius=obs_radius,
        world_size=world_size,
        torus=torus,
        max_considered=max_considered,
    )
    return speed * direction

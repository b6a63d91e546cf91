"""The batched Voronoi evader against a per-env ``scipy.spatial.Voronoi`` (Qhull) oracle.

The oracle follows the reference description (golden/README.md §2.7) literally: mirror the considered
pursuers and the evader across the four sides of the bounding box, build the full Voronoi diagram, take the
ridge between the evader and its closest pursuer and intersect it with the segment evader -> pursuer. It
shares no geometry code with ``swarm_envs.evader`` (which clips the bisector instead). ``oracle_direction``
is also the per-env baseline of ``benchmarks/perf/evader_bench.py``.

Tolerance: 1e-9 (absolute, per component) against the oracle; the golden file is matched by both to 1e-12.
"""

from __future__ import annotations

import numpy as np
import pytest
from golden_data import require_golden
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.spatial import Voronoi

from swarm_envs.evader import voronoi_direction

WORLD = 100.0
TOL = 1e-9


def _segment_intersection(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> np.ndarray | None:
    """Intersection point of the segments p0-p1 and q0-q1, or None (parallel or disjoint)."""
    r, s = p1 - p0, q1 - q0
    denom = r[0] * s[1] - r[1] * s[0]
    if abs(denom) < 1e-14:
        return None
    qp = q0 - p0
    t = (qp[0] * s[1] - qp[1] * s[0]) / denom
    u = (qp[0] * r[1] - qp[1] * r[0]) / denom
    eps = 1e-12
    if -eps <= t <= 1 + eps and -eps <= u <= 1 + eps:
        return p0 + t * r
    return None


def oracle_direction(
    evader: np.ndarray,
    pursuers: np.ndarray,
    obs_radius: float,
    *,
    world_size: float = WORLD,
    torus: bool,
    max_considered: int = 10,
) -> np.ndarray:
    """Reference evader direction for one env (all given pursuers alive), via a full Qhull Voronoi diagram."""
    w = world_size
    if torus:
        e = np.where(evader < w / 2, evader + w, evader)
        shifts = np.array([[0.0, 0.0], [w, 0.0], [0.0, w], [w, w]])
        cand = np.concatenate([pursuers + s for s in shifts])
        lo, hi = 0.0, 2 * w
    else:
        e = np.asarray(evader, dtype=float)
        cand = np.asarray(pursuers, dtype=float)
        lo, hi = 0.0, w
    dist = np.linalg.norm(cand - e, axis=1)
    in_range = np.flatnonzero(dist < obs_radius)
    if in_range.size == 0:
        return np.zeros(2)
    order = in_range[np.argsort(dist[in_range], kind="stable")][:max_considered]
    sites = np.vstack([cand[order], e])  # closest pursuer at 0, evader last
    k = len(sites) - 1
    mirrored = [sites]
    for axis in (0, 1):
        for bound in (lo, hi):
            m = sites.copy()
            m[:, axis] = 2 * bound - m[:, axis]
            mirrored.append(m)
    vor = Voronoi(np.vstack(mirrored))
    ridge = [i for i, rp in enumerate(vor.ridge_points) if set(rp.tolist()) == {0, k}]
    assert len(ridge) == 1, "the closest pursuer must share a ridge with the evader"
    verts = vor.ridge_vertices[ridge[0]]
    assert -1 not in verts, "mirroring keeps the evader's cell bounded"
    a, b = vor.vertices[verts[0]], vor.vertices[verts[1]]
    p = cand[order[0]]
    xi = p - e
    eta_h = xi / np.linalg.norm(xi)
    eta_v = np.array([-eta_h[1], eta_h[0]])
    length = np.linalg.norm(b - a)
    a_first = np.dot(b - a, eta_v) > 0
    hit = _segment_intersection(e, p, a, b)
    if hit is not None:
        part = np.linalg.norm((a if a_first else b) - hit)
    else:
        part = 0.0 if a_first else length
    alpha_h = -length / 2
    alpha_v = (part**2 - (length - part) ** 2) / (2 * np.linalg.norm(xi))
    return (alpha_h * eta_h - alpha_v * eta_v) / np.hypot(alpha_h, alpha_v)


@pytest.mark.parametrize("name,torus", [("box", False), ("torus", True)])
def test_oracle_reproduces_golden(name: str, torus: bool) -> None:
    data = np.load(require_golden() / f"swarm_voronoi_evader_{name}.npz")
    got = np.array(
        [
            oracle_direction(e, p, r, torus=torus)
            for e, p, r in zip(data["evader"], data["pursuers"], data["obs_radius"])
        ]
    )
    np.testing.assert_allclose(got, data["direction"], rtol=0, atol=1e-12)


def _layout(rng: np.random.Generator, n: int, radius: float, n_inside: int, torus: bool) -> tuple:
    """Evader uniform in the world, ``n_inside`` pursuers within ``radius`` of it, the others outside."""
    evader = rng.uniform(1.0, WORLD - 1.0, 2)
    pursuers = np.empty((n, 2))
    for i in range(n):
        while True:
            if i < n_inside:
                dist = radius * np.sqrt(rng.uniform(0.01, 0.95))
            else:
                dist = rng.uniform(1.05 * radius, max(1.1 * radius, 45.0))
            phi = rng.uniform(0, 2 * np.pi)
            q = evader + dist * np.array([np.cos(phi), np.sin(phi)])
            if torus:
                pursuers[i] = np.mod(q, WORLD)
                break
            if np.all((q > 0.5) & (q < WORLD - 0.5)):
                pursuers[i] = q
                break
            if i >= n_inside:  # far pursuers may also land anywhere in the box
                pursuers[i] = rng.uniform(0.5, WORLD - 0.5, 2)
                break
    return evader, pursuers


def _well_posed(evader: np.ndarray, pursuers: np.ndarray, radius: float, torus: bool) -> bool:
    """Exclude layouts where the rule is discontinuous: range/ranking/closest ties."""
    if torus:
        e = np.where(evader < WORLD / 2, evader + WORLD, evader)
        cand = np.concatenate([pursuers + s for s in ([0, 0], [WORLD, 0], [0, WORLD], [WORLD, WORLD])])
    else:
        e, cand = evader, pursuers
    d = np.sort(np.linalg.norm(cand - e, axis=1))
    if d.size == 0:
        return True
    if np.min(np.abs(d - radius)) < 1e-6 or d[0] < 1e-3:
        return False
    inside = d[d < radius]
    gaps = np.diff(inside[:11])
    return gaps.size == 0 or gaps.min() > 1e-6


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**32 - 1),
    torus=st.booleans(),
    n=st.sampled_from([1, 2, 5, 10, 20]),
    global_radius=st.booleans(),
)
def test_batched_matches_oracle(seed: int, torus: bool, n: int, global_radius: bool) -> None:
    rng = np.random.default_rng(seed)
    n_env = 6
    radius = 100 * np.sqrt(2) if global_radius else 20.0
    evaders, pursuers, alive = np.empty((n_env, 2)), np.empty((n_env, n, 2)), np.empty((n_env, n), bool)
    for i in range(n_env):
        n_inside = n if global_radius else int(rng.integers(0, n + 1))
        evaders[i], pursuers[i] = _layout(rng, n, radius, n_inside, torus)
        alive[i] = rng.uniform(size=n) < 0.85
        assume(_well_posed(evaders[i], pursuers[i][alive[i]], radius, torus))
    pursuers_nan = np.where(alive[..., None], pursuers, np.nan)  # dead pursuers may hold garbage
    got = voronoi_direction(evaders, pursuers_nan, alive, obs_radius=radius, world_size=WORLD, torus=torus)
    want = np.array([oracle_direction(evaders[i], pursuers[i][alive[i]], radius, torus=torus) for i in range(n_env)])
    np.testing.assert_allclose(got, want, rtol=0, atol=TOL)


@pytest.mark.parametrize("max_considered", [1, 3, 10])
def test_max_considered_matches_oracle(max_considered: int) -> None:
    rng = np.random.default_rng(5)
    for torus in (False, True):
        for _ in range(15):
            e, p = _layout(rng, 20, 30.0, 15, torus)
            if not _well_posed(e, p, 30.0, torus):
                continue
            got = voronoi_direction(e, p, obs_radius=30.0, world_size=WORLD, torus=torus, max_considered=max_considered)
            want = oracle_direction(e, p, 30.0, torus=torus, max_considered=max_considered)
            np.testing.assert_allclose(got, want, rtol=0, atol=TOL)


@pytest.mark.parametrize("corner", [(0.0, 0.0), (100.0, 0.0), (0.0, 100.0), (100.0, 100.0), (0.0, 37.0), (62.0, 100.0)])
def test_evader_on_wall_or_corner_is_the_limit_from_inside(corner: tuple[float, float]) -> None:
    """Qhull cannot take an evader exactly on the wall (its mirror image coincides); ours is the limit."""
    rng = np.random.default_rng(11)
    e = np.array(corner)
    inward = np.where(e == 0.0, 1.0, np.where(e == WORLD, -1.0, 0.0))
    for _ in range(10):
        p = np.clip(e + inward * rng.uniform(2, 15, 2) + (inward == 0) * rng.uniform(-15, 15, 2), 1, 99)
        p = np.vstack([p, rng.uniform(1, 99, (4, 2))])
        got = voronoi_direction(e, p, obs_radius=30.0, world_size=WORLD, torus=False)
        near = oracle_direction(e + 1e-7 * inward, p, 30.0, torus=False)
        np.testing.assert_allclose(got, near, rtol=0, atol=1e-5)
        assert np.isclose(np.linalg.norm(got), 1.0)

"""Mean first-passage times from a Markov chain on a mesh (Byl and Tedrake 2009).

Monte Carlo (:func:`~hybridgait.analysis.first_passage`) cannot see failures rarer
than about one in 1e6 steps.  Byl and Tedrake (2009, "Metastable walking machines")
discretize instead: the terrain into finitely many ramps, the walker's state into a
mesh, and the step-to-step map into a transition matrix whose absorbing state is a
failure.  Expected times to failure then come from one sparse linear solve, however
long they are.

The chain
    walks the terrain map of :mod:`hybridgait.analysis.terrain` on a
    :class:`~hybridgait.analysis.terrain.DiscreteSlopes` terrain.  Its state is the
    ramp ``j`` the walker last landed on and the post-impact state ``z`` on that
    ramp's Poincaré section (the model's section coordinates, in that ramp's frame),
    ``z`` one of the mesh points.  From ``(j, z)``, ramp ``i`` (probability ``p_i``):
    the same configuration described on ramp ``i`` (``on_ramp(lift(z), d_i - d_j)``),
    one step at slope ``gamma + d_i``, ``z'`` on ramp ``i``'s section.  The
    probability goes to the mesh points around ``z'`` with interpolation weights.  A
    step that fails (a fall, a trip, no impact) goes to the absorbing failure state,
    and so does a ``z'`` outside the mesh: that part is mesh error, not a fall, and is
    reported separately (:attr:`MarkovMFPT.leave_share`) so that the mesh can be
    enlarged.

Floor steps
    On a :class:`~hybridgait.analysis.terrain.DiscreteHeights` terrain the cells are
    floor steps on the nominal slope instead of ramps: ``j`` is the floor step the
    walker last landed on, whose post-impact states have the trailing foot on the old
    level, ``h_j`` below the stance foot, and so lie off the slope's section.  They
    keep its coordinates ``z``; the section of cell ``j``
    (``model.hybrid_on_ground(h_j cos(gamma)).section``,
    :func:`~hybridgait.models.base.ground_section`) lifts ``z`` by turning the
    trailing leg until its foot is on that level, behind the stance foot.  Some mesh
    points have no such configuration on some levels (after a step up of ``g`` the
    compass gait's stance leg must lean back from the slope normal by at least
    ``acos(1 - g / l)``: closer to the normal no configuration reaches the level,
    ahead of it the trailing foot would be in front): those (cell,
    point) pairs are no state of the chain (their expected steps are NaN), and an
    image's interpolation weights go to its corners that are, scaled to sum to 1 (all
    of it leaves the mesh if none is; with ``interpolation="nearest"``, when its
    nearest point is none).  ``ramps`` below means the terrain's cells, either kind.

Ramps and floor steps
    On a :class:`~hybridgait.analysis.terrain.DiscreteTerrain` a cell is a (ramp,
    floor step) pair: the ramp ``gamma + d_i`` and, on it, the level
    ``h_j cos(gamma + d_i)`` off its line.  The chain is the one above with those
    cells (the section of a cell is the floor step's section in the ramp's frame),
    and its metric adds the two linear stationary covariances, the disturbances
    being independent.

Meshes
    ``mesh=21`` (or one count per coordinate): a rectangular grid around the gait's
    ``z*``, ``span_factor`` linear standard deviations wide, multilinear weights on the
    ``2^d`` corners of the cell around ``z'``.  ``mesh="reachable"``: the mesh of Byl
    and Tedrake that follows the reachable set.  It starts at ``z*`` and adds every
    image ``z'`` (of a mesh point, from any last ramp, on any next ramp) farther than
    ``radius`` from all mesh points, until none is; distances are measured in the
    linear stationary standard deviations (the covariance of
    :meth:`~hybridgait.analysis.terrain.GaitSensitivity.gramian` under the terrain's
    spread, whitened).  Weights are barycentric on the Delaunay simplex around ``z'``
    (linear between neighbours on a 1-D section), the nearest mesh point outside the
    mesh's hull, which every image is within ``radius`` of.  Mesh points sit only where
    the walker goes, so the resolution is spent there; on the compass gait's 3-D
    section it converges where the rectangular mesh does not (``docs/terrain.md``).

Refinement
    A uniform spacing spends most points where the MFPT does not depend on them.  The
    reachable-set mesh is refined towards the one number asked for, the MFPT from the
    gait (a dual-weighted, goal-oriented indicator): each image ``z'`` of a state
    ``s`` on ramp ``i`` is scored ``v_s p_i e(z')``, with ``v`` the expected visits to
    each state before failure from the gait (the adjoint solve ``(I - T)' v = e0``)
    and ``e`` the spread of the expected steps ``m`` over the corners of ``z'``'s
    simplex about their interpolant.  The score is large where the walker often goes
    and ``m`` changes sharply: at the boundary of the states that fall, whose
    smearing makes the interpolated chain underestimate the MFPT.  The images holding
    ``refine_fraction`` of the total are added as mesh points where they are farther
    than the round's spacing from every point (the spacing shrinks by ``2^(-1/d)``
    each round, so the density of points doubles where the mesh is refined), and the
    mesh is closed again at ``radius``.  Every image stays within ``radius`` of a
    point.  ``MarkovMFPT.history`` holds the MFPT of every round.

Results
    Expected steps to failure ``m`` from every mesh state solve ``(I - T) m = 1``
    (steps attempted, the failing one included, as :attr:`FirstPassage.mfpt` counts
    them).  The gait's MFPT averages the first step from the gait's own state over the
    ramps.  The largest eigenvalue ``lambda`` of ``T`` gives the metastable MFPT
    ``1 / (1 - lambda)``: the expected time to failure from the quasi-stationary
    distribution (its left eigenvector), the rate at which a long-lived walker fails.

Accuracy
    The chain is exact for the discretized terrain up to the mesh interpolation;
    refine (more ``refine`` rounds, a finer ``mesh``) until the MFPT stops changing
    (``MarkovMFPT.history``), and keep ``leave_share`` small.  It uses ``cells**2`` step
    maps per mesh point (``cells = len(terrain.probabilities)``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import product

import numpy as np

from ..hybrid.simulate import check_options, check_positive_number
from ..hybrid.tolerances import resolve_tol
from .step_map import step_map
from .terrain import (DiscreteSlopes, DiscreteTerrain, _check_count, _check_cycle_model,
                      _check_discrete_terrain, _check_model, _length_unit, _OnGround, gait_sensitivity)

__all__ = ["MarkovMFPT", "MeshRound", "markov_mfpt"]


@dataclass(frozen=True)
class MeshRound:
    """One mesh of a :func:`markov_mfpt` run: the base mesh (round 0) or a refinement.

    Attributes
    ----------
    points : int
        Mesh points.
    maps : int
        Step maps computed so far (cumulative).
    mfpt, metastable_mfpt : float
        The chain's MFPT from the gait and from its quasi-stationary distribution, steps.
    spacing : float
        Spacing of the points this round added where it refined, in linear stationary
        standard deviations (the base ``radius`` in round 0; NaN on a rectangular mesh).
    """

    points: int
    maps: int
    mfpt: float
    metastable_mfpt: float
    spacing: float


@dataclass(frozen=True)
class MarkovMFPT:
    """First-passage times of a gait from the Markov chain of :func:`markov_mfpt`.

    Attributes
    ----------
    mfpt : float
        Expected steps to failure starting on the gait (landed on the nominal slope).
    metastable_mfpt : float
        ``1 / (1 - eigenvalue)``: expected steps to failure from the quasi-stationary
        distribution (``inf`` when some states never fail, NaN if the eigenvalue
        solver did not converge).
    eigenvalue : float
        Largest eigenvalue of the transition matrix among the non-failed states.
    terrain : DiscreteSlopes, DiscreteHeights or DiscreteTerrain
    grid : tuple of ndarray
        Rectangular mesh: the values of each section coordinate (``section_names``).
        Empty for a reachable-set mesh.
    section_names : tuple of str
    expected_steps, fail_probability, leave_probability, quasi_stationary : ndarray
        Per chain state, shape ``(ramps, *mesh)`` on a rectangular mesh and
        ``(ramps, len(points))`` on a reachable-set mesh (``ramps``: the terrain's
        cells, ramp-major on a DiscreteTerrain, see its ``cells``): expected steps to failure
        (``inf`` from states that can reach a set of states that never fails); the
        probability that the next step fails; that it leaves the mesh; the
        quasi-stationary distribution (sums to 1; all zeros when some states never
        fail, NaN if its eigenvalue did not converge).  On floor steps, a (cell,
        point) pair that is no state (module docstring) is never reached: its
        expected steps are NaN, its leave probability 1, and it costs no step map.
    maps : int
        Step maps computed.
    failed_maps : int
        Of those, integrations that failed (counted as failures, as a fall would be;
        :func:`first_passage` censors them instead): should be 0.
    points : ndarray
        The mesh points, ``(G, d)`` section coordinates, in the order of the last axis
        (axes) of ``expected_steps``; on a rectangular mesh, the grid flattened in C
        order.  ``points[0]`` of a reachable-set mesh is the gait's ``z*``.
    mesh_kind : {"grid", "reachable"}
    radius : float
        Reachable-set mesh: the spacing, in linear stationary standard deviations
        (NaN on a rectangular mesh).
    complete : bool
        False when a reachable-set mesh stopped at ``max_points`` before covering
        every image: the images it does not cover count as leaving the mesh.
    interpolation : {"barycentric", "nearest"}
    solve_error : float
        Bound on the relative error of every finite ``expected_steps`` from the linear
        solve (the residual's largest entry; ``A^-1 >= 0``), the mesh's error apart.
        Rounding limits it to about ``1e-16 * max(expected_steps)``.
    history : tuple of MeshRound
        The MFPT on every mesh of the run, the base mesh first and the result's own
        last: its convergence in the refinement.
    interrupted : bool
        The run was stopped by the user (Ctrl-C) during a refinement round: the result
        is the last round completed (``history`` ends with it).
    """

    mfpt: float
    metastable_mfpt: float
    eigenvalue: float
    terrain: object
    grid: tuple
    section_names: tuple
    expected_steps: np.ndarray = field(repr=False)
    fail_probability: np.ndarray = field(repr=False)
    leave_probability: np.ndarray = field(repr=False)
    quasi_stationary: np.ndarray = field(repr=False)
    maps: int = 0
    failed_maps: int = 0
    model: object = field(default=None, repr=False, compare=False)
    points: np.ndarray = field(default=None, repr=False)
    mesh_kind: str = "grid"
    radius: float = math.nan
    complete: bool = True
    interpolation: str = "barycentric"
    solve_error: float = 0.0
    history: tuple = ()
    interrupted: bool = False

    @property
    def refinements(self) -> int:
        """Refinement rounds done (``len(history) - 1``)."""
        return max(len(self.history) - 1, 0)

    @property
    def mesh_size(self) -> int:
        """Number of mesh points (chain states per ramp)."""
        return int(np.prod([g.size for g in self.grid])) if self.mesh_kind == "grid" else len(self.points)

    def _mesh_text(self, sep):
        if self.mesh_kind == "grid":
            return sep.join(f"{g.size} {n}" for g, n in zip(self.grid, self.section_names))
        text = f"{self.mesh_size} reachable points, radius {self.radius:g} sd"
        if self.refinements:
            text += f", {self.refinements} refinements"
        if self.interpolation == "nearest":
            text += ", nearest point"
        text = text if self.complete else text + " (incomplete: max_points)"
        return text + " (interrupted)" if self.interrupted else text

    @property
    def leave_share(self) -> float:
        """Share of the quasi-stationary failure rate that is the mesh being left
        rather than a fall: mesh error, keep it small (a rectangular mesh: enlarge
        ``span``; a reachable-set mesh: raise ``max_points``; on floor steps it also
        holds images next to points that are no state of their cell, which a smaller
        ``radius`` or more ``refine`` rounds reduce)."""
        q = self.quasi_stationary
        if not q.any():  # no quasi-stationary distribution: nothing fails
            return 0.0
        fall, leave = float(np.sum(q * self.fail_probability)), float(np.sum(q * self.leave_probability))
        return leave / (fall + leave) if fall + leave > 0 else 0.0

    def _terrain_rows(self):
        """The display rows of the terrain: its cells and spreads."""
        t = self.terrain
        parts = (t.slopes, t.heights) if isinstance(t, DiscreteTerrain) else (t,)
        rows = [(p.kind, str(len(p.values)), "") for p in parts]
        for p in parts:
            unit = "rad" if isinstance(p, DiscreteSlopes) else _length_unit(self.model)
            rows.append(("slope std" if isinstance(p, DiscreteSlopes) else "floor step std", p.std, unit))
        return rows

    def _repr_html_(self):
        from .._display import html_table

        rows = [("MFPT from the gait", self.mfpt, "steps"),
                ("metastable MFPT", self.metastable_mfpt, "steps"),
                ("eigenvalue", self.eigenvalue, ""), *self._terrain_rows(),
                ("mesh", self._mesh_text(" x "), ""), ("interpolation", self.interpolation, ""),
                ("leave_share", self.leave_share, ""), ("solve_error", self.solve_error, "relative"),
                *([("MFPT in the last rounds", ", ".join(f"{h.mfpt:.6g}" for h in self.history[-3:]),
                    "steps")] if self.refinements else []),
                ("maps", str(self.maps), ""), ("failed_maps", str(self.failed_maps), "")]
        name = type(self.model).__name__ if self.model is not None else "walker"
        return html_table(f"Markov-chain first passage of {name}", rows,
                          note="check convergence in the mesh before quoting a number")

    def __repr__(self):
        mesh = ("x".join(str(g.size) for g in self.grid) if self.mesh_kind == "grid"
                else f"{self.mesh_size} reachable (radius {self.radius:g}"
                     f"{f', {self.refinements} refinements' if self.refinements else ''}"
                     f"{'' if self.complete else ', incomplete'}"
                     f"{', interrupted' if self.interrupted else ''})")
        if self.interpolation == "nearest":
            mesh += ", nearest"
        return (f"MarkovMFPT(mfpt={self.mfpt:.6g} steps, metastable_mfpt={self.metastable_mfpt:.6g} steps, "
                f"{self.terrain._counts()}, mesh={mesh} on "
                f"{self.section_names}, "
                f"leave_share={self.leave_share:.3g}, solve_error={self.solve_error:.2g}, maps={self.maps})")


def _cells(model, terrain):
    """Slope deviation (rad) and landing level (along the ramp's normal, model length
    units) of every cell of ``terrain``: the ramps of a DiscreteSlopes, the floor steps
    of a DiscreteHeights on the nominal slope, or the (ramp, floor step) pairs of a
    DiscreteTerrain; height ``h`` on ramp ``gamma + d`` lands ``h cos(gamma + d)`` off
    the ramp's line."""
    dev, h = (np.asarray(c, float) for c in terrain.cells)
    return dev, h * np.cos(model.gamma + dev)


def _section_at(model, dev, level):
    """The section of the states just after landing on a cell (its ramp's frame)."""
    return model.with_params(gamma=model.gamma + dev).hybrid_on_ground(level).section


def _steps(model, dev, level, X, tol, backend, workers, executor=None):
    """Post-impact states (ramp frame; NaN rows for steps that did not complete) of one
    step at slope ``gamma + dev`` landing on ``level`` (along the ramp's normal) from
    each row of ``X`` (ramp frame), and the number of integration failures among them
    (fast backend: on ``executor``'s threads, or a pool of ``workers`` of its own)."""
    m = model.with_params(gamma=model.gamma + dev)
    if backend == "fast":
        from ..fast import step_map_batch

        r = step_map_batch(m, X, params={"ground": level} if level else None, tol=tol, workers=workers,
                           chunk=max(8, -(-len(X) // workers)), executor=executor)
        out = r.states[:, 0].copy()
        out[~r.success] = np.nan
        return out, int(np.sum(r.status == "failed"))
    out = np.full(X.shape, np.nan)
    failed = 0
    m = _OnGround(m, level) if level else m
    for k, x in enumerate(X):
        r = step_map(m, x, tol=tol, validate=False)
        if r.success:
            out[k] = r.state
        failed += r.status == "failed"
    return out, failed


@dataclass
class _Chain:
    """The terrain and the sections of one chain, and the step maps of mesh points.

    The chain's cells are the terrain's ramps (``dev``, ``level`` 0), floor steps
    (``dev`` 0, ``level`` the landing level along the normal) or both (ramp-major):
    :func:`_cells`."""

    model: object
    dev: np.ndarray
    level: np.ndarray
    prob: np.ndarray
    sections: list
    tol: object
    backend: str
    workers: int
    maps: int = 0
    failed_maps: int = 0
    #: The fast backend's thread pool, shared by every batch of the chain (a pool per
    #: batch cost a sixth of a small chain's time); :meth:`close` shuts it down.
    executor: object = None

    def __post_init__(self):
        self._slope_index = [self.model.state_names.index(n) for n in self.model.slope_angles]
        if self.backend == "fast" and self.workers > 1:
            from concurrent.futures import ThreadPoolExecutor

            self.executor = ThreadPoolExecutor(max_workers=self.workers)

    def close(self):
        """Shut the pool down, dropping what has not started (after a Ctrl-C)."""
        if self.executor is not None:
            self.executor.shutdown(wait=True, cancel_futures=True)
            self.executor = None

    @property
    def ramps(self) -> int:
        return self.dev.size

    def _on_ramp(self, lifted, states, i):
        """The lifted states of every (last cell ``j``, point) described on cell ``i``'s
        ramp, rows ``j * P + p``: :meth:`Walker.on_ramp` on all rows at once (the slope
        angles gain ``d_i - d_j``; rows that are no state are left as they are)."""
        R, P, n = lifted.shape
        starts = lifted.reshape(R * P, n).copy()
        shift = np.repeat(self.dev[i] - self.dev, P)
        rows = states.ravel() & (shift != 0)
        starts[np.ix_(rows, self._slope_index)] += shift[rows, None]
        return starts

    def images(self, Z):
        """``z'`` of every (next cell ``i``, last cell ``j``, point ``p``) from the mesh
        points ``Z`` (P, d): shape ``(ramps, ramps, P, d)``, NaN for steps that fail,
        ``inf`` (and no step map) where point ``p`` is no state after landing on cell
        ``j`` (its section's ``lift`` is NaN: no configuration with coordinates ``p``
        has its trailing foot on that floor step's old level, behind)."""
        R, (P, d) = self.ramps, Z.shape
        out = np.full((R, R, P, d), np.nan)
        lifted = np.array([[self.sections[j].lift(z) for z in Z] for j in range(R)])  # (R, P, n)
        states = np.all(np.isfinite(lifted), axis=2)  # (R, P): which (cell, point) pairs exist
        exists = states.ravel()
        for i in range(R):
            starts = self._on_ramp(lifted, states, i)
            post, nf = np.full(starts.shape, np.nan), 0
            if exists.any():
                post[exists], nf = _steps(self.model, self.dev[i], self.level[i], starts[exists], self.tol,
                                          self.backend, self.workers, self.executor)
            self.maps += int(exists.sum())
            self.failed_maps += nf
            ok = np.all(np.isfinite(post), axis=1)
            Zi = np.full((len(post), d), np.nan)
            Zi[ok] = np.array([self.sections[i].reduce(x) for x in post[ok]]).reshape(-1, d)
            Zi[~exists] = np.inf
            out[i] = Zi.reshape(R, P, d)
        return out


class _Grid:
    """A rectangular mesh with multilinear interpolation (or the nearest grid point)."""

    def __init__(self, grid, interpolation="barycentric"):
        self.grid = grid
        self.nearest = interpolation == "nearest"
        self.points = np.array(np.meshgrid(*grid, indexing="ij")).reshape(len(grid), -1).T

    def locate(self, Z):
        """(corners (N, 2^d) point indices, weights (N, 2^d), inside (N,) bool)."""
        N, d = Z.shape
        grid = self.grid
        shape = tuple(g.size for g in grid)
        lo = np.empty((N, d), dtype=np.int64)
        t = np.empty((N, d))
        inside = np.all(np.isfinite(Z), axis=1)
        for k, g in enumerate(grid):
            zk = np.where(np.isfinite(Z[:, k]), Z[:, k], g[0])
            inside &= (zk >= g[0]) & (zk <= g[-1])
            i = np.clip(np.searchsorted(g, zk, side="right") - 1, 0, g.size - 2)
            lo[:, k] = i
            t[:, k] = np.clip((zk - g[i]) / (g[i + 1] - g[i]), 0.0, 1.0)
        if self.nearest:  # all the weight on the nearer end of each coordinate's cell
            t = (t >= 0.5).astype(float)
        corners, weights = [], []
        for bits in product((0, 1), repeat=d):
            b = np.array(bits)
            corners.append(np.ravel_multi_index(tuple((lo + b).T), shape))
            weights.append(np.prod(np.where(b == 1, t, 1.0 - t), axis=1))
        return np.array(corners).T, np.array(weights).T, inside


class _Scattered:
    """Scattered mesh points in whitened coordinates ``w = W (z - z*)``: barycentric
    weights on the Delaunay simplex around a point (linear between neighbours in 1-D)
    or the nearest point (``interpolation="nearest"``), the nearest point outside the
    hull, "inside" when within the hull or within ``radius`` of the nearest point."""

    def __init__(self, points, whiten, radius, interpolation="barycentric", complete=True):
        from scipy.spatial import cKDTree

        self.points, self.whiten, self.radius = points, whiten, radius
        self.nearest = interpolation == "nearest"
        # A mesh stopped at max_points may have gaps inside its hull: there only
        # images within ``radius`` of a point are in the mesh.
        self.complete = complete
        self.w = whiten(points)
        self.tree = cKDTree(self.w)
        self.tri = None
        d = points.shape[1]
        if d > 1 and len(points) >= d + 1:
            from scipy.spatial import Delaunay, QhullError

            try:
                self.tri = Delaunay(self.w)
            except QhullError:  # flat point sets: nearest points only
                self.tri = None
        self.order = np.argsort(self.w[:, 0]) if d == 1 else None

    def locate(self, Z):
        N, d = Z.shape
        corners = np.zeros((N, d + 1), dtype=np.int64)
        weights = np.zeros((N, d + 1))
        finite = np.all(np.isfinite(Z), axis=1)
        w = self.whiten(np.where(finite[:, None], Z, self.points[0]))
        dist, near = self.tree.query(w)
        corners[:, 0], weights[:, 0] = near, 1.0
        inside = finite & (dist <= self.radius * (1 + 1e-9))
        hull_ok = finite if self.complete else inside
        if self.nearest:  # inside the hull or near a point: all to the nearest point
            if self.tri is not None:
                inside |= hull_ok & (self.tri.find_simplex(w) >= 0)
            elif d == 1 and len(self.points) > 1:
                inside |= hull_ok & (w[:, 0] >= self.w[:, 0].min()) & (w[:, 0] <= self.w[:, 0].max())
        elif d == 1 and len(self.points) > 1:
            ws = self.w[self.order, 0]
            k = np.searchsorted(ws, w[:, 0], side="right") - 1
            mid = hull_ok & (k >= 0) & (k < ws.size - 1)
            k = k[mid]
            t = (w[mid, 0] - ws[k]) / (ws[k + 1] - ws[k])
            corners[mid, 0], corners[mid, 1] = self.order[k], self.order[k + 1]
            weights[mid, 0], weights[mid, 1] = 1.0 - t, t
            inside |= mid
        elif self.tri is not None:
            s = self.tri.find_simplex(w)
            hit = hull_ok & (s >= 0)
            Tm = self.tri.transform[s[hit]]
            b = np.einsum("nij,nj->ni", Tm[:, :d], w[hit] - Tm[:, d])
            ok = np.all(np.isfinite(b), axis=1)  # a degenerate simplex: the nearest point
            hit[np.flatnonzero(hit)[~ok]] = False
            b = b[ok]
            corners[hit] = self.tri.simplices[s[hit]]
            weights[hit] = np.clip(np.column_stack([b, 1.0 - b.sum(axis=1)]), 0.0, 1.0)
            weights[hit] /= weights[hit].sum(axis=1, keepdims=True)
            inside |= hit
        return corners, weights, inside


def _thin(cand, wc, radius, order, room):
    """Greedy thinning in ``order``: keep a candidate, drop every other within ``radius``
    of it, at most ``room`` kept; the kept indices and whether ``room`` stopped it."""
    from scipy.spatial import cKDTree

    ctree = cKDTree(wc)
    dropped = np.zeros(len(cand), bool)
    kept = []
    for k in order:
        if dropped[k]:
            continue
        if len(kept) >= room:
            return kept, True
        kept.append(k)
        dropped[ctree.query_ball_point(wc[k], radius)] = True
    return kept, False


def _far(points, cand, whiten, spacing):
    """The candidates (and their whitened coordinates) farther than ``spacing`` from
    every point."""
    from scipy.spatial import cKDTree

    wc = whiten(cand)
    dist, _ = cKDTree(whiten(points)).query(wc)
    return cand[dist > spacing], wc[dist > spacing]


def _explore(chain, seeds, whiten, radius, max_points, bar, points=None, images=None):
    """The reachable-set mesh: its points (G, d), their images (ramps, ramps, G, d),
    and whether every image is within ``radius`` of a point (not stopped at
    ``max_points``).  It maps the ``seeds`` (new points) and closes the mesh from
    there; ``points`` and ``images`` are an existing closed mesh to extend."""
    d = seeds.shape[1]
    points = list(np.empty((0, d)) if points is None else points)
    images = [] if images is None else [images]
    new = np.asarray(seeds, float)
    complete = True
    while len(new):
        points.extend(new)
        img = chain.images(new)
        images.append(img)
        bar.update(len(new))
        cand = img.transpose(2, 0, 1, 3).reshape(-1, d)
        cand = cand[np.all(np.isfinite(cand), axis=1)]
        if not len(cand):
            break
        cand, wc = _far(np.array(points), cand, whiten, radius)
        # Nearest the gait first.
        kept, capped = _thin(cand, wc, radius, np.argsort(np.linalg.norm(wc, axis=1), kind="stable"),
                             max_points - len(points))
        complete &= not capped
        new = cand[kept]
    return np.array(points), np.concatenate(images, axis=2), complete


def _visits(T, e0, finite):
    """Expected visits to every state before failure, starting from the distribution
    ``e0``: ``(I - T)' v = e0`` on the states of finite expected time (0 elsewhere)."""
    from scipy import sparse
    from scipy.sparse.linalg import bicgstab, spsolve

    v = np.zeros(T.shape[0])
    if not finite.any():
        return v
    A = (sparse.identity(int(finite.sum()), format="csc") - T[finite][:, finite]).T.tocsc()
    x, info = bicgstab(A, e0[finite], rtol=1e-8, atol=0.0, maxiter=2000)
    if info != 0 or not np.all(np.isfinite(x)):
        x = spsolve(A, e0[finite])
    v[finite] = np.maximum(x, 0.0)
    return v


def _refinement_candidates(chain, images, m, v, bary, located, fraction):
    """Images to add as mesh points, most important first, marked by a dual-weighted
    indicator of the interpolation error in the gait's MFPT.

    An image ``z'`` of state ``s`` on ramp ``i`` contributes ``v_s p_i e(z')``: the
    expected visits to ``s`` from the gait, the ramp's probability, and the weighted
    mean absolute deviation of the expected steps ``m`` at the corners of ``z'``'s
    simplex from their interpolant (large across the boundary of the states that
    fall); outside the mesh's hull, where an image goes to its nearest point, the mean
    absolute difference of ``m`` between that point and its ``d`` nearest neighbours.
    ``located`` are the images located on ``bary``, a barycentric mesh (:func:`_locate`).
    Returns the scored images, most important first, and how many of them hold
    ``fraction`` of the total (Doerfler marking)."""
    R, G, d = chain.ramps, images.shape[2], images.shape[3]
    zs, score = [], []
    for i in range(R):
        Z = images[i].reshape(R * G, d)
        corners, weights, inside = located[i]
        good = np.all(np.isfinite(Z), axis=1) & inside
        Zg, mc, w = Z[good], m[i * G + corners[good]], weights[good]
        with np.errstate(invalid="ignore"):
            interp = np.sum(np.where(w > 0, w * mc, 0.0), axis=1)
            e = np.sum(np.where(w > 0, w * np.abs(mc - interp[:, None]), 0.0), axis=1)
        # Outside the hull an image goes to its nearest point: the spread of m over its
        # d + 1 nearest points about that point's value (on floor steps, about the
        # nearest that is a state of this cell; the others, NaN, left out).
        out = np.flatnonzero(np.count_nonzero(w > 0, axis=1) == 1)
        if out.size and G > d:
            import warnings

            _, nb = bary.tree.query(bary.whiten(Zg[out]), k=d + 1)
            mn = m[i * G + nb]  # NaN where a neighbour is no state of this cell
            ref = mn[np.arange(len(mn)), np.argmax(np.isfinite(mn), axis=1)][:, None]
            with np.errstate(invalid="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # all neighbours NaN: no score
                e[out] = np.nanmean(np.abs(mn - ref), axis=1)
        c = v[good] * chain.prob[i] * np.nan_to_num(e, nan=0.0, posinf=0.0)
        zs.append(Zg[c > 0])
        score.append(c[c > 0])
    zs, score = np.concatenate(zs), np.concatenate(score)
    if not score.size:
        return zs, 0
    order = np.argsort(-score, kind="stable")
    cum = np.cumsum(score[order])
    return zs[order], int(np.searchsorted(cum, fraction * cum[-1])) + 1


def _refined_points(chain, points, images, whiten, m, v, bary, located, fraction, radius, level, room):
    """The points one refinement round adds, and its level: the marked images
    (:func:`_refinement_candidates`) farther than ``radius * 2^(-level'/d)`` from every
    point, thinned at that spacing, the most important first, at most ``room``; when
    they are fewer than a quarter of the mesh's points, the next most important
    images up to that many (so that a concentrated indicator does not refine one
    spot alone).  ``level'`` is the first level past ``level`` (of the next eight) at
    which any marked image is that far: where they are all closer, the mesh already
    resolves them at that spacing."""
    cand, marked = _refinement_candidates(chain, images, m, v, bary, located, fraction)
    d = points.shape[1]
    for nxt in range(level + 1, level + 9) if marked else ():
        spacing = radius * 2.0 ** (-nxt / d)
        far, wc = _far(points, cand[:marked], whiten, spacing)
        if len(far):
            kept, _ = _thin(far, wc, spacing, range(len(far)), room)
            if len(kept) < len(points) // 4 and marked < len(cand):
                far, wc = _far(points, cand, whiten, spacing)
                kept, _ = _thin(far, wc, spacing, range(len(far)), min(room, len(points) // 4))
            return far[kept], nxt
    return cand[:0], level


def _stationary_cov(model, cycle, terrain, zs, tol):
    """Linear stationary covariance of the section coordinates under the terrain: its
    slopes, its floor steps, or the sum of both (independent) on a DiscreteTerrain."""
    nominal = model.hybrid.section
    x0 = np.asarray(cycle.state, float)
    Rz = np.array([nominal.reduce(x0 + e) - zs for e in np.eye(x0.size)]).T  # reduce is linear
    P = np.zeros((zs.size, zs.size))
    for disturbance, std in terrain._components:
        if std > 0:  # a disturbance without spread needs no linearization (which could fail)
            gs = gait_sensitivity(model, cycle, tol=tol, disturbance=disturbance)
            P += Rz @ gs.gramian() @ Rz.T * std ** 2
    return P


def _whitener(P, zs):
    """``w = W (z - z*)`` with ``W' W = P^-1``; eigenvalues floored at 1e-4 of the
    largest (a direction the linear analysis calls deterministic gets 1 % of the
    largest standard deviation) so that the metric stays finite."""
    lam, V = np.linalg.eigh(0.5 * (P + P.T))
    top = max(float(lam.max()), 1e-300)
    W = (V / np.sqrt(np.maximum(lam, 1e-4 * top))).T
    return lambda Z: (np.asarray(Z, float) - zs) @ W.T


def markov_mfpt(model, cycle, *, terrain, mesh="reachable", span=None, span_factor=10.0, radius=None,
                refine=None, refine_fraction=0.5, max_points=None, interpolation="barycentric", tol=None,
                backend="scipy", workers=2, progress=False) -> MarkovMFPT:
    """Mean first-passage time of ``cycle`` on ``terrain`` from the Markov chain on a
    mesh of the Poincaré section (module docstring).

    Parameters
    ----------
    model : passive slope walker
    cycle : LimitCycle
        A converged period-one gait of ``model`` (the mesh is centred on it).
    terrain : DiscreteSlopes, DiscreteHeights or DiscreteTerrain
        The ramps and their probabilities (``DiscreteSlopes.gaussian(sigma, n)``),
        floor steps on the nominal slope (``DiscreteHeights.gaussian(sigma, n)``, model
        length units), or both at once (``DiscreteTerrain(slopes, heights)``: cells are
        their pairs, ramp-major); module docstring.
    mesh : "reachable", int, or sequence of int
        ``"reachable"`` (default): the mesh that follows the reachable set (module
        docstring).  An integer or one per section coordinate (>= 2 each): a
        rectangular mesh of that many points per coordinate, which converges on 1-D
        sections but not, at affordable sizes, on the compass gait's 3-D one.
    span : sequence of float, optional
        Rectangular mesh: half-width in each section coordinate (model units).
        Default: ``span_factor`` times the linear stationary standard deviation of that
        coordinate under the terrain's spread (:func:`gait_sensitivity`).
    radius : float, optional
        Reachable-set mesh: its base spacing, in linear stationary standard deviations
        (> 0): every image is within ``radius`` of a mesh point.  Halving it multiplies
        the points by about ``2^d``.  Default: 0.5 on sections of two or more
        coordinates, 0.05 on a 1-D section, then refined (``refine``).
    refine : int, optional
        Reachable-set mesh: rounds of goal-oriented refinement (>= 0; module
        docstring).  Each round solves the chain, marks the images that carry
        ``refine_fraction`` of an indicator of the MFPT's interpolation error, and adds
        them as mesh points where they are farther than the round's spacing
        (``radius * 2^(-k/d)`` in round ``k``) from every point, then closes the mesh
        again at ``radius``.  Each round adds 25 to 40 % points on the compass gait.
        Default 10 (the compass gait at 0.26 degrees: 50.91 steps at 8 500 points, 18 s
        on the fast backend, against 51.02 by Monte Carlo, where the unrefined mesh
        needs 68 000 points for 50.80; the rimless wheel: 33.87 steps at 780 points
        against 33.93).  ``history`` lists every round: refine until the MFPT stops
        changing.  A rectangular mesh is not refined.  Ctrl-C during a round returns
        the last round solved (``interrupted=True``).
    refine_fraction : float
        Share of the error indicator marked in each refinement round, in (0, 1].
    max_points : int, optional
        Reachable-set mesh: at most this many points (default 100 000).  Refinement
        stops there; ``complete`` is False when the closure stops there.
    interpolation : {"barycentric", "nearest"}
        How an image's probability goes to the mesh: interpolation weights
        (multilinear on a grid, barycentric on the reachable set; linear in 1-D), or
        all of it to the nearest mesh point (per coordinate on a grid, in the whitened
        metric on the reachable set).  Interpolation smears the boundary of the
        states that fall and has underestimated the MFPT in every case measured on
        ramps, by less as the mesh is refined (on floor steps the refined chain has
        also ended a little above Monte Carlo, within its interval); "nearest" has
        been closer at equal cost but not monotone in the mesh (``docs/terrain.md``).
    backend : {"scipy", "fast"}
        ``"fast"`` runs each ramp's maps as one compiled batch.  The chain costs
        ``ramps^2`` maps per mesh point: 7 ramps on a 21^3 mesh are 450 000 maps, about
        15 min on the scipy path and 15 s on the fast one.
    progress : bool
        A progress bar over the ramps (rectangular mesh) or the mesh points mapped
        (reachable set); tqdm, on stderr.

    Returns
    -------
    MarkovMFPT
        ``mfpt`` and ``metastable_mfpt`` are ``inf`` when no failure can be reached
        (from the gait, or from the quasi-stationary states).
    """
    from .._progress import progress_bar

    _check_model(model)
    check_options(backend)
    _check_discrete_terrain(model, terrain)
    if not (getattr(cycle, "success", False) and getattr(cycle, "period", 0) == 1):
        raise ValueError("cycle must be a converged period-one LimitCycle")
    _check_cycle_model(model, cycle)
    _check_count("workers", workers)
    if interpolation not in ("barycentric", "nearest"):
        raise ValueError(f"interpolation must be 'barycentric' or 'nearest', got {interpolation!r}")
    tol = resolve_tol(tol)
    dev, level = _cells(model, terrain)
    R = dev.size
    chain = _Chain(model, dev, level, np.asarray(terrain.probabilities),
                   [_section_at(model, v, g) for v, g in zip(dev, level)], tol, backend, workers)
    try:  # the chain's thread pool is shut down on every way out
        nominal = model.hybrid.section
        names = tuple(nominal.names)
        zs = nominal.reduce(cycle.state)
        d = zs.size
        reachable = isinstance(mesh, str)
        mesh_kinds = (f"'reachable', an integer >= 2, or {d} integers >= 2 (one per section coordinate "
                      f"{names})")
        if reachable:
            if mesh != "reachable":
                raise ValueError(f"mesh must be {mesh_kinds}, got {mesh!r}")
            if span is not None:
                raise ValueError("span sets a rectangular mesh's half-widths; mesh='reachable' takes radius")
            radius, refine, max_points = _check_reachable_options(d, radius, refine, refine_fraction,
                                                                  max_points, terrain)
            whiten = _whitener(_stationary_cov(model, cycle, terrain, zs, tol), zs)
            bar = progress_bar(total=None, desc="Markov chain: reachable points", unit="point",
                               enabled=progress)
            points, images, complete = _explore(chain, zs[None], whiten, radius, max_points, bar)
            if len(points) < 4 * (d + 1):
                import warnings
                warnings.warn(f"the reachable-set mesh has only {len(points)} points: radius {radius:g} is "
                              "coarse for this terrain's spread (halve it until the MFPT stops changing)",
                              stacklevel=2)
            make_locator = lambda pts, done: _Scattered(pts, whiten, radius, interpolation, done)  # noqa: E731
        else:
            if radius is not None or max_points is not None or refine not in (None, 0):
                raise ValueError("radius, refine and max_points set the reachable-set mesh; a rectangular "
                                 "mesh (mesh=int) takes span or span_factor")
            refine, radius, whiten = 0, math.nan, None
            grid = _rectangular_grid(model, cycle, terrain, zs, tol, mesh, mesh_kinds, span, span_factor, names)
            make_locator = lambda pts, done: _Grid(grid, interpolation)  # noqa: E731
            points, complete = _Grid(grid).points, True
            bar = progress_bar(total=1, desc="Markov chain: mesh", unit="mesh", enabled=progress)
            images = chain.images(points)
            bar.update()
        gait_images = _gait_images(chain, cycle)
        history, level = [], 0
        done = None  # the last round solved: what an interrupted refinement returns
        try:
            while True:
                locator = make_locator(points, complete)
                located = _locate(locator, images)
                T, fail, leave = _transitions(chain, images, located)
                m, lam, q, bound = _solve(T, fail + leave)
                absent = _absent(images)
                m[absent.ravel()] = np.nan  # no state (floor steps): never reached
                e0 = _first_step(chain, locator, gait_images, absent)
                first = 1.0 + float(e0[e0 > 0] @ m[e0 > 0])
                # An eigenvalue within rounding of 1 is a state set that (numerically) never
                # fails; NaN when ARPACK did not converge on it.
                meta = math.nan if math.isnan(lam) else 1.0 / (1.0 - lam) if lam < 1.0 - 1e-12 else math.inf
                history.append(MeshRound(len(points), chain.maps, first, meta, radius * 2.0 ** (-level / d)))
                done = (points, complete, m, lam, q, bound, fail, leave, first, meta, chain.maps,
                        chain.failed_maps, tuple(history))
                if len(history) > refine or not (complete and math.isfinite(first)) or len(points) >= max_points:
                    break
                bary = locator if interpolation == "barycentric" else _Scattered(points, whiten, radius,
                                                                                 "barycentric", complete)
                new, level = _refined_points(chain, points, images, whiten, m, _visits(T, e0, np.isfinite(m)),
                                             bary, located if bary is locator else _locate(bary, images),
                                             refine_fraction, radius, level, max_points - len(points))
                if not len(new):
                    break
                points, images, complete = _explore(chain, new, whiten, radius, max_points, bar, points, images)
            interrupted = False
        except KeyboardInterrupt:
            if done is None:  # not even the base mesh solved: nothing to return
                raise
            interrupted = True
        finally:
            bar.close()
        points, complete, m, lam, q, bound, fail, leave, first, meta, maps, failed_maps, rounds = done
        shape = (R,) + ((len(points),) if reachable else tuple(g.size for g in grid))
        return MarkovMFPT(float(first), float(meta), lam, terrain, () if reachable else grid, names,
                          m.reshape(shape), fail.reshape(shape), leave.reshape(shape), q.reshape(shape),
                          maps, failed_maps, model, points, "reachable" if reachable else "grid",
                          radius, complete, interpolation, bound, rounds, interrupted)
    finally:
        chain.close()


def _check_reachable_options(d, radius, refine, refine_fraction, max_points, terrain):
    """The reachable-set mesh's ``(radius, refine, max_points)`` with their defaults, on
    a section of ``d`` coordinates; refused early when out of range."""
    max_points = 100_000 if max_points is None else max_points
    if radius is None:
        radius = 0.05 if d == 1 else 0.5
    if not (isinstance(radius, (int, float, np.integer, np.floating)) and not isinstance(radius, bool)
            and math.isfinite(radius) and radius > 0):
        raise ValueError(f"radius must be a finite number > 0 (standard deviations), got {radius!r}")
    refine = 10 if refine is None else refine
    _check_count("refine", refine, low=0)
    if not (isinstance(refine_fraction, (int, float, np.integer, np.floating))
            and not isinstance(refine_fraction, bool) and 0 < refine_fraction <= 1):
        raise ValueError(f"refine_fraction must be a number in (0, 1], got {refine_fraction!r}")
    _check_count("max_points", max_points)
    if not any(std > 0 for _, std in terrain._components):
        raise ValueError("mesh='reachable' needs ramps of different slopes or floor steps of "
                         "different heights (its metric is the spread they cause); a single one "
                         "is a deterministic walk (on one floor step, a staircase: "
                         "find_staircase_gait), or use mesh=21 with span")
    return float(radius), int(refine), int(max_points)


def _rectangular_grid(model, cycle, terrain, zs, tol, mesh, mesh_kinds, span, span_factor, names):
    """The axes of a rectangular mesh of ``mesh`` points per coordinate about the
    cycle's section point ``zs``, half-widths ``span`` (default: ``span_factor``
    linear stationary standard deviations)."""
    d = zs.size
    try:
        n = (mesh,) * d if isinstance(mesh, (int, np.integer)) else tuple(mesh)
    except TypeError:
        n = ()
    if len(n) != d or not all(isinstance(k, (int, np.integer)) and not isinstance(k, bool)
                              and k >= 2 for k in n):
        raise ValueError(f"mesh must be {mesh_kinds}, got {mesh!r}")
    if span is None:
        check_positive_number("span_factor", span_factor, "standard deviations of the stationary spread")
        sd = np.sqrt(np.maximum(np.diag(_stationary_cov(model, cycle, terrain, zs, tol)), 0.0))
        span = np.maximum(span_factor * sd, 1e-6 * np.maximum(1.0, np.abs(zs)))
    span = np.asarray(span, float).ravel()
    if span.size != d or not np.all(np.isfinite(span) & (span > 0)):
        raise ValueError(f"span must be {d} finite numbers > 0 (half-widths in {names}), got {span}")
    return tuple(np.linspace(zs[k] - span[k], zs[k] + span[k], n[k]) for k in range(d))


def _absent(images):
    """``(ramps, G)``: the (cell, point) pairs that are no state (:meth:`_Chain.images`)."""
    return np.isinf(images[0, :, :, 0])


def _on_states(located, absent):
    """Located images with no weight on corners that are no state of the cell (a floor
    step's section does not reach every mesh point): the others' weights scaled to
    sum to 1, and outside the mesh when none is left."""
    corners, weights, inside = located
    if not absent.any():
        return located
    weights = np.where(absent[corners], 0.0, weights)
    total = weights.sum(axis=1)
    inside = inside & (total > 0)
    weights = np.divide(weights, total[:, None], out=np.zeros_like(weights), where=total[:, None] > 0)
    return corners, weights, inside


def _locate(locator, images):
    """``locator.locate`` of the images on each next cell: a list over cells of
    (corners, weights, inside) for the ``ramps * G`` (last cell, point) states, the
    weights on that cell's states only (:func:`_on_states`)."""
    R, _, G, d = images.shape
    absent = _absent(images)
    return [_on_states(locator.locate(images[i].reshape(R * G, d)), absent[i]) for i in range(R)]


def _transitions(chain, images, located):
    """The transition matrix between (last ramp, mesh point) states, and the
    probabilities that a state's next step fails or leaves the mesh, from the
    images located on the mesh (:func:`_locate`)."""
    from scipy import sparse

    R, G, d = chain.ramps, images.shape[2], images.shape[3]
    rows, cols, vals = [], [], []
    fail, leave = np.zeros(R * G), np.zeros(R * G)
    src = np.arange(R * G)  # state j * G + p
    for i in range(R):
        Z = images[i].reshape(R * G, d)
        ok = np.all(np.isfinite(Z), axis=1)
        absent = np.any(np.isinf(Z), axis=1)  # no such state: mesh error, not a fall
        corners, weights, inside = located[i]
        fail += chain.prob[i] * (~ok & ~absent)
        leave += chain.prob[i] * ((ok & ~inside) | absent)
        good = ok & inside
        keep = weights[good] > 0
        rows.append(np.repeat(src[good], corners.shape[1])[keep.ravel()])
        cols.append((i * G + corners[good])[keep])
        vals.append((chain.prob[i] * weights[good])[keep])
    N = R * G
    T = sparse.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(N, N))
    return T, fail, leave


def _solve(T, exits):
    """Expected steps to failure from every state, the largest eigenvalue, the
    quasi-stationary distribution, and the solve's error bound (``_expected_steps``)."""
    from scipy import sparse
    from scipy.sparse.linalg import ArpackNoConvergence, eigs

    N = T.shape[0]
    # States that can never fail (a closed set without exits) walk forever, and so,
    # in expectation, does every state that can reach one: m = inf there.  The others
    # only lead to each other, and (I - T) restricted to them is nonsingular.
    can = _leads_to(T, exits > 0)  # states from which failure is reachable
    forever = _leads_to(T, ~can)
    finite = ~forever
    m = np.full(N, np.inf)
    bound = 0.0
    if finite.any():
        A = (sparse.identity(int(finite.sum()), format="csc") - T[finite][:, finite]).tocsc()
        m[finite], bound = _expected_steps(A)
    lam, q = 1.0, np.zeros(N)
    if can.all():
        if N <= 400:
            w, V = np.linalg.eig(T.T.toarray())
            k = int(np.argmax(w.real))
            lam, q = float(w[k].real), np.abs(V[:, k].real)
        else:
            try:
                w, V = eigs(T.T, k=1, which="LR", maxiter=max(1000, 10 * N))
            except ArpackNoConvergence as exc:  # keep what converged, else say so
                w, V = exc.eigenvalues, exc.eigenvectors
            if len(w):
                lam, q = float(w[0].real), np.abs(V[:, 0].real)
            else:
                lam, q = math.nan, np.full(N, math.nan)
        q = q / q.sum()
    return m, lam, q, bound


def _leads_to(T, target):
    """States from which ``target`` is reachable (``target`` included), backwards
    through the nonzero pattern of ``T``."""
    reach = np.asarray(target, bool).copy()
    TT = T.T.tocsr()
    frontier = np.nonzero(reach)[0]
    while frontier.size:
        pred = np.unique(TT[frontier].indices)
        pred = pred[~reach[pred]]
        reach[pred] = True
        frontier = pred
    return reach


def _expected_steps(A):
    """Solve ``A m = 1`` for ``A = I - T`` (an M-matrix) and bound the error.

    BiCGSTAB, which needs no factorization (the Delaunay coupling of a reachable-set
    mesh fills a sparse LU in: 7 s against 0.02 s on 22 000 states), refined on its
    true residual ``r = 1 - A x``; a sparse LU when that does not reach 1e-10 (or
    ``1e-14 |A|_inf |x|_inf`` where rounding allows no better).  Since
    ``A^-1 >= 0`` elementwise and ``A^-1 1 = m``, ``|x - m| <= |r|_inf m`` state by
    state: ``|r|_inf`` is a bound on the relative error of every expected time, and is
    returned with the solution (the better of the two solves).  Rounding limits it to
    about ``1e-16 * max(m)``.
    """
    from scipy.sparse.linalg import bicgstab, spsolve

    b = np.ones(A.shape[0])
    norm_A = float(abs(A).sum(axis=1).max())
    x = np.zeros_like(b)
    best, best_r = x, 1.0
    res = b

    def enough(r, x):  # 1e-10, or as close as rounding at this |m| allows
        return r <= max(1e-10, 1e-14 * norm_A * float(np.abs(x).max()))

    for _ in range(4):  # BiCGSTAB, then iterative refinement on the true residual
        dx, info = bicgstab(A, res, rtol=1e-12, atol=0.0, maxiter=2000)
        if not np.all(np.isfinite(dx)):
            break
        x = x + dx
        res = b - A @ x
        r = float(np.abs(res).max())
        if r < best_r:
            best, best_r = x, r
        if enough(best_r, best) or info != 0:
            break
    if enough(best_r, best):
        return best, best_r
    y = spsolve(A, b)
    r = float(np.abs(b - A @ y).max()) if np.all(np.isfinite(y)) else math.inf
    return (y, r) if r < best_r else (best, best_r)


def _gait_images(chain, cycle):
    """``z'`` (ramps, d) of the gait's first step, landed on the nominal slope, on each
    ramp (NaN where it fails)."""
    out = []
    for i in range(chain.ramps):
        start = chain.model.on_ramp(cycle.state, chain.dev[i])
        (post,), nf = _steps(chain.model, chain.dev[i], chain.level[i], np.array([start]), chain.tol,
                             chain.backend, chain.workers, chain.executor)
        chain.maps += 1
        chain.failed_maps += nf
        out.append(chain.sections[i].reduce(post) if np.all(np.isfinite(post))
                   else np.full(len(chain.sections[i].names), np.nan))
    return np.array(out)


def _first_step(chain, locator, gait_images, absent):
    """The distribution over chain states after the gait's first step (its mass short
    of 1 is the probability that the step fails or leaves the mesh): the MFPT from the
    gait is ``1 + e0 . m``.  ``absent``: :func:`_absent`."""
    G = absent.shape[1]
    e0 = np.zeros(chain.ramps * G)
    for i in range(chain.ramps):
        corners, weights, inside = _on_states(locator.locate(gait_images[i:i + 1]), absent[i])
        if inside[0]:
            np.add.at(e0, i * G + corners[0], chain.prob[i] * weights[0])
    return e0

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
    ``z`` on a rectangular mesh around the gait's ``z*``.  From ``(j, z)``, ramp ``i``
    (probability ``p_i``): the same configuration described on ramp ``i``
    (``on_ramp(lift(z), d_i - d_j)``), one step at slope ``gamma + d_i``, ``z'`` on
    ramp ``i``'s section.  The probability goes to the ``2^d`` mesh points of the cell
    around ``z'`` with multilinear weights.  A step that fails (a fall, a trip, no
    impact) goes to the absorbing failure state, and so does a ``z'`` outside the
    mesh: that part is mesh error, not a fall, and is reported separately
    (:attr:`MarkovMFPT.leave_share`) so that the mesh can be enlarged.

Results
    Expected steps to failure ``m`` from every mesh state solve ``(I - T) m = 1``
    (steps attempted, the failing one included, as :attr:`FirstPassage.mfpt` counts
    them).  The gait's MFPT averages the first step from the gait's own state over the
    ramps.  The largest eigenvalue ``lambda`` of ``T`` gives the metastable MFPT
    ``1 / (1 - lambda)``: the expected time to failure from the quasi-stationary
    distribution (its left eigenvector), the rate at which a long-lived walker fails.

Accuracy
    The chain is exact for the discretized terrain up to the mesh interpolation;
    refine ``mesh`` until the MFPT stops changing, and keep ``leave_share`` small.
    It uses ``len(terrain.deviations)**2 * prod(mesh)`` step maps.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import product

import numpy as np

from ..hybrid.simulate import check_options
from ..hybrid.tolerances import DEFAULT_TOLERANCES
from .step_map import step_map
from .terrain import DiscreteSlopes, _check_count, _check_cycle_model, _check_model, gait_sensitivity

__all__ = ["MarkovMFPT", "markov_mfpt"]


@dataclass(frozen=True)
class MarkovMFPT:
    """First-passage times of a gait from the Markov chain of :func:`markov_mfpt`.

    Attributes
    ----------
    mfpt : float
        Expected steps to failure starting on the gait (landed on the nominal slope).
    metastable_mfpt : float
        ``1 / (1 - eigenvalue)``: expected steps to failure from the quasi-stationary
        distribution.
    eigenvalue : float
        Largest eigenvalue of the transition matrix among the non-failed states.
    terrain : DiscreteSlopes
    grid : tuple of ndarray
        Mesh values of each section coordinate (``section_names``).
    expected_steps, fail_probability, leave_probability, quasi_stationary : ndarray
        Per chain state, shape ``(ramps, *mesh)``: expected steps to failure; the
        probability that the next step fails; that it leaves the mesh; the
        quasi-stationary distribution (sums to 1).
    maps : int
        Step maps computed.
    failed_maps : int
        Of those, integrations that failed (counted as failures, as a fall would be;
        :func:`first_passage` censors them instead): should be 0.
    """

    mfpt: float
    metastable_mfpt: float
    eigenvalue: float
    terrain: DiscreteSlopes
    grid: tuple
    section_names: tuple
    expected_steps: np.ndarray = field(repr=False)
    fail_probability: np.ndarray = field(repr=False)
    leave_probability: np.ndarray = field(repr=False)
    quasi_stationary: np.ndarray = field(repr=False)
    maps: int = 0
    failed_maps: int = 0
    model: object = field(default=None, repr=False, compare=False)

    @property
    def leave_share(self) -> float:
        """Share of the quasi-stationary failure rate that is the mesh being left
        rather than a fall: mesh error, keep it small (enlarge ``span``)."""
        q = self.quasi_stationary
        if not q.any():  # no quasi-stationary distribution: nothing fails
            return 0.0
        fall, leave = float(np.sum(q * self.fail_probability)), float(np.sum(q * self.leave_probability))
        return leave / (fall + leave) if fall + leave > 0 else 0.0

    def _repr_html_(self):
        from .._display import html_table

        rows = [("MFPT from the gait", self.mfpt, "steps"),
                ("metastable MFPT", self.metastable_mfpt, "steps"),
                ("eigenvalue", self.eigenvalue, ""), ("ramps", str(len(self.terrain.deviations)), ""),
                ("terrain std", self.terrain.std, "rad"),
                ("mesh", " x ".join(f"{g.size} {n}" for g, n in zip(self.grid, self.section_names)), ""),
                ("leave_share", self.leave_share, ""), ("maps", str(self.maps), ""),
                ("failed_maps", str(self.failed_maps), "")]
        name = type(self.model).__name__ if self.model is not None else "walker"
        return html_table(f"Markov-chain first passage of {name}", rows,
                          note="check convergence in the mesh before quoting a number")

    def __repr__(self):
        mesh = "x".join(str(g.size) for g in self.grid)
        return (f"MarkovMFPT(mfpt={self.mfpt:.6g} steps, metastable_mfpt={self.metastable_mfpt:.6g} steps, "
                f"ramps={len(self.terrain.deviations)}, mesh={mesh} on {self.section_names}, "
                f"leave_share={self.leave_share:.3g}, maps={self.maps})")


def _section_at(model, dev):
    return model.with_params(gamma=model.gamma + dev).hybrid.section


def _steps(model, dev, X, tol, backend, workers):
    """Post-impact states (ramp frame; NaN rows for steps that did not complete) of one
    step at slope ``gamma + dev`` from each row of ``X`` (ramp frame), and the number
    of integration failures among them."""
    m = model.with_params(gamma=model.gamma + dev)
    if backend == "fast":
        from ..fast import step_map_batch

        r = step_map_batch(m, X, tol=tol, workers=workers, chunk=max(8, -(-len(X) // workers)))
        out = r.states[:, 0].copy()
        out[~r.success] = np.nan
        return out, int(np.sum(r.status == "failed"))
    out = np.full(X.shape, np.nan)
    failed = 0
    for k, x in enumerate(X):
        r = step_map(m, x, tol=tol, validate=False)
        if r.success:
            out[k] = r.state
        failed += r.status == "failed"
    return out, failed


def _can_fail(T, exits):
    """States from which the failure state is reachable: those with an exit, and
    (backwards through the nonzero pattern of ``T``) every state leading to one."""
    reach = exits > 0
    TT = T.T.tocsr()
    frontier = np.nonzero(reach)[0]
    while frontier.size:
        pred = np.unique(TT[frontier].indices)
        pred = pred[~reach[pred]]
        reach[pred] = True
        frontier = pred
    return reach


def _locate(grid, Z):
    """Multilinear interpolation of the points ``Z`` (N, d) on ``grid``: (corners
    (N, 2^d) flat indices, weights (N, 2^d), inside (N,) bool)."""
    N, d = Z.shape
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
    corners, weights = [], []
    for bits in product((0, 1), repeat=d):
        b = np.array(bits)
        corners.append(np.ravel_multi_index(tuple((lo + b).T), shape))
        weights.append(np.prod(np.where(b == 1, t, 1.0 - t), axis=1))
    return np.array(corners).T, np.array(weights).T, inside


def markov_mfpt(model, cycle, *, terrain, mesh=21, span=None, span_factor=10.0, tol=None,
                backend="scipy", workers=2, progress=False) -> MarkovMFPT:
    """Mean first-passage time of ``cycle`` on ``terrain`` from the Markov chain on a
    mesh of the Poincaré section (module docstring).

    Parameters
    ----------
    model : passive slope walker
    cycle : LimitCycle
        A converged period-one gait of ``model`` (the mesh is centred on it).
    terrain : DiscreteSlopes
        The ramps and their probabilities (``DiscreteSlopes.gaussian(sigma, n)``).
    mesh : int or sequence of int
        Mesh points per section coordinate (>= 2 each).
    span : sequence of float, optional
        Half-width of the mesh in each section coordinate (model units).  Default:
        ``span_factor`` times the linear stationary standard deviation of that
        coordinate under the terrain's spread (:func:`gait_sensitivity`).
    backend : {"scipy", "fast"}
        ``"fast"`` runs each ramp's maps as one compiled batch.  The chain costs
        ``ramps^2 * prod(mesh)`` maps: 7 ramps on a 21^3 mesh are 450 000 maps, about
        15 min on the scipy path and 15 s on the fast one.
    progress : bool
        A progress bar over the ramps (tqdm, on stderr).

    Returns
    -------
    MarkovMFPT
        ``mfpt`` and ``metastable_mfpt`` are ``inf`` when no failure can be reached
        (from the gait, or from the quasi-stationary states).
    """
    from .._progress import progress_bar

    from scipy import sparse
    from scipy.sparse.linalg import eigs, spsolve

    _check_model(model)
    check_options(backend)
    if not isinstance(terrain, DiscreteSlopes):
        raise ValueError(f"terrain must be a DiscreteSlopes, got {type(terrain).__name__}")
    if not (getattr(cycle, "success", False) and getattr(cycle, "period", 0) == 1):
        raise ValueError("cycle must be a converged period-one LimitCycle")
    _check_cycle_model(model, cycle)
    if not abs(model.gamma) + max(map(abs, terrain.deviations)) < math.pi / 2:
        raise ValueError("terrain: every ramp must have a slope in (-pi/2, pi/2) rad")
    _check_count("workers", workers)
    tol = DEFAULT_TOLERANCES if tol is None else tol
    dev = np.asarray(terrain.deviations)
    prob = np.asarray(terrain.probabilities)
    R = dev.size
    sections = [_section_at(model, v) for v in dev]
    nominal = model.hybrid.section
    names = tuple(nominal.names)
    zs = nominal.reduce(cycle.state)
    d = zs.size
    n = (mesh,) * d if isinstance(mesh, (int, np.integer)) else tuple(mesh)
    if len(n) != d or not all(isinstance(k, (int, np.integer)) and k >= 2 for k in n):
        raise ValueError(f"mesh must be an integer >= 2 or {d} of them (one per section coordinate "
                         f"{names}), got {mesh!r}")
    if span is None:
        gs = gait_sensitivity(model, cycle, tol=tol)
        x0 = np.asarray(cycle.state, float)
        Rz = np.array([nominal.reduce(x0 + e) - zs for e in np.eye(x0.size)]).T  # reduce is linear
        sd = np.sqrt(np.maximum(np.diag(Rz @ gs.gramian() @ Rz.T), 0.0)) * terrain.std
        span = np.maximum(span_factor * sd, 1e-6 * np.maximum(1.0, np.abs(zs)))
    span = np.asarray(span, float).ravel()
    if span.size != d or not np.all(np.isfinite(span) & (span > 0)):
        raise ValueError(f"span must be {d} finite numbers > 0 (half-widths in {names}), got {span}")
    grid = tuple(np.linspace(zs[k] - span[k], zs[k] + span[k], n[k]) for k in range(d))
    G = int(np.prod(n))
    Zg = np.array(np.meshgrid(*grid, indexing="ij")).reshape(d, G).T
    rows, cols, vals = [], [], []
    fail = np.zeros(R * G)
    leave = np.zeros(R * G)
    maps = failed_maps = 0
    lifted = [np.array([sections[j].lift(z) for z in Zg]) for j in range(R)]
    bar = progress_bar(total=R, desc="Markov chain: ramps", unit="ramp", enabled=progress)
    for i in range(R):
        starts = np.concatenate([np.array([model.on_ramp(x, dev[i] - dev[j]) for x in lifted[j]])
                                 for j in range(R)])
        post, nf = _steps(model, dev[i], starts, tol, backend, workers)
        maps += len(starts)
        failed_maps += nf
        bar.update()
        ok = np.all(np.isfinite(post), axis=1)
        Z = np.full((len(post), d), np.nan)
        Z[ok] = np.array([sections[i].reduce(x) for x in post[ok]]).reshape(-1, d)
        corners, weights, inside = _locate(grid, Z)
        src = np.arange(R * G)
        fail += prob[i] * ~ok
        leave += prob[i] * (ok & ~inside)
        good = ok & inside
        rows.append(np.repeat(src[good], corners.shape[1]))
        cols.append((i * G + corners[good]).ravel())
        vals.append((prob[i] * weights[good]).ravel())
    bar.close()
    N = R * G
    T = sparse.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(N, N))
    # States that can never fail (a closed set without exits) walk forever: m = inf
    # there, and (I - T) is singular on them, so the solve runs on the others only.
    can = _can_fail(T, fail + leave)
    m = np.full(N, np.inf)
    sub_T = T[can][:, can]
    if can.any():
        m[can] = spsolve((sparse.identity(int(can.sum()), format="csc") - sub_T).tocsc(),
                         np.ones(int(can.sum())))
    lam, q = 1.0, np.zeros(N)
    if can.all():
        if N <= 400:
            w, V = np.linalg.eig(T.T.toarray())
            k = int(np.argmax(w.real))
            lam, q = float(w[k].real), np.abs(V[:, k].real)
        else:
            w, V = eigs(T.T, k=1, which="LR")
            lam, q = float(w[0].real), np.abs(V[:, 0].real)
        q = q / q.sum()
    # From the gait: its first step on each ramp, then the chain.
    starts = [model.on_ramp(cycle.state, v) for v in dev]
    first = 1.0
    for i in range(R):
        (post,), nf = _steps(model, dev[i], np.array([starts[i]]), tol, backend, workers)
        maps += 1
        failed_maps += nf
        if np.all(np.isfinite(post)):
            corners, weights, inside = _locate(grid, sections[i].reduce(post).reshape(1, d))
            if inside[0]:
                w_i = weights[0][weights[0] > 0]
                first += prob[i] * float(w_i @ m[i * G + corners[0][weights[0] > 0]])
    shape = (R,) + n
    # An eigenvalue within rounding of 1 is a state set that (numerically) never fails.
    meta = 1.0 / (1.0 - lam) if lam < 1.0 - 1e-12 else math.inf
    return MarkovMFPT(float(first), float(meta), lam, terrain, grid, names, m.reshape(shape),
                      fail.reshape(shape), leave.reshape(shape), q.reshape(shape), maps,
                      failed_maps, model)

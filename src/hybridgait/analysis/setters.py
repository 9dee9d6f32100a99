"""Setters for parameters that are coupled by a model's constraints.

The kneed walker's ratios are tied by eq. (5) of Roa et al. (2007) (``m1 = m2 + m3``,
``b1`` the leg's centre of mass), so ``mu1`` cannot change alone.  A setter maps
named study variables to a consistent model; it is a picklable class so that sweeps
can ship it to worker processes.
"""
from __future__ import annotations

__all__ = ["KneedPhysical"]


class KneedPhysical:
    """Vary the kneed walker through physical quantities, rebuilt with ``from_physical``.

    Study variables (each optional in ``values``):

    * ``mc`` (kg), ``gamma`` (rad), and any ``from_physical`` argument directly;
    * ``m2_fraction = m2 / (m2 + m3)`` with the leg mass ``m2 + m3`` fixed
      (claim (9): ``m2 >= m3`` is ``m2_fraction >= 1/2``, i.e. ``mu1 >= mu2``);
    * ``thigh_com = a2 / l2`` with the thigh length fixed (claim (10): ``a2 >= b2``,
      equivalently ``beta1 >= beta2``, is ``thigh_com >= 1/2``);
    * ``shank_com = a3 / l3`` with the shank length fixed (claim (10): ``a3 >= b3`` is
      ``shank_com >= 1/2``);
    * ``mu = mc / m1`` with the leg mass fixed (claim (9): ``mc > m2 + m3`` is ``mu > 1``).

    Parameters
    ----------
    **base : float
        Physical quantities (``mc, m2, m3`` in kg, ``a2, b2, a3, b3`` in m) of the
        walker varied from; the ones not given are the varied model's own
        (:attr:`KneedWalker.physical_params`), so ``KneedPhysical()`` varies whatever
        kneed walker it is given.  (:attr:`EXAMPLE` holds the paper's example, the
        default ``KneedWalker()``.)
    options : dict, optional
        Keyword options of ``KneedWalker.from_physical`` (``stance_leg``,
        ``heel_strike``); those not given are the varied model's own.
    """

    #: The paper's example (Yamakita & Asano 2001), kg and m.
    EXAMPLE = dict(mc=10.0, m2=3.5, m3=1.5, a2=0.15, b2=0.35, a3=0.35, b3=0.25)

    def __init__(self, options=None, **base):
        unknown = sorted(set(base) - set(self.EXAMPLE))
        if unknown:
            raise ValueError(f"KneedPhysical: unknown physical quantities {unknown}; "
                             f"allowed {sorted(self.EXAMPLE)}")
        self.physical = dict(base)
        self.options = dict(options or {})
        bad = sorted(set(self.options) - {"stance_leg", "heel_strike"})
        if bad:
            raise ValueError(f"KneedPhysical: options must be among ['heel_strike', 'stance_leg'], "
                             f"got {bad}")

    def _physical(self, model):
        return {**model.physical_params, **self.physical}

    def _options(self, model):
        return {"stance_leg": model.stance_leg, "heel_strike": model.heel_strike, **self.options}

    def base(self, model, name):
        p = self._physical(model)
        derived = {"m2_fraction": p["m2"] / (p["m2"] + p["m3"]), "thigh_com": p["a2"] / (p["a2"] + p["b2"]),
                   "shank_com": p["a3"] / (p["a3"] + p["b3"]), "mu": p["mc"] / (p["m2"] + p["m3"]),
                   "gamma": model.gamma}
        if name in derived:
            return derived[name]
        if name in p:
            return p[name]
        raise ValueError(f"param must be one of {sorted(set(derived) | set(p))}, got {name!r}")

    def __call__(self, model, values):
        from ..models import KneedWalker

        p = self._physical(model)
        gamma = values.get("gamma", model.gamma)
        m1, l2, l3 = p["m2"] + p["m3"], p["a2"] + p["b2"], p["a3"] + p["b3"]
        for k, v in values.items():
            if k == "m2_fraction":
                p["m2"], p["m3"] = v * m1, (1 - v) * m1
            elif k == "thigh_com":
                p["a2"], p["b2"] = v * l2, (1 - v) * l2
            elif k == "shank_com":
                p["a3"], p["b3"] = v * l3, (1 - v) * l3
            elif k == "mu":
                p["mc"] = v * m1
            elif k in p:
                p[k] = v
            elif k != "gamma":
                self.base(model, k)  # raises with the allowed names
        return KneedWalker.from_physical(gamma=gamma, g=model.g, **p, **self._options(model))

    def __repr__(self):
        items = [f"{k}={v!r}" for k, v in self.physical.items()]
        if self.options:
            items.append(f"options={self.options!r}")
        return f"KneedPhysical({', '.join(items)})"

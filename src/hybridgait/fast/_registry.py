"""Which models have compiled kernels, and how their results are read (no numba here).

A :class:`KernelSpec` names the kernel fragments of a model (``fast/kernels/``) and
what the Python side needs to interpret a run: the phases and guards in the
model's order (checked against its :class:`~hybridgait.hybrid.HybridSystem`), the
messages of the reset's invalidity codes and the impulse length.
"""
from __future__ import annotations

from dataclasses import dataclass

__all__ = ["KernelSpec", "SPECS", "spec_for", "spec_key"]


@dataclass(frozen=True)
class KernelSpec:
    """Kernel description of one model class.

    Attributes
    ----------
    fragments : tuple of str
        Modules of ``hybridgait.fast.kernels`` composed, in order, with the engine.
    equations : str
        The ``models/_generated`` module the kernels compile (its text is hashed
        into the composed module's name, so regenerating it recompiles).
    phases : tuple of str
        Phase names in kernel index order (the model's ``hybrid.phases`` order).
    guards : tuple of tuple of str
        Guard names of each phase, in the order of ``Phase.guards``.
    reasons : tuple of str
        Message of reset invalidity code ``k`` at ``reasons[k - 1]``.
    impulse_dims : tuple of int
        Length of the impulse vector of the reset leaving each phase.
    impacts_per_step : int
        Upper bound on impacts per step (buffer sizing).
    substitutions : tuple of (str, str)
        Text replacements applied to the fragments (model variants).
    """

    fragments: tuple
    equations: str
    phases: tuple
    guards: tuple
    reasons: tuple
    impulse_dims: tuple = (2,)
    impacts_per_step: int = 1
    substitutions: tuple = ()


_LEG_GUARDS = (("heel_strike", "fall_backward", "fall_forward", "fall_back_horizontal"),)

SPECS = {
    "CompassGait": KernelSpec(
        ("common", "legs", "compass_gait"), "compass_gait", ("swing",), _LEG_GUARDS,
        ("heel-strike impulse would pull the foot into the ground",
         "trailing foot does not leave the ground after heel strike")),
    "AsymmetricCompassGait": KernelSpec(
        ("common", "legs", "asymmetric_compass_gait"), "asymmetric_compass_gait", ("stance_1", "stance_2"),
        _LEG_GUARDS * 2,
        ("heel-strike impulse would pull the foot into the ground",
         "trailing foot does not leave the ground after heel strike"), (2, 2), 2),
    "SimplestWalker": KernelSpec(
        ("common", "legs", "simplest_walker"), "simplest_walker", ("swing",), _LEG_GUARDS,
        ("heel-strike impulse would pull the foot",)),
    "RimlessWheel": KernelSpec(
        ("common", "rimless_wheel"), "rimless_wheel", ("roll",), (("heel_strike", "fall_backward", "fall_back_rear_spoke"),),
        ("impulse would pull the spoke",)),
}

_KNEED_GUARDS = (("knee_strike", "early_heel_strike", "stance_lift_off", "fall_backward", "fall_forward"),
                 ("heel_strike", "knee_unlock", "stance_lift_off", "fall_backward", "fall_forward"))
_KNEED_REASONS = (
    "stance foot would leave the ground at knee strike (negative normal impulse)",
    "knee locks with the swing foot already below the ground in front of the stance foot",
    "knee locks with the swing foot already below the ground behind the stance foot",
    "knee does not stay locked after knee strike (the stop would have to pull)",
    "stance foot normal force not positive after knee strike",
    "heel-strike impulse would pull the foot into the ground",
    "trailing foot does not leave the ground after heel strike",
    "new stance foot normal force not positive after heel strike",
    "swing knee would hyperextend after heel strike instead of flexing",
)
for _leg in ("segmented", "lumped"):
    SPECS[f"KneedWalker[{_leg}]"] = KernelSpec(
        ("common", "kneed_walker", f"kneed_heel_{_leg}"), "kneed_walker", ("unlocked", "locked"),
        _KNEED_GUARDS, _KNEED_REASONS, (3, 2), 2, (("KW_", f"{_leg}_"),))


#: The 7-link biped closed by a ``TwistingWalkingController`` (any of the library's laws;
#: the super-twisting law's states follow the 12 joint states).  Guards in
#: the order of ``Biped7.hybrid_system`` with a controller; a model without contact
#: checks (or without a friction limit) uses the first 6 (or 9).
SPECS["Biped7"] = KernelSpec(
    ("common", "biped7"), "biped7", ("single_support",),
    (("heel_strike", "scuff", "swing_heel", "swing_toe", "fall", "decoupling", "lift_off", "cop_toe",
      "cop_heel", "slip_back", "slip_forward"),),
    ("impact impulse would pull the new support foot into the ground",
     "impact impulse centre is off the new foot's sole",
     "swing foot lands tilted",
     "old support foot does not lift off",
     "contact invalid at the start of a phase",
     "impact matrix is singular"),
    (6,), 1)


def spec_key(model) -> str:
    """Registry key of ``model``: its class name, with the variant where there are several."""
    name = type(model).__name__
    if name == "KneedWalker":
        if model.heel_strike != "derived":
            raise ValueError("backend='fast' compiles the derived heel strike only; "
                             f"heel_strike={model.heel_strike!r} needs backend='scipy'")
        return f"KneedWalker[{model.stance_leg}]"
    return name


def spec_for(model) -> KernelSpec:
    """The kernel spec of ``model``; ``ValueError`` if it has none."""
    key = spec_key(model)
    try:
        return SPECS[key]
    except KeyError:
        raise ValueError(f"backend='fast' has no compiled kernels for {key}; available: "
                         f"{sorted(SPECS)} (use backend='scipy')") from None

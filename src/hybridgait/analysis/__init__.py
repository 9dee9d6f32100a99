"""Analysis of walkers: step maps, limit cycles, Jacobians, continuation, sweeps, basins,
random terrain, staircases."""
from .accuracy import MapError, step_map_error  # noqa: F401
from .basin import BASIN_CLASSES, Basin, basin_of_attraction  # noqa: F401
from .continuation import Bifurcation, Branch, continue_cycles, switch_branch  # noqa: F401
from .params import set_params  # noqa: F401
from .energetics import EnergyBudget, energy_budget, step_budgets  # noqa: F401
from .diagram import BifurcationDiagram, attractor_period, bifurcation_diagram  # noqa: F401
from .jacobian import (SectionMapJacobian, StepJacobian, fd_jacobian, section_map_jacobian,  # noqa: F401
                       step_jacobian)
from .limit_cycle import (LimitCycle, SectionMapResult, find_limit_cycle, section_jacobian,  # noqa: F401
                          section_map)
from .step_map import StepResult, step_map  # noqa: F401
from .setters import KneedPhysical  # noqa: F401
from .sweep import closed_loop_guess, default_executor, sweep  # noqa: F401
from .terrain import (DiscreteHeights, DiscreteSlopes, DiscreteTerrain, FirstPassage, GaitSensitivity,  # noqa: F401
                      TerrainWalk, first_passage, gait_sensitivity, gait_sensitivity_norm, terrain_step,
                      walk_terrain)
from .markov import MarkovMFPT, MeshRound, markov_mfpt  # noqa: F401
from .stairs import StaircaseGait, find_staircase_gait, staircase_gaits  # noqa: F401

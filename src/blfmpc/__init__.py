"""blfmpc: the elliptical-obstacle Gaussian BLF guidance with a heading MPC (Zhang, Ding, Du 2024),
its baseline (the paper's ref. [11]) and a testbed around them.

The subpackages follow the data flow, each importing only those listed before it
(held by the import-linter contracts in ``pyproject.toml``):

==================  ===========================================================================
``errors``          the one-line configuration errors every layer raises
``registry``        the registries of controllers, plants and constructions (name, parameter
                    dataclass, config section, display name) and their plugin entry points
``geometry``        the world (physical shapes), obstacle models and their constructions,
                    paper cases, benchmark scenarios and the shortest path L*
``guidance``        the guidance field (Eqs. 3-4, 11-13), local-minimum remedies, the heading
                    MPC (Eqs. 5-9) and the controllers (Eq. 10 speed law)
``plants``          the vehicles: unicycle and the Otter hull (3-DOF), integrators
``sim``             the closed loop and its stop rules, per-run metrics, the field's flow lines
``analysis``        statistics (intervals, paired tests), figures and the report's verdict rules
``pipeline``        the composition root: Hydra config -> parameters and runs, transactional
                    outputs, signal guard, the Monte Carlo benchmark (runs, chunks, aggregates),
                    the command line (``python -m blfmpc``) and the replication report
==================  ===========================================================================

The names below are the public API; they load on first use (``import blfmpc`` stays light, so
the command-line entry points can install their signal guard before the heavy imports).
"""

from __future__ import annotations

import importlib

_PUBLIC = {
    # errors, registries
    "ConfigError": "blfmpc.errors", "load_plugins": "blfmpc.registry",
    # geometry: world, models, cases, scenarios
    "Circle": "blfmpc.geometry.world", "ConvexPolygon": "blfmpc.geometry.world",
    "World": "blfmpc.geometry.world", "rectangle": "blfmpc.geometry.world",
    "Ellipse": "blfmpc.geometry.obstacles", "EllipseModel": "blfmpc.geometry.obstacles",
    "ObstacleSet": "blfmpc.geometry.obstacles", "CONSTRUCTIONS": "blfmpc.geometry.obstacles",
    "build_model": "blfmpc.geometry.obstacles", "build_models": "blfmpc.geometry.obstacles",
    "register_construction": "blfmpc.geometry.obstacles",
    "boundary_distance": "blfmpc.geometry.obstacles", "distance_and_gradient": "blfmpc.geometry.obstacles",
    "Scenario": "blfmpc.geometry.case",
    "load_set": "blfmpc.geometry.scenarios", "shortest_path": "blfmpc.geometry.scenarios",
    # guidance
    "FieldParams": "blfmpc.guidance.field", "evaluate": "blfmpc.guidance.field",
    "HeadingMPC": "blfmpc.guidance.mpc", "MPCParams": "blfmpc.guidance.mpc",
    "CONTROLLERS": "blfmpc.guidance.controllers", "register_controller": "blfmpc.guidance.controllers",
    "ProposedController": "blfmpc.guidance.controllers", "BaselineController": "blfmpc.guidance.controllers",
    # plants
    "PLANTS": "blfmpc.plants", "register_plant": "blfmpc.plants", "Unicycle": "blfmpc.plants",
    "MarinePlant": "blfmpc.plants.marine",
    # sim
    "SimSettings": "blfmpc.sim.simulate", "SimResult": "blfmpc.sim.simulate", "simulate": "blfmpc.sim.simulate",
    "run_metrics": "blfmpc.sim.metrics", "flow_line": "blfmpc.sim.flowline",
    # analysis
    "wilson_interval": "blfmpc.analysis.stats",
    # pipeline
    "compose": "blfmpc.pipeline.config", "paper_params": "blfmpc.pipeline.config",
}

__all__ = sorted(_PUBLIC)


def __getattr__(name: str):
    try:
        module = _PUBLIC[name]
    except KeyError:
        raise AttributeError(f"module 'blfmpc' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))

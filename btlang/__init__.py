"""btlang: behaviour trees for swarm robots, written, evolved, reduced and simulated.

Pipeline: text --parser--> ``ast.Node`` --reducer--> smaller tree
--codegen--> Taichi kernels (``runtime`` simulates the swarm) <--evolution-- GP.

The public Python API is the names in ``__all__`` (docs/api.md), for example::

    import btlang
    tree = btlang.load("examples/806768.bt")
    print(btlang.simulate(tree, btlang.SimConfig(seconds=20), sims=8).mean)

They load lazily (PEP 562) from ``btlang.api``, so ``import btlang`` loads neither numpy nor
Taichi; every other module is internal and may change.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

# Each public name and the module of btlang.api that provides it; docs/api.md documents each
# (tests/test_api.py holds the two together).
_PROVIDERS = {
    "parse": "trees", "load": "trees", "to_text": "trees", "outline": "trees", "to_dot": "trees",
    "tree_stats": "trees", "reduce": "trees", "equivalent": "trees", "explain": "trees", "tick": "tools",
    "simulate": "simulation", "metrics": "simulation", "draw_trails": "simulation", "coverage": "tools",
    "generated_code": "tools", "perturb": "studies", "scale": "studies", "view": "pages", "report": "pages",
    "som": "clustering",
    "evolve": "runs", "island": "runs", "resume": "runs", "open_run": "runs", "evaluate_fresh": "runs",
    "make_keys": "runs",
    "find_runs": "runs_tools", "group_controllers": "runs_tools",
    "experiment": "experiments",
    "open_experiment": "experiments",
    "tune": "tuning",
    "SimConfig": "simulation", "EAConfig": "runs", "Network": "runs",
    "Node": "trees", "TreeStats": "trees", "Reduced": "trees", "Equivalence": "trees", "Explanation": "trees",
    "Tick": "tools", "Simulation": "simulation", "TrajectoryLog": "simulation", "Coverage": "tools",
    "Perturbation": "studies", "Scaling": "studies", "SOM": "clustering",
    "Generation": "runs", "Run": "runs", "RunListing": "runs_tools", "ControllerGroups": "runs_tools",
    "Episode": "runs", "Experiment": "experiments", "Tuned": "tuning",
    "BtlangError": "trees", "ParseError": "trees", "UsageError": "trees",
}

__all__ = [
    "parse", "load", "to_text", "outline", "to_dot", "tree_stats", "reduce", "equivalent", "explain", "tick",
    "simulate", "metrics", "draw_trails", "coverage", "generated_code", "perturb", "scale", "view", "report",
    "som",
    "evolve", "island", "resume", "open_run", "evaluate_fresh", "make_keys", "find_runs", "group_controllers",
    "experiment", "open_experiment",
    "tune",
    "SimConfig", "EAConfig", "Network",
    "Node", "TreeStats", "Reduced", "Equivalence", "Explanation", "Tick", "Simulation", "TrajectoryLog",
    "Coverage", "Perturbation", "Scaling", "SOM",
    "Generation", "Run", "RunListing", "ControllerGroups",
    "Episode", "Experiment", "Tuned",
    "BtlangError", "ParseError", "UsageError",
]

if TYPE_CHECKING:
    from btlang.api.clustering import SOM, som
    from btlang.api.experiments import Experiment, experiment, open_experiment
    from btlang.api.pages import report, view
    from btlang.api.runs import (
        EAConfig,
        Episode,
        Generation,
        Network,
        Run,
        evaluate_fresh,
        evolve,
        island,
        make_keys,
        open_run,
        resume,
    )
    from btlang.api.runs_tools import ControllerGroups, RunListing, find_runs, group_controllers
    from btlang.api.simulation import SimConfig, Simulation, TrajectoryLog, draw_trails, metrics, simulate
    from btlang.api.studies import Perturbation, Scaling, perturb, scale
    from btlang.api.tools import Coverage, Tick, coverage, generated_code, tick
    from btlang.api.trees import (
        BtlangError,
        Equivalence,
        Explanation,
        Node,
        ParseError,
        Reduced,
        TreeStats,
        UsageError,
        equivalent,
        explain,
        load,
        outline,
        parse,
        reduce,
        to_dot,
        to_text,
        tree_stats,
    )
    from btlang.api.tuning import Tuned, tune


def __getattr__(name: str) -> Any:
    """A public name, imported on first use (PEP 562)."""
    provider = _PROVIDERS.get(name)
    if provider is None:
        raise AttributeError(f"module 'btlang' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(f"btlang.api.{provider}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))

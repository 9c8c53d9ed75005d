"""The five behaviour metrics of the paper's section 4.1 and their units (docs/analysis.md).

The definitions (``behaviour_metrics``, ``Geometry``, ``METRICS``) live in ``runtime.behaviour``,
below evolution, so that a fitness function's ``Episode.metrics()`` computes the same numbers as
``btc metrics``; this module is analysis's name for them and adds the units its tables print.
"""

from __future__ import annotations

from runtime.behaviour import METRICS, Geometry, behaviour_metrics

__all__ = ["METRICS", "UNITS", "Geometry", "behaviour_metrics"]

UNITS = {"energy": "m/s", "push": "fraction", "loiter": "fraction", "coop": "0..1", "accel": "m/s²"}

"""The public Python API, re-exported by ``btlang`` itself (``btlang.__all__``; docs/api.md).

Import it from there (``import btlang``; ``btlang.simulate(...)``): the names load lazily, each
with its module below, so ``import btlang`` stays as light as the front end. Modules:
``trees`` (parse, load, to_text, outline, to_dot, tree_stats, reduce, equivalent, explain),
``tools`` (tick, coverage, generated_code), ``simulation`` (simulate, metrics, draw_trails),
``studies`` (perturb, scale), ``pages`` (view, report), ``runs`` (evolve, resume, open_run,
evaluate_fresh, make_keys), ``runs_tools`` (find_runs, group_controllers), ``experiments``
(experiment, open_experiment), ``tuning`` (tune), ``clustering`` (som) and
``arguments`` (the checks of what a caller passes).
Stage: above analysis, below the CLI (docs/architecture.md).
"""

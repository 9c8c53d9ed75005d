"""The analysis suite: the paper's section 4 as library functions (docs/analysis.md).

Behaviour metrics of trajectory logs (``metrics``), self-organising maps of real-swarm segments
(``som``), perturbation and scaling studies (``perturb``, ``scaling``), constant tuning
(``tune``), functional grouping of a run's controllers (``group``), one robot's tree ticked by
hand (``ticks``, ``btc tick``) and the nodes never ticked in simulation (``coverage``). Shared by
all of them: one figure look (``figures``), tables written as text, JSON or CSV (``tables``) and a
progress bar that stops cleanly (``progress``). Stage: after evolution (it reads run stores), before
the CLI, which only parses arguments and prints.
"""

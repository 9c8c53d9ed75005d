"""btlang: behaviour trees for swarm robots, written, evolved, reduced and simulated.

Pipeline: text --parser--> ``ast.Node`` --reducer--> smaller tree
--codegen--> Taichi kernels (``runtime`` simulates the swarm) <--evolution-- GP.
"""

__version__ = "0.1.0"

"""Experiments as documents (format ``swarmevo.experiment/1``): the world, the task tree, each node's
evolution and the seed in one YAML or JSON file; read and checked (parse.py), then turned into the stages
the pipeline evolves (compile.py)."""

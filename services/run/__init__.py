"""Running an experiment: its spec and presets, the pipeline of stages, the evaluators (local and Ray), the
checkpoint and its SQL store, the durable coordinator, and the local ``evolve`` command."""

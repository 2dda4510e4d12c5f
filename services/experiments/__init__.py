"""Experiments built from runs: one package each (its arms, how it runs, its report and its probes)."""

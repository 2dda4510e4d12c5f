"""The coordinator side: the evolution strategy, experiment specs and presets, run execution, the CLI.

May import worker and storage (ARCHITECTURE.md).
"""

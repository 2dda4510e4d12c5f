"""SQLite persistence through SQLAlchemy (runs, generations, candidates, champions). Imports nothing of
the project (ARCHITECTURE.md)."""

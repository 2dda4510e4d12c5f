"""The HTTP service: FastAPI app factory, routes, schemas and the dashboard. May import services and
storage (ARCHITECTURE.md)."""

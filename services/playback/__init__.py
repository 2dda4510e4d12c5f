"""Playing one controller in the world: ``simulate`` and ``replay`` for the CLI and the api."""

"""`swarmevo bench storage` and `swarmevo bench api` on SQLite and PostgreSQL side by side, PostgreSQL being a
server of tests/postgres.py (docs/speed.md: The api and the database).

    python -m tests.e2e.bench_backends"""

import subprocess
import sys
import tempfile
from pathlib import Path

from tests.postgres import postgres_server

with postgres_server() as db, tempfile.TemporaryDirectory() as tmp:
    for argv in (
        ["storage", "--database-url", f"{tmp}/s.db", "--database-url", db()],
        ["api", "--database-url", f"{tmp}/a.db", "--database-url", db()],
    ):
        print("$ swarmevo bench", argv[0], "--database-url SQLITE --database-url POSTGRESQL")
        print(
            subprocess.run(
                [str(Path(sys.executable).with_name("swarmevo")), "bench", *argv], capture_output=True, text=True
            ).stdout
        )

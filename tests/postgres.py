"""A real PostgreSQL server for the tests: Debian's ``postgresql`` binaries (``make test`` installs them), an
unprivileged user (``postgres`` when the tests run as root: initdb refuses root), a data directory of the
test's own, and no TCP at all: it listens on a Unix socket in that directory. Stopped by ``pg_ctl stop``."""

from __future__ import annotations

import glob
import os
import pwd
import shutil
import subprocess
import tempfile
from contextlib import contextmanager
from pathlib import Path

SERVER_GLOB = "/usr/lib/postgresql/*/bin"


def binaries() -> Path | None:
    found = sorted(glob.glob(SERVER_GLOB))
    return Path(found[-1]) if found and (Path(found[-1]) / "initdb").exists() else None


def _as_user(argv: list[str], user: str | None) -> list[str]:
    return ["runuser", "-u", user, "--", *argv] if user else argv


@contextmanager
def postgres_server():
    """Yields a function that makes a fresh, empty database and returns its SQLAlchemy URL. The server's
    folder is a fresh one under /tmp that the unprivileged user can reach (pytest's are the runner's alone),
    and short enough for a socket's path."""
    bin_dir = binaries()
    if bin_dir is None:
        raise RuntimeError("PostgreSQL's server is not installed (make test installs Debian's postgresql)")
    root = Path(tempfile.mkdtemp(prefix="swarmevo-pg-"))
    root.chmod(0o755)
    try:
        yield from _serve(root, bin_dir)
    finally:
        shutil.rmtree(root, ignore_errors=True)


def _serve(root: Path, bin_dir: Path):
    user = "postgres" if os.geteuid() == 0 else None
    data, sock = root / "pgdata", root / "pgsock"
    for d in (data, sock):
        d.mkdir(parents=True, exist_ok=True)
        if user:
            entry = pwd.getpwnam(user)
            os.chown(d, entry.pw_uid, entry.pw_gid)
    sock.chmod(0o700)  # trust authentication: only the server's own user may reach its socket
    role = user or pwd.getpwuid(os.geteuid()).pw_name
    subprocess.run(
        _as_user(
            [str(bin_dir / "initdb"), "-D", str(data), "-U", role, "--auth=trust", "-E", "UTF8", "--no-sync"], user
        ),
        check=True,
        capture_output=True,
    )
    options = (
        f"-c listen_addresses='' -k {sock} -c fsync=off -c autovacuum=off -c max_connections=300 -c shared_buffers=32MB"
    )
    started = subprocess.run(
        _as_user(
            [
                str(bin_dir / "pg_ctl"),
                "-D",
                str(data),
                "-l",
                str(sock / "server.log"),
                "-o",
                options,
                "-w",
                "-t",
                "60",
                "start",
            ],
            user,
        ),
        capture_output=True,
        text=True,
    )
    made = [0]

    def database() -> str:
        made[0] += 1
        name = f"swarmevo_{made[0]}"
        subprocess.run(
            _as_user([str(bin_dir / "createdb"), "-h", str(sock), "-U", role, name], user),
            check=True,
            capture_output=True,
        )
        return f"postgresql+psycopg://{role}@/{name}?host={sock}"

    try:
        if started.returncode != 0:
            log = (sock / "server.log").read_text()[-2000:] if (sock / "server.log").exists() else ""
            raise RuntimeError(f"PostgreSQL did not start: {started.stderr.strip()}\n{log}")
        yield database
    finally:  # stopped even when it started only half: pg_ctl finds the postmaster by its pid file
        subprocess.run(
            _as_user([str(bin_dir / "pg_ctl"), "-D", str(data), "-m", "immediate", "-w", "stop"], user),
            capture_output=True,
        )

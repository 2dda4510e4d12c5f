"""A Docker daemon of the tests' own, and the image of the Dockerfile built on it, without a registry.

The daemon is Debian's ``dockerd`` with ``--bridge=none --iptables=false`` (containers use host networking
on loopback addresses; no bridge, no 172.x addresses), its own socket, data root and process group, stopped
by the test that started it. No registry is reachable here, so when ``python:3.11-slim`` is not present a
local image of that name is made from Debian's packages: debootstrap a minimal bookworm (whose Python is
3.11) with python3, pip and venv, drop ``EXTERNALLY-MANAGED``, name ``python``/``pip``, add this machine's
CA bundle (the package mirrors are reached through it), then ``docker import``. The Dockerfile stays what
users build against the real base image.

    python -m tests.e2e.docker_host image     # start a daemon, make the base image, build swarmevo:latest
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
STATE = Path(os.environ.get("SWARMEVO_DOCKER_STATE", "/var/lib/swarmevo-docker"))
SOCKET = STATE / "docker.sock"
HOST = f"unix://{SOCKET}"
BASE = "python:3.11-slim"
IMAGE = "swarmevo:latest"
MIRROR = "http://deb.debian.org/debian"


def docker(*args: str, check: bool = True, timeout: float = 1800, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(
        ["docker", "-H", HOST, *args], capture_output=True, text=True, check=check, timeout=timeout, **kw
    )


def available() -> str | None:
    """Why Docker cannot be used here, or None when it can."""
    for tool in ("dockerd", "docker", "debootstrap"):
        if shutil.which(tool) is None:
            return f"{tool} is not installed (make image installs Debian's docker.io and debootstrap)"
    return None


class Daemon:
    """dockerd in its own process group; ``stop`` ends that group and nothing else."""

    def __init__(self) -> None:
        self.proc: subprocess.Popen | None = None

    def start(self, timeout: float = 60) -> Daemon:
        STATE.mkdir(parents=True, exist_ok=True)
        if self.running():
            return self
        log = open(STATE / "dockerd.log", "ab")
        self.proc = subprocess.Popen(
            [
                "dockerd",
                "--bridge=none",
                "--iptables=false",
                "--ip6tables=false",
                f"--host={HOST}",
                f"--data-root={STATE / 'data'}",
                f"--exec-root={STATE / 'exec'}",
                f"--pidfile={STATE / 'dockerd.pid'}",
            ],
            stdout=log,
            stderr=log,
            start_new_session=True,
        )
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.running():
                return self
            if self.proc.poll() is not None:
                raise RuntimeError(f"dockerd exited with {self.proc.returncode}: see {STATE / 'dockerd.log'}")
            time.sleep(0.5)
        raise RuntimeError(f"dockerd did not answer within {timeout} s: see {STATE / 'dockerd.log'}")

    @staticmethod
    def running() -> bool:
        return SOCKET.exists() and docker("version", check=False, timeout=20).returncode == 0

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(30)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(10)


def has_image(name: str) -> bool:
    return docker("image", "inspect", name, check=False, timeout=60).returncode == 0


def base_image() -> None:
    """``python:3.11-slim`` as pulled, or made here from Debian's packages when no registry answers."""
    if has_image(BASE) or docker("pull", BASE, check=False, timeout=120).returncode == 0:
        return
    rootfs = STATE / "rootfs"
    if rootfs.exists():
        shutil.rmtree(rootfs)
    subprocess.run(
        [
            "debootstrap",
            "--variant=minbase",
            "--include=python3,python3-pip,python3-venv,ca-certificates",
            "bookworm",
            str(rootfs),
            MIRROR,
        ],
        check=True,
        capture_output=True,
        timeout=1800,
    )
    for marker in rootfs.glob("usr/lib/python3*/EXTERNALLY-MANAGED"):
        marker.unlink()
    for name, target in (("python", "python3"), ("pip", "pip3")):
        link = rootfs / "usr/bin" / name
        if not link.exists():
            link.symlink_to(target)
    bundle = Path("/etc/ssl/certs/ca-certificates.crt")
    if bundle.exists():
        shutil.copy(bundle, rootfs / "etc/ssl/certs/ca-certificates.crt")
    (rootfs / "etc/pip.conf").write_text("[global]\ncert = /etc/ssl/certs/ca-certificates.crt\n")
    shutil.rmtree(rootfs / "var/cache/apt/archives", ignore_errors=True)
    tar = subprocess.Popen(["tar", "-C", str(rootfs), "-c", "."], stdout=subprocess.PIPE)
    subprocess.run(
        ["docker", "-H", HOST, "import", "--change", 'CMD ["python3"]', "-", BASE],
        stdin=tar.stdout,
        check=True,
        capture_output=True,
        timeout=900,
    )
    tar.wait()
    shutil.rmtree(rootfs)


def build_image() -> float:
    """Build swarmevo:latest from the Dockerfile (host network, for the package mirrors); seconds taken."""
    t0 = time.monotonic()
    docker("build", "--network", "host", "-t", IMAGE, str(ROOT), timeout=3600)
    return time.monotonic() - t0


def main(argv: list[str]) -> int:
    if argv != ["image"]:
        print(__doc__)
        return 2
    why = available()
    if why:
        print(why, file=sys.stderr)
        return 2
    daemon = Daemon().start()
    try:
        t0 = time.monotonic()
        base_image()
        print(f"base image {BASE}: {time.monotonic() - t0:.0f} s")
        print(f"image {IMAGE}: {build_image():.0f} s")
    finally:
        daemon.stop()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

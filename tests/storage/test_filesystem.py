"""A SQLite database where WAL cannot work is refused with a message, not opened to be corrupted later."""

import pytest

from storage.engine import make_engine, network_filesystem
from storage.records import StorageError

MOUNTS = """\
/dev/sda1 / ext4 rw,relatime 0 0
server:/export /shared nfs4 rw,relatime,vers=4.2 0 0
//nas/runs /mnt/my\\040runs cifs rw 0 0
tmpfs /shared/local tmpfs rw 0 0
"""


def test_the_filesystem_of_a_path_is_the_innermost_mount():
    assert network_filesystem("/shared/swarmevo.db", MOUNTS) == "nfs4"
    assert network_filesystem("/mnt/my runs/x/swarmevo.db", MOUNTS) == "cifs"
    assert network_filesystem("/shared/local/swarmevo.db", MOUNTS) is None  # a local mount inside it
    assert network_filesystem("/sharedx/swarmevo.db", MOUNTS) is None  # a prefix is not a mount point
    assert network_filesystem("/var/swarmevo.db", MOUNTS) is None


def test_a_local_database_opens_in_wal_and_memory_stays_allowed_for_tests(tmp_path):
    assert network_filesystem(tmp_path) is None  # this machine's own mounts
    engine = make_engine(f"sqlite:///{tmp_path / 'a.db'}")
    with engine.connect() as conn:
        assert conn.exec_driver_sql("PRAGMA journal_mode").scalar() == "wal"
    with make_engine("sqlite://").connect() as conn:
        assert conn.exec_driver_sql("PRAGMA journal_mode").scalar() == "memory"


def test_a_database_on_a_network_filesystem_is_refused(monkeypatch, tmp_path):
    import storage.engine as engine_module

    monkeypatch.setattr(engine_module, "network_filesystem", lambda path, mounts=None: "nfs4")
    with pytest.raises(StorageError, match="nfs4 network filesystem.*local disk"):
        make_engine(f"sqlite:///{tmp_path / 'b.db'}")
